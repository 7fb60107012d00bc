//! The [`Environment`] trait: an episodic task that the learners drive step by step.

use rand::Rng;

/// What happened during one step besides the reward, for the per-episode records and for
/// start-weight rules such as the collision window of section 4.3.
///
/// Both flags are generic "events": a task sets `collision` when something it wants
/// counted as a failure happened in this step (the crank task: the robot touched a wall), and
/// `success` when something it wants counted as an achievement happened (the crank task: the
/// robot passed through the course). The learners only count them and hand them to the
/// [`StartWeightRule`](crate::StartWeightRule); they never change the reward.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct StepInfo {
    /// A failure event in this step (a wall contact, for the crank task).
    pub collision: bool,
    /// A success event in this step (a pass through the course, for the crank task).
    pub success: bool,
}

/// The result of one environment step from s_t with action a_t.
#[derive(Clone, Debug, PartialEq)]
pub struct Step<O> {
    /// The next observation, of s_{t+1}.
    pub observation: O,
    /// The reward r_{t+1}.
    pub reward: f64,
    /// True when s_{t+1} is a terminal state s_E: the episode ends here, the critic does not
    /// bootstrap from s_{t+1}, and the next episode starts from a start state.
    pub terminal: bool,
    /// True when the task cut the episode at s_{t+1} without reaching a terminal state (a
    /// time limit of its own, as Gymnasium's `truncated`): the episode ends here, but the
    /// critic bootstraps from s_{t+1}. Whether the next episode may continue from s_{t+1}
    /// is [`Environment::resume`]'s to say. Ignored when `terminal` is set.
    pub truncated: bool,
    /// Events of this step.
    pub info: StepInfo,
}

/// An episodic task (Algorithm 2, lines 4-7).
///
/// Each learning episode first asks [`Environment::resume`] whether it can continue from where
/// the previous episode stopped (the paper's experiments do so unless the robot got stuck); if
/// not, or after a terminal step, it calls [`Environment::start`]. It then calls
/// [`Environment::step`] until a step is terminal or the episode's step limit T is reached.
pub trait Environment {
    /// What the policy sees.
    type Observation;
    /// What the policy chooses: `usize` for discrete actions, `Vec<f64>` for continuous ones
    /// (the policy's [`Policy::Action`](crate::Policy::Action)). A continuous action comes as
    /// the policy drew it, unbounded: a task with bounded actions clips it itself (the
    /// density of the stored action is the policy's, whatever the task did with it).
    type Action;
    /// The task's own failure type (a simulator blow-up, say).
    type Error: std::error::Error + Send + Sync + 'static;

    /// Puts the task in a start state s_0 ~ p(s_0) and returns its observation
    /// (Algorithm 2, line 4).
    fn start<R: Rng + ?Sized>(&mut self, rng: &mut R) -> Result<Self::Observation, Self::Error>;

    /// The observation of the current state if the next episode may continue from it, or
    /// `None` if it must begin at a start state (before the first episode, after a terminal
    /// state, or when the task judges itself stuck). A task that always restarts returns `None`.
    fn resume(&mut self) -> Option<Self::Observation>;

    /// Applies `action` in the current state s_t and returns r_{t+1} and s_{t+1}
    /// (Algorithm 2, line 6).
    fn step<R: Rng + ?Sized>(
        &mut self,
        action: &Self::Action,
        rng: &mut R,
    ) -> Result<Step<Self::Observation>, Self::Error>;
}
