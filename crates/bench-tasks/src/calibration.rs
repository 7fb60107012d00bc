//! The controllers the simulator is calibrated against, and a rollout that measures them.
//!
//! [`PaperPolicy`] is the paper's stochastic impulse policy, eq. 28-30 (the shared
//! implementation of `hier-policy`), with the two published parameter vectors [`THETA_BEFORE`]
//! and [`THETA_AFTER`] (section 4.2). [`WallAvoider`] is a hand-written controller that turns away from near
//! walls; [`NeverTurn`] never sends an impulse.

use crate::{CrankConfig, CrankTask, EpisodeEnd, Outcome, TaskError};
use cpg_snake::{LinkPose, Observation, Point};
use hier_policy::FlatCpgPolicy;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::{PI, TAU};
use std::ops::ControlFlow;

pub use hier_policy::{THETA_AFTER, THETA_BEFORE};

/// Eq. 29-30: the probability of an impulse,
/// `p = 1 / (1 + exp(-Psi0 cos(Lambda - 1.5) + 10))`, `Psi0 = sum_i theta_i (psi_i - psi_{i+4})`,
/// by the shared implementation in `hier-policy`.
pub fn impulse_probability(theta: &[f64; 4], obs: &Observation) -> f64 {
    FlatCpgPolicy::four().impulse_probability(theta, &crate::learning::to_policy_observation(obs))
}

/// A controller for the calibration rollouts.
pub trait Controller {
    /// The action (0 or 1) for observation `obs`; `rng` is the controller's own generator.
    fn act(&mut self, obs: &Observation, rng: &mut ChaCha8Rng) -> usize;
}

/// The paper's policy, eq. 28: `a ~ Bernoulli(p)` with `p` from [`impulse_probability`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PaperPolicy {
    /// theta_1..theta_4.
    pub theta: [f64; 4],
}

impl Controller for PaperPolicy {
    fn act(&mut self, obs: &Observation, rng: &mut ChaCha8Rng) -> usize {
        usize::from(rng.random::<f64>() < impulse_probability(&self.theta, obs))
    }
}

/// Never sends an impulse: the robot goes straight.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct NeverTurn;

impl Controller for NeverTurn {
    fn act(&mut self, _obs: &Observation, _rng: &mut ChaCha8Rng) -> usize {
        0
    }
}

/// A hand-written wall avoider. When the nearest wall is closer than `near` (m) or lies
/// within `ahead` (rad) of straight ahead, it turns away from it: a left turn when the wall is
/// on the right (nu in [pi, 2 pi)), a right turn when it is on the left. A turn is a burst of
/// impulses sent while the CPG phase is in the window that turns the robot that way
/// (`cos(Lambda - 1.5) > 0.5` for left, `< -0.5` for right, the paper's own phase rule, eq. 29).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WallAvoider {
    /// Distance below which the robot turns away from the wall (m).
    pub near: f64,
    /// Angular half-width of "ahead" (rad).
    pub ahead: f64,
}

impl Default for WallAvoider {
    fn default() -> Self {
        Self {
            near: 0.7,
            ahead: 1.0,
        }
    }
}

impl Controller for WallAvoider {
    fn act(&mut self, obs: &Observation, _rng: &mut ChaCha8Rng) -> usize {
        let wall_on_right = obs.nu >= PI;
        // Angle of the wall from straight ahead, in [0, pi].
        let off_ahead = if wall_on_right { TAU - obs.nu } else { obs.nu };
        let threatened = obs.d < self.near || off_ahead < self.ahead;
        if !threatened {
            return 0;
        }
        let c = (obs.lambda - 1.5).cos();
        usize::from(if wall_on_right { c > 0.5 } else { c < -0.5 })
    }
}

/// One row of a rollout's trace.
#[derive(Debug, Clone, PartialEq)]
pub struct TraceRow {
    /// Observation before the action.
    pub observation: Observation,
    /// The action taken.
    pub action: usize,
    /// Head position after the step.
    pub head: Point,
    /// Whether this step passed the exit.
    pub passed: bool,
}

/// What a calibration rollout measured.
#[derive(Debug, Clone, PartialEq)]
pub struct RolloutSummary {
    /// Steps simulated.
    pub steps: usize,
    /// Step (1-based) of the first pass, if any.
    pub first_pass_step: Option<usize>,
    /// Number of passes.
    pub passes: u64,
    /// Step of the first wall contact, if any.
    pub first_contact_step: Option<usize>,
    /// Steps in contact with a wall (only more than one under `WallRule::Continue`).
    pub contact_steps: usize,
    /// Impulses sent.
    pub impulses: usize,
    /// Highest progress along the centre line reached before the first pass (m).
    pub max_progress: f64,
    /// Per-step trace, when asked for.
    pub trace: Vec<TraceRow>,
    /// Body outlines (link poses) every `snapshot_every` steps, when asked for.
    pub bodies: Vec<(usize, Vec<LinkPose>)>,
}

/// What a rollout's observer sees: the task at the start (`step` 0, no outcome) and after
/// each step `t` (with the action of step `t` and its outcome).
#[derive(Debug, Clone, Copy)]
pub struct RolloutStep<'a> {
    /// Control steps taken so far.
    pub step: usize,
    /// The action of this step (`None` at the start).
    pub action: Option<usize>,
    /// What this step reported (`None` at the start).
    pub outcome: Option<&'a Outcome>,
    /// The task after the step: the robot's links, sensor and phase.
    pub task: &'a CrankTask,
}

/// Runs `controller` in one long episode of `max_steps` from a start state of `config`
/// (the task seeded with `seed`, the controller's generator with `seed + 1`), as in the
/// paper's 13,000-step control task of figure 3. Under `WallRule::EndEpisode` the run stops at
/// the first wall contact; after a pass the course restarts and the run goes on.
/// `record` keeps the per-step trace and a body outline every 1000 steps, and after every
/// contact.
pub fn rollout<C: Controller>(
    config: &CrankConfig,
    seed: u64,
    controller: &mut C,
    max_steps: usize,
    record: bool,
) -> Result<RolloutSummary, TaskError> {
    rollout_with(config, seed, controller, max_steps, record, |_| {
        ControlFlow::Continue(())
    })
}

/// [`rollout`], showing `observer` the task at the start and after every step; the rollout
/// stops early when the observer returns `ControlFlow::Break` (after that step is counted).
pub fn rollout_with<C, F>(
    config: &CrankConfig,
    seed: u64,
    controller: &mut C,
    max_steps: usize,
    record: bool,
    mut observer: F,
) -> Result<RolloutSummary, TaskError>
where
    C: Controller,
    F: FnMut(&RolloutStep<'_>) -> ControlFlow<()>,
{
    let config = CrankConfig {
        episode_length: max_steps,
        ..config.clone()
    };
    let mut task = CrankTask::new(config, seed)?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed.wrapping_add(1));
    let mut obs = task.begin_episode()?.observation;
    let mut s = RolloutSummary {
        steps: 0,
        first_pass_step: None,
        passes: 0,
        first_contact_step: None,
        contact_steps: 0,
        impulses: 0,
        max_progress: task.progress(),
        trace: Vec::new(),
        bodies: Vec::new(),
    };
    if record {
        s.bodies.push((0, task.snake().link_poses()));
    }
    let start = RolloutStep {
        step: 0,
        action: None,
        outcome: None,
        task: &task,
    };
    if observer(&start).is_break() {
        return Ok(s);
    }
    for t in 1..=max_steps {
        let a = controller.act(&obs, &mut rng);
        let out = task.step(a)?;
        s.steps = t;
        s.impulses += a;
        if out.contact {
            s.contact_steps += 1;
            s.first_contact_step.get_or_insert(t);
        }
        if out.passed {
            s.passes += 1;
            s.first_pass_step.get_or_insert(t);
        }
        if s.first_pass_step.is_none() {
            s.max_progress = s.max_progress.max(out.progress);
        }
        if record {
            s.trace.push(TraceRow {
                observation: obs,
                action: a,
                head: task.snake().head(),
                passed: out.passed,
            });
            if t % 1000 == 0 || out.end == Some(EpisodeEnd::Crash) {
                s.bodies.push((t, task.snake().link_poses()));
            }
        }
        obs = out.observation;
        let view = RolloutStep {
            step: t,
            action: Some(a),
            outcome: Some(&out),
            task: &task,
        };
        if observer(&view).is_break() || out.end.is_some() {
            break;
        }
    }
    Ok(s)
}
