//! Episodic (Monte-Carlo) policy gradients: the baselines off-NAC is compared with, after
//! Peters and Schaal (2008), "Reinforcement learning of motor skills with policy gradients",
//! Neural Networks 21. `docs/baselines.md` gives the derivations and the choices made here.
//!
//! A batch holds the last N episodes of the target policy pi_theta itself. Episode i has
//! the steps t = 0 .. T_i - 1, the compatible features phi~_{i,t} = grad log pi_theta(a_t | s_t)
//! at the current theta, the score G_i = sum_t phi~_{i,t} and the discounted return
//! R_i = sum_t gamma^t r^i_{t+1}. Once N episodes are held, one of three estimates g of the
//! ascent direction is formed ([`GradientEstimator`]):
//!
//! - REINFORCE with the optimal per-component constant baseline,
//!   g_k = (1/N) sum_i G_ik (R_i - b_k), b_k = sum_i G_ik^2 R_i / sum_i G_ik^2;
//! - GPOMDP with the optimal time-dependent per-component baseline, with
//!   S_{i,t,k} = sum_{tau <= t} phi~_{i,tau,k},
//!   g_k = (1/N) sum_i sum_t S_{i,t,k} (gamma^t r^i_{t+1} - b_{t,k}),
//!   b_{t,k} = sum_i S_{i,t,k}^2 gamma^t r^i_{t+1} / sum_i S_{i,t,k}^2 over every episode,
//!   an ended one held at its last S with reward 0 up to the longest episode's length;
//! - eNAC, the least-squares fit R_i ~ G_i' w + J over the batch, whose w is the natural
//!   gradient F^{-1} grad J.
//!
//! theta then steps by the same [`StepSize`](crate::StepSize) rule as off-NAC's, and the
//! batch starts again from nothing: every estimate is on-policy.

mod estimators;

use std::time::Instant;

use lstdq::{RestartConvention, SolveOptions};
use rand::Rng;

use crate::learner::{LearnerState, check_theta};
use crate::{
    ConfigError, Environment, EpisodeRecord, Learner, LearningConstants, NacError, Policy,
    TrajectoryStore,
};
use estimators::Workspace;

/// Which Monte-Carlo estimate of the ascent direction a [`PolicyGradient`] forms from its
/// batch of N episodes (`docs/baselines.md` derives them).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "snake_case"))]
pub enum GradientEstimator {
    /// REINFORCE (Williams 1992): g = (1/N) sum_i G_i (R_i - b), the whole return times the
    /// whole score, with the optimal constant baseline b_k = sum_i G_ik^2 R_i / sum_i G_ik^2
    /// per component (b_k = 0 where no episode informs coordinate k).
    Reinforce,
    /// GPOMDP (Baxter and Bartlett 2001), the policy-gradient-theorem form: a reward is
    /// weighted by the score of the actions before it only, S_{i,t} = sum_{tau <= t}
    /// phi~_{i,tau}, with the optimal baseline per step t and component k.
    Gpomdp,
    /// Episodic natural actor-critic: w from R_i ~ G_i' w + J by (ridge) least squares; w
    /// estimates the natural gradient F^{-1} grad J directly.
    #[default]
    Enac,
}

/// The hyper-parameters of the episodic policy-gradient baselines. Build one (start from
/// [`PolicyGradientConfig::default`]), then [`PolicyGradientConfig::validate`] it.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct PolicyGradientConfig {
    /// The constants shared with off-NAC and on-NAC. Used: the step rule (with the Fisher
    /// matrix F of the batch's steps for the Fisher rules), gamma (the returns are
    /// discounted by gamma^t), T (`max_steps`) and, for eNAC, `max_condition`, the largest
    /// condition number of the regression's normal equations accepted. The critic's own
    /// constants lambda, delta and `delta_scale` are unused; they are still checked, so that
    /// one [`LearningConstants`] serves every learner of a comparison.
    pub constants: LearningConstants,
    /// Which estimate of the ascent direction.
    pub estimator: GradientEstimator,
    /// N >= 1: the episodes of one batch; theta is updated after every N-th episode.
    pub episodes_per_update: usize,
    /// Whether the estimator uses its baseline: the optimal baselines b_k and b_{t,k} of
    /// REINFORCE and GPOMDP, the offset J of eNAC's regression. Without it the REINFORCE and
    /// GPOMDP estimates are exactly unbiased; the optimal baselines are computed from the
    /// same episodes they are applied to, which biases g by a term of order 1/N (for a
    /// two-armed bandit at pi = 1/2, the mean of g is (1 - 1/N) grad J) in exchange for a lower
    /// variance. eNAC without J fits R_i ~ G_i' w through the origin.
    pub baseline: bool,
    /// The ridge r >= 0 of eNAC's regression, per episode: the normal equations of the batch
    /// mean, ((1/N) Phi' Phi + r diag(1, .., 1, 0)) [w; J] = (1/N) Phi' R with rows
    /// Phi_i = [G_i', 1], which is (Phi' Phi + N r D) [w; J] = Phi' R. The offset J is not
    /// shrunk. Per episode, so that the same r damps a batch of 5 and of 500 alike; 1e-6 by
    /// default, which keeps the system solvable when fewer episodes than parameters are held
    /// while moving w by a relative 1e-6 / Var(G) only. Unused by REINFORCE and GPOMDP.
    pub ridge: f64,
}

impl Default for PolicyGradientConfig {
    /// eNAC with its offset, N = 10 (off-NAC's default K, so that both estimate from the
    /// same number of episodes), ridge 1e-6 and the [`LearningConstants`] defaults.
    fn default() -> Self {
        Self {
            constants: LearningConstants::default(),
            estimator: GradientEstimator::Enac,
            episodes_per_update: 10,
            baseline: true,
            ridge: 1e-6,
        }
    }
}

impl PolicyGradientConfig {
    /// Checks N >= 1, the ridge finite and >= 0, and the shared [`LearningConstants`]
    /// (alpha > 0, T >= 1, and gamma, lambda, delta and the condition limit through lstdq,
    /// [`ConfigError::Critic`]).
    pub fn validate(&self) -> Result<ValidPolicyGradientConfig, ConfigError> {
        self.constants.validate(RestartConvention::StateRestart)?;
        if self.episodes_per_update == 0 {
            return Err(ConfigError::ZeroEpisodesPerUpdate);
        }
        if !(self.ridge.is_finite() && self.ridge >= 0.0) {
            return Err(ConfigError::InvalidRidge { ridge: self.ridge });
        }
        // The ridge enters the matrix itself (it spares J), so lstdq's delta is zero.
        let solve = SolveOptions::new(0.0)?.with_max_condition(self.constants.max_condition)?;
        Ok(ValidPolicyGradientConfig {
            config: self.clone(),
            solve,
        })
    }
}

/// A [`PolicyGradientConfig`] that passed validation; the learner accepts only this.
#[derive(Debug, Clone, PartialEq)]
pub struct ValidPolicyGradientConfig {
    config: PolicyGradientConfig,
    solve: SolveOptions,
}

impl ValidPolicyGradientConfig {
    /// The validated settings.
    pub fn get(&self) -> &PolicyGradientConfig {
        &self.config
    }
}

/// The episodic policy-gradient baselines (REINFORCE, GPOMDP, eNAC; [`GradientEstimator`])
/// as a [`Learner`]: code that drives [`OffNac`](crate::OffNac) or
/// [`OnNac`](crate::OnNac) drives it unchanged.
///
/// Per episode: run the target policy pi_theta itself (no behaviour policy, sigma = 0) for at
/// most T steps and keep the trajectory in the batch. After the N-th episode of a batch:
/// recompute the compatible features at theta, form the estimate g, step
/// theta <- theta + f g with the factor f of [`StepSize::factor`](crate::StepSize::factor)
/// (F the mean of phi~ phi~' over the batch's steps) and start a new batch. Episodes that end
/// no batch return a record without iterations; the N-th has one [`Iteration::Stepped`](crate::Iteration::Stepped), or
/// [`Iteration::Held`](crate::Iteration::Held) with theta unchanged when eNAC's system is singular or too
/// ill-conditioned or an estimate is not finite (a sum that overflowed f64).
///
/// An episode ends at a terminal step, at a step the task truncates, or after T steps; all
/// three are treated alike, as the end of the episode: nothing is bootstrapped. Whether the
/// next episode starts afresh or continues the state where the last one stopped is the
/// task's to say ([`Environment::resume`]), as for on-NAC and off-NAC, so that every learner
/// of a comparison sees the same episodes; a task that always restarts gives the textbook
/// estimators of the gradient of the expected return from the start distribution.
///
/// [`Learner::store`] holds the last N trajectories: right after an update exactly the batch
/// it used, between updates the batch being gathered (its newest entries) and the rest of the
/// last one, which the next update no longer uses ([`PolicyGradient::batch_len`] counts the
/// former). Keeping them, rather than emptying the store, lets their buffers be reused.
///
/// ```
/// use nac::{
///     Environment, GradientEstimator, Learner, LearningConstants, LinearSoftmax,
///     PolicyGradient, PolicyGradientConfig, Step, StepInfo, StepSize,
/// };
/// use rand::{Rng, SeedableRng};
///
/// /// A two-armed bandit as a one-step episodic task: arm 1 pays 1, arm 0 pays 0.
/// struct Bandit;
/// impl Environment for Bandit {
///     type Observation = Vec<f64>;
///     type Action = usize;
///     type Error = std::convert::Infallible;
///     fn start<R: Rng + ?Sized>(&mut self, _: &mut R) -> Result<Vec<f64>, Self::Error> {
///         Ok(vec![1.0])
///     }
///     fn resume(&mut self) -> Option<Vec<f64>> {
///         None
///     }
///     fn step<R: Rng + ?Sized>(&mut self, a: &usize, _: &mut R) -> Result<Step<Vec<f64>>, Self::Error> {
///         let info = StepInfo::default();
///         Ok(Step { observation: vec![1.0], reward: *a as f64, terminal: true, truncated: false, info })
///     }
/// }
///
/// let config = PolicyGradientConfig {
///     constants: LearningConstants {
///         step_size: StepSize::Plain { alpha: 1.0 },
///         gamma: 1.0,
///         max_steps: 1,
///         ..LearningConstants::default()
///     },
///     estimator: GradientEstimator::Enac,
///     episodes_per_update: 10,
///     ..PolicyGradientConfig::default()
/// }
/// .validate()?;
/// // theta is the logit of arm 0 against arm 1; start by preferring the bad arm.
/// let mut learner = PolicyGradient::new(LinearSoftmax::new(2, 1)?, vec![2.0], config)?;
/// let mut rng = rand::rngs::StdRng::seed_from_u64(1);
/// for l in 0..50 {
///     let record = learner.run_episode(&mut Bandit, &mut rng)?;
///     // One update after every tenth episode.
///     assert_eq!(record.iterations.len(), usize::from(l % 10 == 9));
/// }
/// assert!(learner.theta()[0] < 0.0, "it learned to prefer arm 1");
/// # Ok::<(), nac::NacError>(())
/// ```
pub struct PolicyGradient<P: Policy> {
    state: LearnerState<P>,
    config: ValidPolicyGradientConfig,
    workspace: Workspace,
    /// The episodes of the batch being gathered, 0..N.
    gathered: usize,
}

impl<P: Policy> PolicyGradient<P> {
    /// A learner for `policy` starting from theta_0 = `theta0` ([`NacError::ParameterLength`]
    /// or [`NacError::NonFiniteTheta`] for a theta_0 that does not fit).
    pub fn new(
        policy: P,
        theta0: Vec<f64>,
        config: ValidPolicyGradientConfig,
    ) -> Result<Self, NacError> {
        check_theta(&policy, &theta0)?;
        Ok(Self {
            state: LearnerState::new(policy, theta0, config.get().episodes_per_update),
            config,
            workspace: Workspace::default(),
            gathered: 0,
        })
    }

    /// The validated settings.
    pub fn config(&self) -> &ValidPolicyGradientConfig {
        &self.config
    }

    /// The number of episodes of the batch being gathered: 0 right after an update, N - 1
    /// before the episode that completes the batch.
    pub fn batch_len(&self) -> usize {
        self.gathered
    }
}

impl<P: Policy> Learner for PolicyGradient<P> {
    type Policy = P;

    /// One episode: collect with pi_theta; when it completes the batch, estimate, step and
    /// start a new batch.
    fn run_episode<E, R>(&mut self, env: &mut E, rng: &mut R) -> Result<EpisodeRecord, NacError>
    where
        E: Environment<Observation = P::Observation, Action = P::Action>,
        R: Rng,
    {
        let l = self.state.episode;
        let clock = Instant::now();
        let settings = self.config.get();
        // The target policy itself generates the episode. No estimator reads the start
        // weights; g_0 = 1 keeps the stored trajectory what on-NAC would store.
        let mut record =
            self.state
                .collect_on_policy(env, rng, settings.constants.max_steps, clock)?;
        self.gathered += 1;
        record.stored_trajectories = self.gathered;
        if self.gathered == settings.episodes_per_update {
            // The batch is used once, whatever the outcome: the next one is all new episodes.
            self.gathered = 0;
            let estimate = self.workspace.estimate(
                &self.state.policy,
                &self.state.theta,
                &self.state.store,
                settings,
                &self.config.solve,
            );
            let iteration = self
                .state
                .step_or_hold(estimate, &settings.constants.step_size, l)?;
            record.iterations.push(iteration);
        }
        record.theta = self.state.theta.clone();
        Ok(record)
    }

    fn theta(&self) -> &[f64] {
        &self.state.theta
    }

    /// Sets theta. A theta that differs from the current one (in any bit) drops the batch
    /// being gathered: its episodes came from another policy, and every estimate is
    /// on-policy.
    fn set_theta(&mut self, theta: &[f64]) -> Result<(), NacError> {
        let same = self.state.theta.len() == theta.len()
            && self
                .state
                .theta
                .iter()
                .zip(theta)
                .all(|(a, b)| a.to_bits() == b.to_bits());
        self.state.set_theta(theta)?;
        if !same {
            self.gathered = 0;
        }
        Ok(())
    }

    fn policy(&self) -> &P {
        &self.state.policy
    }

    /// The last N trajectories (see [`PolicyGradient`] for which of them the next update
    /// uses).
    fn store(&self) -> &TrajectoryStore<P::Action> {
        &self.state.store
    }

    fn constants(&self) -> &LearningConstants {
        &self.config.get().constants
    }

    fn episode(&self) -> usize {
        self.state.episode
    }
}
