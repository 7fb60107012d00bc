//! The task's typed errors.

use cpg_snake::SnakeError;
use thiserror::Error;

/// Everything that can go wrong with a [`crate::CrankTask`].
#[derive(Debug, Clone, PartialEq, Error)]
pub enum TaskError {
    /// The simulator refused a parameter, a pose or an action, or blew up.
    #[error("simulator: {0}")]
    Snake(#[from] SnakeError),
    /// A task setting is outside its range.
    #[error("invalid task setting `{name}` = {value}: {reason}")]
    InvalidConfig {
        /// Field name in [`crate::CrankConfig`].
        name: &'static str,
        /// The offending value.
        value: f64,
        /// What the setting must satisfy.
        reason: &'static str,
    },
    /// `step` was called before the first `begin_episode`.
    #[error("no episode has begun: call begin_episode first")]
    NoEpisode,
    /// `step` was called after the episode ended (by its length or a crash).
    #[error("episode is over after {episode_step} steps: call begin_episode")]
    EpisodeOver {
        /// Steps taken in the finished episode.
        episode_step: usize,
    },
    /// A snapshot from another task was handed to `restore`.
    #[error("the snapshot belongs to a differently configured task: {difference}")]
    ForeignSnapshot {
        /// The first setting that differs.
        difference: String,
    },
    /// The policy parameters handed to [`crate::learning::evaluate`] do not fit the policy.
    #[error("policy parameters: {reason}")]
    InvalidTheta {
        /// What is wrong (length or a non-finite entry).
        reason: String,
    },
}
