//! Least-squares critics for off-policy natural actor-critic learning: the paper's section 2,
//! Algorithm 1 and Appendices C-D.
//!
//! A critic approximates Q(s, a) = phi(s, a)' w (eq. 1) and finds w by least squares,
//! w = A^{-1} b (eq. 2), from sufficient statistics that add over trajectories:
//!
//! - on-policy LSTDQ(lambda), eq. 2-3: z_t = gamma lambda z_{t-1} + phi_t,
//!   A = sum_t z_t (phi_t - gamma phi_{t+1})', b = sum_t z_t r_{t+1};
//! - off-policy LSTDQ(lambda), Algorithm 1, with per-decision importance ratios
//!   rho_t = pi(a_t|s_t) / b(a_t|s_t) and quasi-active start weights g_t (eq. 20):
//!   c_t = rho_t (c_{t-1} + g_t), z_t = gamma lambda rho_t z_{t-1} + c_t phi_t,
//!   A = sum_t z_t (phi_t - gamma rho_{t+1} phi_{t+1})' + delta I;
//! - off-policy LSTD-Q(lambda), section 2.4, for state features psi and advantage features:
//!   phi~_t = [psi_t; adv_t], phi-_{t+1} = [psi_{t+1}; 0], no rho_{t+1} on phi-_{t+1};
//! - the Sherman-Morrison recursive inverse of Appendix D ([`RecursiveLstdq`]).
//!
//! Start from [`LstdParams`], a trajectory view ([`QTrajectory`] or [`AdvantageTrajectory`]),
//! a [`StatisticsBuilder`] and [`Statistics::solve`]. The builder writes traces into blocks and
//! multiplies whole blocks with faer, so the flops are in matrix products, not in rank-one
//! updates. [`forward`] holds the forward views (eq. 10-12, 15-16, 20) as references.
//!
//! ```
//! use lstdq::{EpisodeEnd, LstdParams, QTrajectory, StatisticsBuilder};
//!
//! // Two features, three transitions: phi_0..phi_3 column by column, rewards r_1..r_3.
//! let features = [1.0, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 1.0];
//! let rewards = [0.0, 1.0, 0.0];
//! let rho = [1.0, 0.5, 2.0, 1.0]; // pi / b for a_0..a_3
//! let params = LstdParams::new(0.9, 0.8, 1e-6)?;
//! let mut builder = StatisticsBuilder::new(2, params)?;
//! builder.add(&QTrajectory::new(2, &features, &rewards, EpisodeEnd::Truncated).with_rho(&rho))?;
//! let solution = builder.finish().solve(params.delta())?;
//! assert_eq!(solution.w.len(), 2);
//! # Ok::<(), lstdq::LstdError>(())
//! ```
//!
//! Episode ends: [`EpisodeEnd::Terminal`] means the episode reached a terminal state, so
//! phi_T = 0 and nothing is bootstrapped; [`EpisodeEnd::Truncated`] means a time limit cut
//! it, and the last transition bootstraps from phi_T.
//!
//! lstdq knows nothing about policies or physics: rho and g arrive as numbers. Every input is
//! checked; a bad one returns a [`LstdError`] naming the trajectory and step.

mod alloc;
mod error;
mod fixed;
pub mod forward;
mod params;
mod sherman_morrison;
mod solve;
mod statistics;
mod stream;
mod trace;
mod trajectory;
mod upper_state;

pub use error::LstdError;
pub use params::{LstdParams, RestartConvention};
pub use sherman_morrison::{MAX_RECURSIVE_RESIDUAL, RecursiveInverse, RecursiveLstdq};
pub use solve::{DEFAULT_MAX_CONDITION, Solution, SolveOptions};
pub use statistics::{Statistics, StatisticsBuilder};
pub use trajectory::{AdvantageTrajectory, EpisodeEnd, QTrajectory};

/// Re-exported so that users can build [`Statistics::from_parts`] and choose the parallelism
/// of [`StatisticsBuilder::with_parallelism`] without naming faer themselves.
pub use faer::{MatRef, Par};
