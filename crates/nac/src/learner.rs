//! The [`Learner`] trait: what every learner of this crate offers to the code that drives it.

use rand::Rng;

use crate::{Environment, EpisodeRecord, LearningConstants, NacError, Policy, TrajectoryStore};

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
        E: Environment<Observation = <Self::Policy as Policy>::Observation>,
        R: Rng;

    /// The current target parameters theta.
    fn theta(&self) -> &[f64];

    /// Sets theta (to evaluate a policy, or to restart from saved parameters).
    fn set_theta(&mut self, theta: &[f64]) -> Result<(), NacError>;

    /// The policy family.
    fn policy(&self) -> &Self::Policy;

    /// The stored trajectories, newest first: the last K for off-NAC, the last episode's for
    /// on-NAC.
    fn store(&self) -> &TrajectoryStore;

    /// The step rule, the critic's constants and the episode length.
    fn constants(&self) -> &LearningConstants;

    /// The index l of the next episode.
    fn episode(&self) -> usize;
}
