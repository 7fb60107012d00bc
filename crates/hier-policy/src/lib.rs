//! The paper's CPG impulse policy (eq. 28-30) in its flat and hierarchical forms, the
//! hierarchical binary-tree parameterisation of section 3.2 (eq. 22-25, 31-32) and its layer
//! release schedule.
//!
//! Start from:
//! - [`CpgObservation`] (Lambda, d, nu) and the policies, all implementing [`nac::Policy`]:
//!   [`FlatCpgPolicy::four`] (eq. 30, with the paper's [`THETA_BEFORE`] / [`THETA_AFTER`]),
//!   [`FlatCpgPolicy::thirty_two`] (eq. 33) and [`HierarchicalCpgPolicy`] (eq. 31-32);
//! - [`BinaryTree`] for the tree arithmetic and [`LayerRelease`] (eq. 25), a
//!   [`nac::BlockSchedule`] that makes [`nac::OffNac`] the hierarchical off-NAC.
//!
//! ```
//! use hier_policy::{CpgObservation, FlatCpgPolicy, THETA_AFTER, cpg};
//!
//! let policy = FlatCpgPolicy::four();
//! let s = CpgObservation { lambda: 1.5, d: 0.2, nu: 0.3 }; // wall close, ahead-left
//! let p = policy.impulse_probability(&THETA_AFTER, &s);     // eq. 29
//! assert!((0.0..=1.0).contains(&p));
//! assert_eq!(p, cpg::impulse_probability(policy.psi0(&THETA_AFTER, &s), s.lambda));
//! ```
//!
//! Hierarchical off-NAC is off-NAC with a layer per iteration:
//!
//! ```
//! use hier_policy::{HierarchicalCpgPolicy, LayerRelease};
//! use nac::{Learner, OffNac, OffNacConfig, StartWeights};
//!
//! let policy = HierarchicalCpgPolicy::new();
//! let config = OffNacConfig {
//!     capacity: 50,
//!     initial_trajectories: 9,
//!     iterations: 5,
//!     start_weights: StartWeights::paper_collision_window(),
//!     ..OffNacConfig::default()
//! }
//! .validate()?;
//! let learner = OffNac::new(policy, policy.initial_theta([-5.0, -5.0]), config)?
//!     .with_block_schedule(Box::new(LayerRelease::paper(9)));
//! assert_eq!(learner.theta().len(), 62);
//! # Ok::<(), nac::NacError>(())
//! ```
//!
//! This crate knows nothing about learning algorithms or physics: it defines parameterisations
//! and their derivatives.

pub mod cpg;
mod error;
pub mod gaussians;
mod hierarchical;
mod release;
mod tree;

pub use cpg::{CpgObservation, FlatBasis, FlatCpgPolicy, THETA_AFTER, THETA_BEFORE};
pub use error::PolicyError;
pub use hierarchical::HierarchicalCpgPolicy;
pub use release::{LayerRelease, ReleaseError};
pub use tree::{BinaryTree, MAX_HEIGHT, TreeHeightError, zeta};
