//! The paper's CPG impulse policy (eq. 28-30) in its flat and hierarchical forms, the
//! hierarchical binary-tree parameterisation of section 3.2 (eq. 22-25, 31-32) and its layer
//! release schedule.
//!
//! This crate knows nothing about learning algorithms or physics.

pub mod cpg;
pub mod gaussians;
mod hierarchical;
mod release;
mod tree;

pub use cpg::{CpgObservation, FlatBasis, FlatCpgPolicy, THETA_AFTER, THETA_BEFORE};
pub use hierarchical::HierarchicalCpgPolicy;
pub use release::{LayerRelease, ReleaseError};
pub use tree::{BinaryTree, MAX_HEIGHT, TreeHeightError, zeta};
