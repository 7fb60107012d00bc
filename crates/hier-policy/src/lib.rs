//! The hierarchical binary-tree policy parameterisation of the paper's section 3.2
//! (eq. 22-25 and 31-32) and its layer release schedule.
//!
//! This crate knows nothing about learning algorithms or physics. It is filled in by the actor
//! issue.
