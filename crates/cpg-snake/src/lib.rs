//! The snake-like robot of the paper's section 4: ten links on passive wheels, nine joints
//! driven by a central pattern generator (eq. 26-27), simulated with rapier2d.
//!
//! This crate knows nothing about learning. It is filled in by the simulator issue.
