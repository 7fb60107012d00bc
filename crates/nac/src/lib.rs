//! Natural actor-critic learning: on-policy NAC and the off-policy NAC of the paper's
//! Algorithm 2, with behaviour policies drawn around the target policy (eq. 21) and a
//! trajectory store.
//!
//! This crate knows nothing about physics or about the snake robot; it talks to a task through
//! small [`Environment`] and [`Policy`] traits.

mod behaviour;
mod blocks;
mod collect;
mod config;
mod environment;
mod error;
mod estimate;
mod off_nac;
mod on_nac;
mod policy;
mod record;
mod softmax;
mod start_weights;
mod store;

pub use behaviour::{Exploration, SigmaSchedule, draw_behaviour};
pub use blocks::{AllParameters, BlockSchedule};
pub use config::{OffNacConfig, OnNacConfig, StepSize, ValidOffNacConfig, ValidOnNacConfig};
pub use environment::{Environment, Step, StepInfo};
pub use error::{ConfigError, NacError};
pub use lstdq::{EpisodeEnd, LstdError, RestartConvention};
pub use off_nac::OffNac;
pub use on_nac::OnNac;
pub use policy::{Policy, logistic, softplus};
pub use record::{EpisodeRecord, Iteration, NaturalGradient};
pub use softmax::LinearSoftmax;
pub use start_weights::{StartWeightRule, StartWeights};
pub use store::{RecordedTrajectory, Trajectory, TrajectoryStore};
