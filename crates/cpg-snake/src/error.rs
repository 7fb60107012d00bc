//! The simulator's typed errors.

use thiserror::Error;

/// Everything that can go wrong when building or stepping a [`crate::Snake`].
///
/// Every variant that arises while stepping carries the control-step index `step` (the number of
/// control steps completed before the failing call), so a caller can locate the failure in a
/// trajectory.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SnakeError {
    /// A physical or CPG parameter is not finite or outside its admissible range.
    #[error("invalid parameter `{name}` = {value:?}: {reason}")]
    InvalidParameter {
        /// Field name in [`crate::SnakeParams`].
        name: &'static str,
        /// The offending value.
        value: f64,
        /// What the parameter must satisfy.
        reason: &'static str,
    },
    /// A wall segment has a non-finite end point or zero length.
    #[error("wall segment {index} is invalid: {reason}")]
    InvalidWall {
        /// Index of the segment in the slice handed to [`crate::Snake::new`].
        index: usize,
        /// What is wrong with it.
        reason: &'static str,
    },
    /// No walls were given: the sensor (d, nu) needs at least one.
    #[error("at least one wall segment is needed for the sensor")]
    NoWalls,
    /// A start pose with a non-finite coordinate or heading.
    #[error("invalid start pose: {reason}")]
    InvalidPose {
        /// What is wrong with it.
        reason: &'static str,
    },
    /// An action outside {0, 1}.
    #[error("invalid action {action} at step {step}: the action must be 0 (omega0) or 1 (impulse)")]
    InvalidAction {
        /// Control-step index.
        step: u64,
        /// The action that was passed.
        action: usize,
    },
    /// The simulation produced a non-finite or runaway state.
    #[error("simulation blew up at step {step}: {what}")]
    BlowUp {
        /// Control-step index at which the state became invalid.
        step: u64,
        /// Which check failed.
        what: &'static str,
    },
    /// A snapshot from a differently configured simulator was handed to `restore`.
    #[error("the snapshot was taken of another simulator: {difference}")]
    ForeignSnapshot {
        /// The first parameter that differs, with both values, or that the walls differ.
        difference: String,
    },
    /// The sensor was asked for a reading from non-finite points or a zero axis.
    #[error("invalid sensor input: {reason}")]
    InvalidSensorInput {
        /// What is wrong.
        reason: &'static str,
    },
}
