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
    /// A start pose with a non-finite or out-of-range coordinate, heading or phase.
    #[error("invalid start pose: {what} = {value:?} {reason}")]
    InvalidPose {
        /// Which number of the pose: "head.x", "heading", ...
        what: &'static str,
        /// Its value.
        value: f64,
        /// What is wrong with it.
        reason: &'static str,
    },
    /// The start pose puts a link on a wall: the contact test would report contact before the
    /// first step.
    #[error(
        "the start pose puts link {link} (0 is the head) on wall segment {wall}: a robot must start clear of every wall, contact_margin included"
    )]
    StartsInContact {
        /// The first link found touching, head first.
        link: usize,
        /// Index of the wall segment it touches.
        wall: usize,
    },
    /// A link dimension that f32 cannot resolve at the coordinates of the scene: rapier would
    /// round it against the positions (a link length of 1e-14 m at 50 m does not move at all).
    #[error(
        "`{name}` = {value:?} m is too small for the scene, which reaches {coordinate:?} m from the origin: f32 resolves {spacing:e} m there, and a link dimension must span at least 1e4 such steps ({minimum:e} m)"
    )]
    LengthBelowResolution {
        /// Field name in [`crate::SnakeParams`].
        name: &'static str,
        /// The offending value.
        value: f64,
        /// The largest |x| or |y| of the scene (walls and the placed links).
        coordinate: f64,
        /// The spacing of f32 numbers at that coordinate.
        spacing: f64,
        /// The smallest value accepted in this scene.
        minimum: f64,
    },
    /// A wall segment that f32 cannot resolve at its own coordinates: its end points would
    /// round to (nearly) the same point in rapier while the f64 contact test sees a wall.
    #[error(
        "wall segment {index} is {length:e} m long, too short for f32 at its coordinates: it must be at least {minimum:e} m (1e4 f32 spacings at its farther end point)"
    )]
    WallTooShort {
        /// Index of the segment in the slice handed in.
        index: usize,
        /// Its length.
        length: f64,
        /// The shortest length accepted at its coordinates.
        minimum: f64,
    },
    /// An argument of a public function outside the simulator (the CPG, eq. 26, the angle
    /// reduction) is not finite or outside the range where f64 keeps it.
    #[error("invalid argument `{name}` = {value:?}: {reason}")]
    InvalidArgument {
        /// The argument's name.
        name: &'static str,
        /// The offending value.
        value: f64,
        /// What it must satisfy.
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
    /// The sensor was asked for a reading from non-finite or far points or a zero axis.
    #[error("invalid sensor input: {reason}")]
    InvalidSensorInput {
        /// What is wrong.
        reason: &'static str,
    },
}
