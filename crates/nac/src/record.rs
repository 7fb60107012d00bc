//! What the learners report: the natural-gradient estimate of one iteration and the
//! per-episode record.

use std::ops::Range;
use std::time::Duration;

/// One estimate of the natural gradient (Algorithm 2, lines 14-30).
#[derive(Debug, Clone, PartialEq)]
pub struct NaturalGradient {
    /// The block of theta it refers to.
    pub block: Range<usize>,
    /// eta, the natural gradient in the block's coordinates (line 30).
    pub eta: Vec<f64>,
    /// v, the critic's value weights on psi(s).
    pub value_weights: Vec<f64>,
    /// The 1-norm condition number of A + delta I.
    pub condition: f64,
    /// Kish's effective sample size (sum w)^2 / sum w^2 of the whole-trajectory importance
    /// weights w_k = prod_t rho^k_t over the stored trajectories: between 1 and their number.
    pub effective_trajectories: f64,
    /// The same over every stored step, of the per-decision weights c_t that multiply
    /// phi~_t in the trace (Algorithm 2, lines 20-23; c_t = prod_{m<=t} rho_m when g_0 = 1):
    /// between 1 and the number of stored steps.
    pub effective_steps: f64,
    /// Time spent recomputing rho and the compatible features (lines 15-18).
    pub recompute_time: Duration,
    /// Time spent in the critic: building A and b and solving (lines 20-30).
    pub critic_time: Duration,
}

/// One policy-improvement iteration (Algorithm 2, lines 14-31).
#[derive(Debug, Clone, PartialEq)]
pub struct Iteration {
    /// The estimate.
    pub gradient: NaturalGradient,
    /// The factor f of the step `theta[block] <- theta[block] + f eta` (alpha, or
    /// alpha / |eta| for the normalised step).
    pub step_factor: f64,
}

/// Everything an experiment plots about one learning episode.
#[derive(Debug, Clone, PartialEq)]
pub struct EpisodeRecord {
    /// The episode index l (from 0).
    pub episode: usize,
    /// T, the number of steps taken.
    pub steps: usize,
    /// Whether the episode began at a start state rather than continuing the last one.
    pub started_fresh: bool,
    /// Whether it ended in a terminal state (rather than at the step limit).
    pub terminal: bool,
    /// The return: the undiscounted sum of rewards r_1 + ... + r_T.
    pub total_reward: f64,
    /// The number of steps with a collision event (wall contacts, for the crank task).
    pub collisions: usize,
    /// The number of steps with a success event (passes, for the crank task).
    pub successes: usize,
    /// sigma of eq. 21 in this episode.
    pub sigma: f64,
    /// The behaviour parameters Xi the episode was run with.
    pub behaviour_theta: Vec<f64>,
    /// theta after this episode's updates.
    pub theta: Vec<f64>,
    /// The policy-improvement iterations run (empty before K0 trajectories are stored).
    pub iterations: Vec<Iteration>,
    /// The number of stored trajectories the iterations used.
    pub stored_trajectories: usize,
    /// Time spent generating the trajectory.
    pub collect_time: Duration,
}

impl EpisodeRecord {
    /// eta of the last iteration, if any.
    pub fn eta(&self) -> Option<&[f64]> {
        self.iterations.last().map(|i| &i.gradient.eta[..])
    }

    /// The effective number of trajectories of the last iteration, if any.
    pub fn effective_sample_size(&self) -> Option<f64> {
        self.iterations
            .last()
            .map(|i| i.gradient.effective_trajectories)
    }

    /// Total time spent: collection plus every iteration's recomputation and critic.
    pub fn time_spent(&self) -> Duration {
        self.collect_time
            + self
                .iterations
                .iter()
                .map(|i| i.gradient.recompute_time + i.gradient.critic_time)
                .sum::<Duration>()
    }
}
