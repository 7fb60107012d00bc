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
    #[error("snapshot belongs to a differently configured task")]
    ForeignSnapshot,
}
