//! Off-policy natural actor-critic, the paper's Algorithm 2.

use std::ops::Range;
use std::time::Instant;

use rand::seq::SliceRandom;
use rand::{Rng, RngCore};

use crate::behaviour::draw_behaviour;
use crate::estimate::Workspace;
use crate::learner::{LearnerState, apply_step, check_theta, learner_state_accessors};
use crate::policy::check_block;
use crate::start_weights::check_start_weights;
use crate::{
    Action, AllParameters, BlockSchedule, Environment, EpisodeRecord, Iteration, Learner,
    LearningConstants, NacError, NaturalGradient, Policy, SigmaSchedule, StartWeightRule,
    Trajectory, TrajectoryStore, ValidOffNacConfig,
};

/// The off-NAC learner (Algorithm 2): call [`Learner::run_episode`] once per learning
/// episode l = 0, 1, 2, ...
///
/// Per episode it draws the behaviour parameters Xi_l ~ N(theta_l, sigma_l^2 I) (line 3),
/// generates a trajectory with them (lines 4-8), sets its start weights g (line 9), stores it
/// among the last K (lines 2 and 10), and from episode K0 on runs M policy-improvement
/// iterations over all stored trajectories at the current theta (lines 11-32).
///
/// The sigma schedule, the start-weight rule and the block schedule default to the config's
/// built-ins and [`AllParameters`]; replace them with [`OffNac::with_sigma_schedule`],
/// [`OffNac::with_start_weight_rule`] and [`OffNac::with_block_schedule`] (the hierarchical
/// off-NAC of section 3.2 is a block schedule over tree layers).
pub struct OffNac<P: Policy> {
    state: LearnerState<P>,
    config: ValidOffNacConfig,
    xi: Vec<f64>,
    sigma_schedule: Box<dyn SigmaSchedule + Send>,
    start_rule: Box<dyn StartWeightRule<P::Action> + Send>,
    blocks: Box<dyn BlockSchedule + Send>,
    workspace: Workspace,
    start_weights: Vec<f64>,
}

impl<P: Policy> OffNac<P> {
    /// A learner for `policy` starting from theta_0 = `theta0`.
    pub fn new(policy: P, theta0: Vec<f64>, config: ValidOffNacConfig) -> Result<Self, NacError> {
        check_theta(&policy, &theta0)?;
        let settings = config.get();
        let workspace = Workspace::new(
            config.lstd_params(),
            config.solve_options(),
            settings.constants.delta_scale,
            settings.importance_weights,
            settings.critic_parallelism,
        );
        Ok(Self {
            xi: theta0.clone(),
            sigma_schedule: Box::new(settings.exploration),
            start_rule: Box::new(settings.start_weights),
            blocks: Box::new(AllParameters),
            workspace,
            start_weights: Vec::new(),
            state: LearnerState::new(policy, theta0, settings.capacity),
            config,
        })
    }

    /// Replaces the sigma schedule of eq. 21 (lines 3 and 33).
    pub fn with_sigma_schedule(mut self, schedule: Box<dyn SigmaSchedule + Send>) -> Self {
        self.sigma_schedule = schedule;
        self
    }

    /// Replaces the start-weight rule (line 9).
    pub fn with_start_weight_rule(
        mut self,
        rule: Box<dyn StartWeightRule<P::Action> + Send>,
    ) -> Self {
        self.start_rule = rule;
        self
    }

    /// Replaces the choice of trained coordinates per iteration (section 3.2, eq. 25).
    pub fn with_block_schedule(mut self, blocks: Box<dyn BlockSchedule + Send>) -> Self {
        self.blocks = blocks;
        self
    }

    /// The validated settings.
    pub fn config(&self) -> &ValidOffNacConfig {
        &self.config
    }

    /// Stores a trajectory collected elsewhere (see [`Trajectory::from_recorded`]) as D^1;
    /// its start weights are set by the learner's rule.
    pub fn push_trajectory(
        &mut self,
        mut trajectory: Trajectory<P::Action>,
    ) -> Result<(), NacError> {
        trajectory.check_fits(&self.state.policy)?;
        set_start_weights(&*self.start_rule, &mut self.start_weights, &mut trajectory)?;
        self.state.store.push(trajectory);
        Ok(())
    }

    /// The natural gradient at the current theta for the coordinates `block` from every
    /// stored trajectory (lines 14-30), without changing theta.
    pub fn natural_gradient(&mut self, block: Range<usize>) -> Result<NaturalGradient, NacError> {
        check_block(&block, self.state.policy.parameter_dim())?;
        self.estimate(block, self.state.episode, 0)
    }

    /// A diagnostic of the estimate's variance, outside Algorithm 2: the stored trajectories
    /// are split at random into two halves (a uniformly random permutation of the N stored
    /// ones, its first ceil(N / 2) and the rest), the natural gradient for `block` is
    /// estimated at the current theta from each half with the learner's own critic and
    /// constants, and the cosine similarity of the two etas is returned. The learner's theta,
    /// store and state are unchanged, and `rng` is the only source of randomness (pass one of
    /// its own and the learning is the same with or without the diagnostic).
    ///
    /// `None` with fewer than two stored trajectories, where a half's critic does not solve,
    /// or where an eta is zero. Errors: a bad block, and the errors of the estimate other
    /// than a critic's failure.
    pub fn split_half_cosine<R: Rng + ?Sized>(
        &mut self,
        block: Range<usize>,
        rng: &mut R,
    ) -> Result<Option<f64>, NacError> {
        check_block(&block, self.state.policy.parameter_dim())?;
        let n = self.state.store.len();
        if n < 2 {
            return Ok(None);
        }
        let mut order: Vec<usize> = (0..n).collect();
        order.shuffle(rng);
        let (first, second) = order.split_at(n.div_ceil(2));
        let mut etas = Vec::with_capacity(2);
        for half in [first, second] {
            let mut store = TrajectoryStore::new(half.len());
            // Oldest first, so that the half keeps the store's order (newest first).
            let mut members: Vec<usize> = half.to_vec();
            members.sort_unstable_by(|a, b| b.cmp(a));
            for &k in &members {
                // `order` holds positions 0..N in the newest-first order; D^k is 1-based.
                if let Some(t) = self.state.store.get(k + 1) {
                    store.push(t.clone());
                }
            }
            match self.workspace.estimate(
                &self.state.policy,
                &self.state.theta,
                block.clone(),
                &store,
                self.state.episode,
                0,
            ) {
                Ok(gradient) => etas.push(gradient.eta),
                Err(NacError::Critic { .. }) => return Ok(None),
                Err(e) => return Err(e),
            }
        }
        Ok(crate::norm::cosine(&etas[0], &etas[1]))
    }

    fn next_block(
        &mut self,
        episode: usize,
        iteration: usize,
        rng: &mut dyn RngCore,
    ) -> Result<Range<usize>, NacError> {
        let n = self.state.policy.parameter_dim();
        let block = self.blocks.block(episode, iteration, n, rng);
        check_block(&block, n)?;
        Ok(block)
    }

    fn estimate(
        &mut self,
        block: Range<usize>,
        episode: usize,
        iteration: usize,
    ) -> Result<NaturalGradient, NacError> {
        self.workspace.estimate(
            &self.state.policy,
            &self.state.theta,
            block,
            &self.state.store,
            episode,
            iteration,
        )
    }

    /// Line 31: theta[block] <- theta[block] + f eta.
    fn apply(
        &mut self,
        gradient: &NaturalGradient,
        episode: usize,
        iteration: usize,
    ) -> Result<f64, NacError> {
        let factor = self.config.get().constants.step_size.factor(gradient);
        apply_step(&mut self.state.theta, gradient, factor, episode, iteration)?;
        Ok(factor)
    }
}

/// Line 9: the start weights g of `trajectory` by `rule`, checked, written through `buffer`
/// (the learner's, so that steady-state episodes allocate none).
fn set_start_weights<A: Action>(
    rule: &(dyn StartWeightRule<A> + Send),
    buffer: &mut Vec<f64>,
    trajectory: &mut Trajectory<A>,
) -> Result<(), NacError> {
    let mut g = std::mem::take(buffer);
    g.clear();
    g.resize(trajectory.len(), 0.0);
    rule.start_weights(trajectory, &mut g);
    if let Err(e) = check_start_weights(trajectory.episode(), &g) {
        *buffer = g;
        return Err(e);
    }
    std::mem::swap(&mut trajectory.start_weights, &mut g);
    *buffer = g;
    Ok(())
}

impl<P: Policy> Learner for OffNac<P> {
    type Policy = P;

    /// One learning episode l of Algorithm 2 (lines 2-33), returning its record.
    ///
    /// An iteration whose critic fails is recorded as [`Iteration::Held`] (theta unchanged)
    /// and the next iteration runs. On an error the learner stays usable: a failed collection
    /// stores nothing.
    fn run_episode<E, R>(&mut self, env: &mut E, rng: &mut R) -> Result<EpisodeRecord, NacError>
    where
        E: Environment<Observation = P::Observation, Action = P::Action>,
        R: Rng,
    {
        let l = self.state.episode;
        let clock = Instant::now();
        // Line 3: Xi_l ~ N(theta_l, sigma_l^2 I).
        let sigma = self.sigma_schedule.sigma(l);
        if !(sigma.is_finite() && sigma >= 0.0) {
            return Err(NacError::InvalidSigma { episode: l, sigma });
        }
        draw_behaviour(&self.state.theta, sigma, rng, &mut self.xi)?;
        // Lines 4-10: generate the trajectory, set its start weights, store it as D^1.
        let (rule, buffer) = (&*self.start_rule, &mut self.start_weights);
        let mut record = self.state.collect_episode(
            env,
            rng,
            Some((&self.xi, sigma)),
            self.config.get().constants.max_steps,
            clock,
            |trajectory| set_start_weights(rule, buffer, trajectory),
        )?;

        // Lines 11-32.
        let settings = self.config.get();
        if l >= settings.initial_trajectories {
            for iteration in 0..settings.iterations {
                let block = self.next_block(l, iteration, rng)?;
                let outcome = match self.estimate(block.clone(), l, iteration) {
                    Ok(gradient) => {
                        let step_factor = self.apply(&gradient, l, iteration)?;
                        Iteration::Stepped {
                            gradient,
                            step_factor,
                        }
                    }
                    Err(NacError::Critic { source, .. }) => Iteration::Held {
                        block,
                        failure: source.into(),
                    },
                    Err(e) => return Err(e),
                };
                record.iterations.push(outcome);
            }
        }
        record.theta = self.state.theta.clone();
        Ok(record)
    }

    learner_state_accessors!();

    fn constants(&self) -> &LearningConstants {
        &self.config.get().constants
    }
}
