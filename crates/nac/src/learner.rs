//! The [`Learner`] trait: what every learner of this crate offers to the code that drives it.

use rand::Rng;

use crate::off_nac::check_theta;
use crate::{
    Environment, EpisodeRecord, LearningConstants, NacError, Policy, Trajectory, TrajectoryStore,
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
    pub(crate) fn next_trajectory(&mut self) -> Trajectory<P::Action> {
        self.store.take_spare().unwrap_or_else(|| {
            Trajectory::empty(
                self.policy.encoding_dim(),
                self.policy.value_dim(),
                self.policy.parameter_dim(),
            )
        })
    }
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
