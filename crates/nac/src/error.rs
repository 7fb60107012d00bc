//! The error types of the crate: [`ConfigError`] for hyper-parameters, [`NacError`] for
//! everything that can go wrong while learning.

use lstdq::LstdError;

/// A hyper-parameter outside its range, found by [`OffNacConfig::validate`],
/// [`OnNacConfig::validate`] or [`PolicyGradientConfig::validate`].
///
/// [`OffNacConfig::validate`]: crate::OffNacConfig::validate
/// [`OnNacConfig::validate`]: crate::OnNacConfig::validate
/// [`PolicyGradientConfig::validate`]: crate::PolicyGradientConfig::validate
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ConfigError {
    /// K, the number of stored trajectories, is zero.
    #[error("the store capacity K must be at least 1")]
    ZeroCapacity,
    /// K0 exceeds K.
    #[error(
        "K0 = {initial} trajectories before learning exceeds the store capacity K = {capacity}"
    )]
    InitialExceedsCapacity {
        /// K0.
        initial: usize,
        /// K.
        capacity: usize,
    },
    /// M, the number of policy-improvement iterations per episode, is zero.
    #[error("the number M of policy-improvement iterations per episode must be at least 1")]
    ZeroIterations,
    /// M exceeds [`MAX_ITERATIONS`](crate::MAX_ITERATIONS): an episode would not end in any
    /// useful time, and its record would hold an estimate per iteration.
    #[error(
        "M = {iterations} policy-improvement iterations per episode is more than the {max} allowed"
    )]
    TooManyIterations {
        /// M.
        iterations: usize,
        /// The largest M accepted.
        max: usize,
    },
    /// The step size alpha is not positive and finite.
    #[error("the step size alpha = {alpha} must be positive and finite")]
    InvalidStepSize {
        /// alpha.
        alpha: f64,
    },
    /// The damping eps of the Fisher-normalised step is negative or not finite.
    #[error("the Fisher damping eps = {damping} must be finite and >= 0")]
    InvalidFisherDamping {
        /// eps.
        damping: f64,
    },
    /// The Fisher length cap of the capped step is not positive and finite.
    #[error("the step's Fisher length cap = {cap} must be positive and finite")]
    InvalidStepCap {
        /// The cap.
        cap: f64,
    },
    /// An exploration level sigma (or sigma_0) is negative or not finite.
    #[error("the exploration s.d. sigma = {sigma} must be finite and >= 0")]
    InvalidSigma {
        /// sigma.
        sigma: f64,
    },
    /// The episode scale of the hyperbolic sigma schedule is not positive and finite.
    #[error("the sigma decay scale {scale} (episodes) must be positive and finite")]
    InvalidSigmaScale {
        /// The scale (100 in section 4.2).
        scale: f64,
    },
    /// The on-NAC forgetting factor beta is outside [0, 1].
    #[error("the forgetting factor beta = {beta} must lie in [0, 1]")]
    InvalidForgetting {
        /// beta.
        beta: f64,
    },
    /// The episode length T is zero.
    #[error("the maximum episode length T must be at least 1 step")]
    ZeroMaxSteps,
    /// N, the number of episodes per update of a Monte-Carlo policy gradient, is zero.
    #[error("the number N of episodes per policy-gradient update must be at least 1")]
    ZeroEpisodesPerUpdate,
    /// The ridge of eNAC's regression is negative or not finite.
    #[error("the eNAC ridge = {ridge} must be finite and >= 0")]
    InvalidRidge {
        /// The ridge.
        ridge: f64,
    },
    /// A constant of the critic (gamma, lambda, delta, the condition limit) outside the range
    /// lstdq accepts; lstdq's error names the constant and its range.
    #[error(transparent)]
    Critic(#[from] LstdError),
}

/// Everything that can go wrong while collecting episodes and improving the policy.
///
/// `episode` is the learner's episode index l (Algorithm 2, line 1), or, for a stored
/// trajectory, the episode it was collected in; `step` is the time index t within it. The
/// checked policy calls made outside a learner (`Policy::checked_*`) report episode 0 and,
/// for a batch, the row as the step (0 for a single call).
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum NacError {
    /// An invalid hyper-parameter.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// theta (or a behaviour parameter) has the wrong length.
    #[error("the parameter vector has length {found}, but the policy has {expected} parameters")]
    ParameterLength {
        /// The policy's parameter dimension.
        expected: usize,
        /// The length passed.
        found: usize,
    },
    /// The behaviour policy gave probability zero to an action that was taken, or one that
    /// rounds to zero in f64 (log b below about -745), which would make rho_t = pi / b
    /// infinite.
    #[error(
        "episode {episode}, step {step}: the behaviour policy gives probability zero to the action {action} that was taken"
    )]
    ZeroBehaviourProbability {
        /// Episode.
        episode: usize,
        /// Step t.
        step: usize,
        /// The action a_t, as [`Action::describe`](crate::Action::describe) writes it.
        action: String,
    },
    /// theta contains NaN or infinity.
    #[error("theta[{index}] = {value} is not finite")]
    NonFiniteTheta {
        /// The coordinate.
        index: usize,
        /// Its value.
        value: f64,
    },
    /// A policy returned a log-probability that is NaN or +infinity.
    #[error(
        "episode {episode}, step {step}: log pi(a = {action} | s) = {value} is not a valid log-probability"
    )]
    InvalidLogProbability {
        /// Episode.
        episode: usize,
        /// Step t.
        step: usize,
        /// The action, as [`Action::describe`](crate::Action::describe) writes it.
        action: String,
        /// The value returned.
        value: f64,
    },
    /// An action that does not belong to the policy: a discrete action outside
    /// `0..action_count`, or a continuous one of the wrong length or with a non-finite entry.
    #[error("episode {episode}, step {step}: {reason}")]
    InvalidAction {
        /// Episode.
        episode: usize,
        /// Step t.
        step: usize,
        /// What is wrong, naming the value ([`Action::check`](crate::Action::check)).
        reason: String,
    },
    /// A reward that is NaN or infinite.
    #[error("episode {episode}, step {step}: reward {reward} is not finite")]
    NonFiniteReward {
        /// Episode.
        episode: usize,
        /// Step t (the reward is r_{t+1}).
        step: usize,
        /// The reward.
        reward: f64,
    },
    /// An encoding or value feature that is NaN or infinite.
    #[error("episode {episode}, step {step}: the {what} contains a non-finite number")]
    NonFiniteFeature {
        /// Episode.
        episode: usize,
        /// Step t.
        step: usize,
        /// "encoding" or "value features".
        what: &'static str,
    },
    /// A recorded trajectory's slices do not fit together.
    #[error("recorded trajectory: {what} has length {found}, but {expected} was expected")]
    TrajectoryShape {
        /// Which part.
        what: &'static str,
        /// The length that fits.
        expected: usize,
        /// The length passed.
        found: usize,
    },
    /// The environment failed.
    #[error("episode {episode}, step {step}: the environment failed")]
    Environment {
        /// Episode.
        episode: usize,
        /// Step t.
        step: usize,
        /// The environment's error.
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// A sigma schedule returned a negative or non-finite sigma.
    #[error(
        "episode {episode}: the sigma schedule returned {sigma}; sigma must be finite and >= 0"
    )]
    InvalidSigma {
        /// Episode.
        episode: usize,
        /// The value returned.
        sigma: f64,
    },
    /// A recorded trajectory handed to
    /// [`Trajectory::from_recorded`](crate::Trajectory::from_recorded) gives a sigma that is
    /// negative or not finite.
    #[error("recorded trajectory of episode {episode}: sigma = {sigma} must be finite and >= 0")]
    InvalidRecordedSigma {
        /// The episode it reports.
        episode: usize,
        /// Its sigma.
        sigma: f64,
    },
    /// A start-weight rule wrote a negative or non-finite g_t.
    #[error("episode {episode}, step {step}: start weight g = {value} must be finite and >= 0")]
    InvalidStartWeight {
        /// Episode.
        episode: usize,
        /// Step t.
        step: usize,
        /// The value written.
        value: f64,
    },
    /// A block schedule chose a parameter range that is empty or out of bounds.
    #[error("parameter block {start}..{end} is empty or exceeds the {parameter_dim} parameters")]
    InvalidBlock {
        /// Start of the range.
        start: usize,
        /// End of the range.
        end: usize,
        /// The policy's parameter dimension.
        parameter_dim: usize,
    },
    /// The store holds no trajectory.
    #[error("the trajectory store is empty: there is nothing to estimate the gradient from")]
    NoTrajectories,
    /// The critic failed (singular or ill-conditioned A, overflowing trace, ...).
    #[error("episode {episode}, policy-improvement iteration {iteration}: the critic failed")]
    Critic {
        /// Episode.
        episode: usize,
        /// Iteration m within the episode, from 0.
        iteration: usize,
        /// The critic's error.
        #[source]
        source: LstdError,
    },
    /// A policy was constructed with a shape it cannot have.
    #[error("invalid policy shape: {what} = {value}: {reason}")]
    InvalidPolicyShape {
        /// Which dimension.
        what: &'static str,
        /// The value passed.
        value: usize,
        /// Why it is refused.
        reason: &'static str,
    },
    /// The critic's buffers for this policy cannot be allocated (the value features plus the
    /// parameters make a dimension q too large for memory).
    #[error("the critic of dimension {dim} (value features + parameters) cannot be set up")]
    CriticSetup {
        /// The critic dimension q.
        dim: usize,
        /// What lstdq reported.
        #[source]
        source: LstdError,
    },
    /// A trajectory handed to the learner was recorded for a policy of another shape.
    #[error(
        "the trajectory does not fit this policy: its {what} is {found}, the policy's is {expected}"
    )]
    ForeignTrajectory {
        /// Which dimension differs.
        what: &'static str,
        /// The policy's value.
        expected: usize,
        /// The trajectory's value.
        found: usize,
    },
    /// An observation that the policy cannot encode (for example, too short).
    #[error("episode {episode}, step {step}: {reason}")]
    InvalidObservation {
        /// Episode index.
        episode: usize,
        /// Time step t.
        step: usize,
        /// What is wrong with it, from [`Policy::check_observation`](crate::Policy::check_observation).
        reason: String,
    },
    /// Behaviour parameters cannot be drawn: theta and Xi differ in length, or theta or sigma
    /// is not finite (eq. 21).
    #[error("cannot draw behaviour parameters Xi ~ N(theta, sigma^2 I): {reason}")]
    InvalidBehaviourDraw {
        /// What is wrong.
        reason: String,
    },
    /// A feature map, observation box, normaliser or action bound that cannot work, or a
    /// normaliser state that is not one.
    #[error("invalid {what}: {reason}")]
    InvalidFeatures {
        /// Which argument.
        what: &'static str,
        /// Why, naming the value.
        reason: String,
    },
    /// A policy method was called with an action that does not belong to the policy (see
    /// [`Policy::checked_log_probability`](crate::Policy::checked_log_probability)).
    #[error("the policy was called with an action that is not its own: {reason}")]
    PolicyAction {
        /// What is wrong, naming the value.
        reason: String,
    },
    /// A policy method was called with inputs of the wrong shape (see
    /// [`Policy::checked_log_probability`](crate::Policy::checked_log_probability)).
    #[error("the policy was called with {what} = {found}, but {expected} was expected")]
    PolicyCall {
        /// Which input.
        what: &'static str,
        /// What the policy needs.
        expected: usize,
        /// What was passed.
        found: usize,
    },
    /// A policy method returned a value that is not a log-probability (NaN or positive),
    /// because theta x encoding overflowed `f64`.
    #[error(
        "the policy's log-probability of action {action} is {value}: theta or the encoding is too large for f64"
    )]
    PolicyValue {
        /// The action, as [`Action::describe`](crate::Action::describe) writes it.
        action: String,
        /// The value computed.
        value: f64,
    },
    /// A slice handed to a feature map, a normaliser, action bounds, a start-weight rule or a
    /// task wrapper has another length than the one it is made for.
    #[error("{what} has {found} entries, but {expected} were expected")]
    Length {
        /// Which argument.
        what: &'static str,
        /// The length it needs.
        expected: usize,
        /// The length passed.
        found: usize,
    },
    /// A slice handed to one of the checked calls of a feature map, a normaliser or action
    /// bounds holds NaN or an infinity.
    #[error("{what}[{index}] = {value} is not finite")]
    NonFiniteInput {
        /// Which argument.
        what: &'static str,
        /// The first bad entry.
        index: usize,
        /// Its value.
        value: f64,
    },
    /// A number outside the domain of the function it was handed to.
    #[error("{what} = {value}: {reason}")]
    InvalidArgument {
        /// Which argument.
        what: &'static str,
        /// Its value.
        value: f64,
        /// What it must be.
        reason: &'static str,
    },
    /// The update produced a non-finite theta.
    #[error("episode {episode}, iteration {iteration}: the update made theta non-finite")]
    NonFiniteUpdate {
        /// Episode.
        episode: usize,
        /// Iteration.
        iteration: usize,
    },
}
