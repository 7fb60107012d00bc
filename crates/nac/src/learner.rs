//! The [`Learner`] trait: what every learner of this crate offers to the code that drives it,
//! and what the learners share beneath it: their state, the collection of an episode into the
//! store (Algorithm 2, lines 4-10), the check of theta and the step of line 31.

use std::time::Instant;

use lstdq::EpisodeEnd;
use rand::Rng;

use crate::collect::collect;
use crate::{
    CriticFailure, Environment, EpisodeRecord, Iteration, LearningConstants, NacError,
    NaturalGradient, Policy, StepSize, Trajectory, TrajectoryStore,
};

/// A policy-gradient learner driven one learning episode at a time: [`OffNac`](crate::OffNac)
/// (Algorithm 2) and [`OnNac`](crate::OnNac) (the on-policy baseline).
///
/// An experiment written against this trait runs either learner unchanged.
pub trait Learner {
    /// The policy family pi_theta.
    type Policy: Policy;

    /// One learning episode: collect a trajectory in `env`, then improve theta. The record
    /// holds every policy-improvement iteration's outcome, including the iterations whose
    /// critic failed (theta held). An `Err` means the episode itself failed (the environment,
    /// the policy or an update that would make theta non-finite); the learner stays usable.
    fn run_episode<E, R>(&mut self, env: &mut E, rng: &mut R) -> Result<EpisodeRecord, NacError>
    where
        E: Environment<
                Observation = <Self::Policy as Policy>::Observation,
                Action = <Self::Policy as Policy>::Action,
            >,
        R: Rng;

    /// The current target parameters theta.
    fn theta(&self) -> &[f64];

    /// Sets theta (to evaluate a policy, or to restart from saved parameters).
    fn set_theta(&mut self, theta: &[f64]) -> Result<(), NacError>;

    /// The policy family.
    fn policy(&self) -> &Self::Policy;

    /// The stored trajectories, newest first: the last K for off-NAC, the last episode's for
    /// on-NAC.
    fn store(&self) -> &TrajectoryStore<<Self::Policy as Policy>::Action>;

    /// The step rule, the critic's constants and the episode length.
    fn constants(&self) -> &LearningConstants;

    /// The index l of the next episode.
    fn episode(&self) -> usize;
}

/// What every learner of this crate keeps: the policy family, theta, the stored trajectories,
/// the index l of the next episode and whether the last one ended in a terminal state.
pub(crate) struct LearnerState<P: Policy> {
    pub(crate) policy: P,
    pub(crate) theta: Vec<f64>,
    pub(crate) store: TrajectoryStore<P::Action>,
    pub(crate) episode: usize,
    pub(crate) last_terminal: bool,
}

impl<P: Policy> LearnerState<P> {
    /// The state before episode 0 (theta_0 checked by the learner's constructor).
    pub(crate) fn new(policy: P, theta0: Vec<f64>, capacity: usize) -> Self {
        Self {
            policy,
            theta: theta0,
            store: TrajectoryStore::new(capacity),
            episode: 0,
            last_terminal: false,
        }
    }

    /// Sets theta after checking its length and values.
    pub(crate) fn set_theta(&mut self, theta: &[f64]) -> Result<(), NacError> {
        check_theta(&self.policy, theta)?;
        self.theta.copy_from_slice(theta);
        Ok(())
    }

    /// A trajectory to collect the next episode into, reusing the buffers of the one the store
    /// dismissed last.
    fn next_trajectory(&mut self) -> Trajectory<P::Action> {
        self.store.take_spare().unwrap_or_else(|| {
            Trajectory::empty(
                self.policy.encoding_dim(),
                self.policy.value_dim(),
                self.policy.parameter_dim(),
            )
        })
    }

    /// The part of a learning episode both learners share (Algorithm 2, lines 4-10): generate
    /// a trajectory of at most `max_steps` steps in `env` with the behaviour policy
    /// (`Some((xi, sigma))`: the parameters Xi drawn with sigma, off-NAC's; `None`: the target
    /// policy itself, theta with sigma 0, on-NAC's), let `start_weights` set its g (line 9),
    /// store it as D^1 and advance the episode index l. The record it returns has the
    /// episode's outcome, with no iterations yet and theta still to be written; `clock` is
    /// the episode's start, for the collection time.
    ///
    /// On an error nothing is stored and l stays.
    pub(crate) fn collect_episode<E, R>(
        &mut self,
        env: &mut E,
        rng: &mut R,
        behaviour: Option<(&[f64], f64)>,
        max_steps: usize,
        clock: Instant,
        start_weights: impl FnOnce(&mut Trajectory<P::Action>) -> Result<(), NacError>,
    ) -> Result<EpisodeRecord, NacError>
    where
        E: Environment<Observation = P::Observation, Action = P::Action>,
        R: Rng,
    {
        let l = self.episode;
        // Lines 4-8, reusing the buffers of the trajectory dismissed last.
        let mut trajectory = self.next_trajectory();
        let (xi, sigma) = behaviour.unwrap_or((&self.theta, 0.0));
        collect(
            &self.policy,
            env,
            xi,
            sigma,
            max_steps,
            l,
            self.last_terminal,
            rng,
            &mut trajectory,
        )?;
        // Line 9.
        start_weights(&mut trajectory)?;
        self.last_terminal = trajectory.end() == EpisodeEnd::Terminal;
        let mut record = EpisodeRecord {
            episode: l,
            steps: trajectory.len(),
            started_fresh: trajectory.started_fresh(),
            terminal: self.last_terminal,
            total_reward: trajectory.total_reward(),
            collisions: trajectory.collisions(),
            successes: trajectory.successes(),
            sigma,
            behaviour_theta: xi.to_vec(),
            theta: Vec::new(),
            iterations: Vec::new(),
            stored_trajectories: 0,
            collect_time: clock.elapsed(),
        };
        // Lines 2 and 10: store as D^1, dismissing the oldest.
        self.store.push(trajectory);
        self.episode += 1;
        record.stored_trajectories = self.store.len();
        Ok(record)
    }
}

impl<P: Policy> LearnerState<P> {
    /// An on-policy learning episode (on-NAC's and the episodic baselines'): the target
    /// policy itself generates it, with the start weight g_0 = 1 and zero after, so that the
    /// stored trajectory is what on-NAC stores ([`LearnerState::collect_episode`]).
    pub(crate) fn collect_on_policy<E, R>(
        &mut self,
        env: &mut E,
        rng: &mut R,
        max_steps: usize,
        clock: Instant,
    ) -> Result<EpisodeRecord, NacError>
    where
        E: Environment<Observation = P::Observation, Action = P::Action>,
        R: Rng,
    {
        self.collect_episode(env, rng, None, max_steps, clock, |trajectory| {
            trajectory.start_weights.fill(0.0);
            trajectory.start_weights[0] = 1.0;
            Ok(())
        })
    }

    /// Line 31 for a learner that updates the whole of theta: the step of `step_size` on an
    /// estimate, or [`Iteration::Held`] over every parameter with theta unchanged where the
    /// estimate failed. Only an update that would make theta non-finite is an error.
    pub(crate) fn step_or_hold(
        &mut self,
        estimate: Result<NaturalGradient, impl Into<CriticFailure>>,
        step_size: &StepSize,
        episode: usize,
    ) -> Result<Iteration, NacError> {
        Ok(match estimate {
            Ok(gradient) => {
                let step_factor = step_size.factor(&gradient);
                apply_step(&mut self.theta, &gradient, step_factor, episode, 0)?;
                Iteration::Stepped {
                    gradient,
                    step_factor,
                }
            }
            Err(failure) => Iteration::Held {
                block: 0..self.policy.parameter_dim(),
                failure: failure.into(),
            },
        })
    }
}

/// theta of the policy's length with every entry finite ([`NacError::ParameterLength`],
/// [`NacError::NonFiniteTheta`] otherwise): the one check of theta the learners make, at
/// construction and in [`Learner::set_theta`], before their hot loops use it unchecked.
pub(crate) fn check_theta<P: Policy>(policy: &P, theta: &[f64]) -> Result<(), NacError> {
    if theta.len() != policy.parameter_dim() {
        return Err(NacError::ParameterLength {
            expected: policy.parameter_dim(),
            found: theta.len(),
        });
    }
    if let Some(index) = theta.iter().position(|v| !v.is_finite()) {
        return Err(NacError::NonFiniteTheta {
            index,
            value: theta[index],
        });
    }
    Ok(())
}

/// Algorithm 2, line 31: theta[block] <- theta[block] + `factor` eta, or
/// [`NacError::NonFiniteUpdate`] with theta unchanged when a coordinate would not be finite.
pub(crate) fn apply_step(
    theta: &mut [f64],
    gradient: &NaturalGradient,
    factor: f64,
    episode: usize,
    iteration: usize,
) -> Result<(), NacError> {
    let block = gradient.block.clone();
    let updated: Vec<f64> = theta[block.clone()]
        .iter()
        .zip(&gradient.eta)
        .map(|(t, e)| t + factor * e)
        .collect();
    if updated.iter().any(|v| !v.is_finite()) {
        return Err(NacError::NonFiniteUpdate { episode, iteration });
    }
    theta[block].copy_from_slice(&updated);
    Ok(())
}

/// The [`Learner`] methods that read [`LearnerState`] (a field `state`), the same for every
/// learner.
macro_rules! learner_state_accessors {
    () => {
        fn theta(&self) -> &[f64] {
            &self.state.theta
        }

        fn set_theta(&mut self, theta: &[f64]) -> Result<(), NacError> {
            self.state.set_theta(theta)
        }

        fn policy(&self) -> &P {
            &self.state.policy
        }

        fn store(&self) -> &TrajectoryStore<P::Action> {
            &self.state.store
        }

        fn episode(&self) -> usize {
            self.state.episode
        }
    };
}
pub(crate) use learner_state_accessors;
