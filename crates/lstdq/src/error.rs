//! The one error type of the crate.

/// Everything that can go wrong in `lstdq`, with the numbers a user needs to find the cause.
///
/// `trajectory` counts the trajectories handed to one builder or recursive critic, from 0;
/// `step` is the time index t of the paper (0 for phi_0, r_1, rho_0 and g_0).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum LstdError {
    /// A learning constant is outside its range (gamma or lambda outside [0, 1], delta
    /// negative or not finite, a condition limit not above 1).
    #[error("parameter {name} = {value:?} is outside its range {range}")]
    InvalidParameter {
        /// The parameter's name as the paper writes it.
        name: &'static str,
        /// The value that was passed.
        value: f64,
        /// The admissible range, in words.
        range: &'static str,
    },
    /// The feature dimension q is zero.
    #[error("the feature dimension must be at least 1")]
    ZeroDimension,
    /// A trajectory has no transition (T = 0).
    #[error("trajectory {trajectory} is empty: it needs at least one transition")]
    EmptyTrajectory {
        /// Index of the trajectory.
        trajectory: usize,
    },
    /// An input slice does not have the length its dimensions call for.
    #[error("trajectory {trajectory}: {what} has length {found}, but {expected} was expected")]
    DimensionMismatch {
        /// Index of the trajectory.
        trajectory: usize,
        /// Which input: "features", "rewards", "rho", ...
        what: &'static str,
        /// The length that fits the other inputs.
        expected: usize,
        /// The length that was passed.
        found: usize,
    },
    /// A feature, reward or other input is NaN or infinite.
    #[error("trajectory {trajectory}, step {step}: {what} is not finite ({value})")]
    NonFinite {
        /// Index of the trajectory.
        trajectory: usize,
        /// Time step t.
        step: usize,
        /// Which input.
        what: &'static str,
        /// The offending value.
        value: f64,
    },
    /// An importance ratio rho_t is negative or not finite.
    #[error(
        "trajectory {trajectory}, step {step}: importance ratio rho = {value} must be finite and >= 0"
    )]
    InvalidRho {
        /// Index of the trajectory.
        trajectory: usize,
        /// Time step t.
        step: usize,
        /// The offending value.
        value: f64,
    },
    /// A start weight g_t is negative or not finite.
    #[error(
        "trajectory {trajectory}, step {step}: start weight g = {value} must be finite and >= 0"
    )]
    InvalidStartWeight {
        /// Index of the trajectory.
        trajectory: usize,
        /// Time step t.
        step: usize,
        /// The offending value.
        value: f64,
    },
    /// The eligibility trace grows beyond the range of `f64` (products of large rho, or
    /// huge features).
    #[error(
        "trajectory {trajectory}, step {step}: the eligibility trace overflows (bound {bound:e}); the importance ratios or the features are too large"
    )]
    TraceOverflow {
        /// Index of the trajectory.
        trajectory: usize,
        /// First step at which the bound is no longer finite.
        step: usize,
        /// The bound on the trace norm at that step.
        bound: f64,
    },
    /// The trace stays finite but its products with the features and rewards, summed into A
    /// and b, overflow `f64`: the rewards or the features are too large.
    #[error(
        "trajectory {trajectory}, step {step}: the sums z (phi - gamma rho phi')' and z r overflow (bound {bound:e}); the rewards or the features are too large"
    )]
    ProductOverflow {
        /// Index of the trajectory.
        trajectory: usize,
        /// First step at which the bound is no longer finite.
        step: usize,
        /// The bound on the summed products at that step.
        bound: f64,
    },
    /// A dimension so large that a buffer of the critic cannot be allocated: its size
    /// overflows `usize` or the memory is not available.
    #[error(
        "dimension {dim} is too large: the {what} cannot be allocated (its size overflows or the memory is not available)"
    )]
    TooLarge {
        /// Which buffer.
        what: &'static str,
        /// The dimension that was asked for.
        dim: usize,
    },
    /// The recursive inverse has lost its accuracy: w = B^-1 b no longer solves B w = b.
    /// Sherman-Morrison accumulates rounding errors that grow with the condition of B; the
    /// batch solve ([`Statistics::solve`](crate::Statistics::solve)) does not.
    #[error(
        "the recursive inverse has lost its accuracy: the relative residual ||B w - b|| / (||B|| ||w|| + ||b||) = {residual:e} exceeds {limit:e} (1-norm condition estimate {condition:e}); B is ill-conditioned or the features are badly scaled"
    )]
    LostAccuracy {
        /// The relative residual in the 1-norm.
        residual: f64,
        /// The largest residual accepted.
        limit: f64,
        /// ||B||_1 ||B^-1||_1 with the B^-1 that is kept.
        condition: f64,
    },
    /// Two statistics of different dimension were merged.
    #[error("cannot merge statistics of dimension {found} into statistics of dimension {expected}")]
    MergeMismatch {
        /// Dimension of the receiving statistics.
        expected: usize,
        /// Dimension of the other statistics.
        found: usize,
    },
    /// The accumulated statistics hold NaN or infinity (overflow while summing).
    #[error("the accumulated statistics are not finite")]
    NonFiniteStatistics,
    /// A + delta I is singular: no solution w exists.
    #[error("A + delta I is singular (1-norm condition estimate {condition:e})")]
    Singular {
        /// The condition estimate, infinite when a pivot is exactly zero.
        condition: f64,
    },
    /// A + delta I is so ill-conditioned that w would be meaningless.
    #[error(
        "A + delta I is ill-conditioned: 1-norm condition estimate {condition:e} exceeds the limit {limit:e}; increase delta or check the features"
    )]
    IllConditioned {
        /// The 1-norm condition estimate ||A||_1 ||A^-1||_1.
        condition: f64,
        /// The limit in force.
        limit: f64,
    },
    /// The Sherman-Morrison denominator 1 + y' B^-1 x vanished: the updated matrix is singular.
    #[error(
        "Sherman-Morrison update {update}: denominator 1 + y'B^-1 x = {denominator:e} is (numerically) zero; the updated matrix is singular"
    )]
    SingularUpdate {
        /// Index of the rank-one update, from 0.
        update: u64,
        /// The denominator.
        denominator: f64,
    },
    /// A sequence handed to a forward-view reference has no entry for the step asked for.
    #[error("{what} has {found} entries, but step t = {step} needs t + 1 of them")]
    TooShort {
        /// Which argument.
        what: &'static str,
        /// The step t asked for.
        step: usize,
        /// The length that was passed.
        found: usize,
    },
    /// A Sherman-Morrison update overflows `f64`: y' B^-1 x is not finite, so the update
    /// cannot be formed (which is not the same as a singular update).
    #[error(
        "Sherman-Morrison update {update}: y'B^-1 x = {product:e} is not finite; x, y or the kept inverse are too large for f64"
    )]
    UpdateOverflow {
        /// Index of the rank-one update, from 0.
        update: u64,
        /// y' B^-1 x as computed.
        product: f64,
    },
    /// A vector passed to a low-level routine has the wrong length.
    #[error("{what} has length {found}, but the dimension is {expected}")]
    VectorLength {
        /// Which argument.
        what: &'static str,
        /// The dimension q.
        expected: usize,
        /// The length that was passed.
        found: usize,
    },
}
