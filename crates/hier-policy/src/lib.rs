//! The paper's CPG impulse policy (eq. 28-30) in its flat and hierarchical forms, the
//! hierarchical binary-tree parameterisation of section 3.2 (eq. 22-25, 31-32) and its layer
//! release schedule.
//!
//! This crate knows nothing about learning algorithms or physics.

pub mod cpg;
pub mod gaussians;

pub use cpg::{CpgObservation, FlatCpgPolicy, THETA_AFTER, THETA_BEFORE};
