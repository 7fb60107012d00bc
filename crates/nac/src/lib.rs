//! Natural actor-critic learning: on-policy NAC and the off-policy NAC of the paper's
//! Algorithm 2, with behaviour policies drawn around the target policy (eq. 21), a trajectory
//! store, quasi-active start weights (section 2.3) and pluggable blocks of trained parameters
//! (the hierarchical off-NAC of section 3.2).
//!
//! Start from:
//! - the [`Environment`] trait (your task: start, resume, step; a [`StepInfo`] per step
//!   reports collision and success events) and the [`Policy`] trait (a parametric family
//!   pi_theta(a | s) over discrete actions with its compatible features and value basis);
//! - [`OffNacConfig`] (validated into [`ValidOffNacConfig`]) and the learner [`OffNac`],
//!   driven one [`Learner::run_episode`] at a time, each returning an [`EpisodeRecord`]
//!   with every policy-improvement iteration's outcome ([`Iteration`]);
//! - [`OnNac`] with [`OnNacConfig`], the on-policy baseline; both learners implement
//!   [`Learner`] and share their step rule and critic constants ([`LearningConstants`]);
//! - [`PolicyGradient`] with [`PolicyGradientConfig`], the episodic Monte-Carlo baselines
//!   (REINFORCE, GPOMDP and eNAC, [`GradientEstimator`]): one update per batch of N episodes
//!   of the target policy, with the same [`Learner`] interface and step rules.
//!
//! The critic is `lstdq`'s off-policy LSTD-Q(lambda) (section 2.4); its coefficients on the
//! compatible features are the natural gradient eta (Algorithm 2, line 30).
//!
//! ```
//! use nac::{
//!     Environment, LearningConstants, Learner, LinearSoftmax, OffNac, OffNacConfig, Step,
//!     StepInfo, StepSize,
//! };
//! use rand::{Rng, SeedableRng};
//!
//! /// A two-armed bandit as a one-step episodic task: arm 1 pays 1, arm 0 pays 0.
//! struct Bandit;
//! impl Environment for Bandit {
//!     type Observation = Vec<f64>;
//!     type Action = usize;
//!     type Error = std::convert::Infallible;
//!     fn start<R: Rng + ?Sized>(&mut self, _: &mut R) -> Result<Vec<f64>, Self::Error> {
//!         Ok(vec![1.0])
//!     }
//!     fn resume(&mut self) -> Option<Vec<f64>> {
//!         None
//!     }
//!     fn step<R: Rng + ?Sized>(&mut self, a: &usize, _: &mut R) -> Result<Step<Vec<f64>>, Self::Error> {
//!         let a = *a;
//!         let info = StepInfo { collision: a == 0, success: a == 1 };
//!         Ok(Step { observation: vec![1.0], reward: a as f64, terminal: true, truncated: false, info })
//!     }
//! }
//!
//! let config = OffNacConfig {
//!     constants: LearningConstants {
//!         step_size: StepSize::Normalised { alpha: 0.5 },
//!         gamma: 1.0,
//!         max_steps: 1,
//!         ..LearningConstants::default()
//!     },
//!     ..OffNacConfig::default()
//! }
//! .validate()?;
//! // theta is the logit of arm 0 against arm 1; start by preferring the bad arm.
//! let mut learner = OffNac::new(LinearSoftmax::new(2, 1)?, vec![2.0], config)?;
//! let mut rng = rand::rngs::StdRng::seed_from_u64(1);
//! for _ in 0..20 {
//!     let record = learner.run_episode(&mut Bandit, &mut rng)?;
//!     assert_eq!(record.steps, 1);
//! }
//! assert!(learner.theta()[0] < 0.0, "it learned to prefer arm 1");
//! # Ok::<(), nac::NacError>(())
//! ```
//!
//! This crate knows nothing about physics or about the snake robot. Hot loops (the
//! recomputation of rho and the compatible features) are monomorphised over the policy, take
//! caller-owned buffers and do not allocate per step; the pluggable per-episode rules
//! ([`SigmaSchedule`], [`StartWeightRule`], [`BlockSchedule`]) are boxed trait objects called
//! once per episode or iteration. `docs/actor.md` maps Algorithm 2 onto the code line by line.

mod action;
mod behaviour;
mod blocks;
mod collect;
mod config;
mod environment;
mod episodic;
mod error;
mod estimate;
mod features;
mod gaussian;
mod learner;
mod norm;
mod off_nac;
mod on_nac;
mod policy;
mod record;
mod softmax;
mod start_weights;
mod store;
mod wrappers;

pub use action::Action;
pub use behaviour::{Exploration, SigmaSchedule, draw_behaviour};
pub use blocks::{AllParameters, BlockSchedule};
pub use config::{
    DeltaScale, ImportanceWeights, LearningConstants, MAX_ITERATIONS, OffNacConfig, OnNacConfig,
    StepSize, ValidOffNacConfig, ValidOnNacConfig,
};
pub use environment::{Environment, Step, StepInfo};
pub use episodic::{
    GradientEstimator, PolicyGradient, PolicyGradientConfig, ValidPolicyGradientConfig,
};
pub use error::{ConfigError, NacError};
pub use features::{
    Bounds, FeatureMap, Featurised, FourierBasis, LinearBasis, MAX_FEATURES, RadialBasis,
    TileCoding,
};
pub use gaussian::LinearGaussian;
pub use learner::Learner;
pub use lstdq::{EpisodeEnd, LstdError, Par, RestartConvention};
pub use off_nac::OffNac;
pub use on_nac::OnNac;
pub use policy::{Policy, logistic, sample_discrete, softplus};
pub use record::{CriticFailure, EpisodeRecord, Iteration, NaturalGradient, SATURATION};
pub use softmax::LinearSoftmax;
pub use start_weights::{StartWeightRule, StartWeights};
pub use store::{RecordedTrajectory, Trajectory, TrajectoryStore};
pub use wrappers::{
    ActionBounds, ClippedActions, NormalisedObservations, RunningNormaliser, WrapperError,
};
