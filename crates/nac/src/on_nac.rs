//! The on-policy NAC baseline (Peters and Schaal 2008; `docs/actor.md` describes the form
//! used here).

use std::time::{Duration, Instant};

use lstdq::{AdvantageTrajectory, LstdError, Statistics, StatisticsBuilder};
use rand::Rng;

use crate::estimate::{fisher_quadratic, scaled_solve};
use crate::learner::{LearnerState, check_theta, learner_state_accessors};
use crate::norm::euclidean_norm;
use crate::record::saturated_log_probability;
use crate::{
    Environment, EpisodeRecord, Learner, LearningConstants, NacError, NaturalGradient, Policy,
    TrajectoryStore, ValidOnNacConfig,
};

/// On-NAC: LSTD-Q(lambda) on samples of the current policy only, one update per episode.
///
/// Per episode: run the target policy pi_theta itself (no behaviour policy, rho = 1,
/// g_0 = 1); add the episode's statistics to the old ones scaled by the forgetting factor
/// beta, A <- beta A + A_new, b <- beta b + b_new; solve [v; eta] = (A + delta I)^{-1} b;
/// theta <- theta + alpha eta. With beta = 0 every gradient comes from one episode (unbiased,
/// high variance); beta > 0 reuses old statistics computed under old policies (biased).
/// Its [`Learner::store`] holds the last episode's trajectory only.
pub struct OnNac<P: Policy> {
    state: LearnerState<P>,
    config: ValidOnNacConfig,
    builder: StatisticsBuilder,
    statistics: Option<Statistics>,
    features: Vec<f64>,
    log_pi: Vec<f64>,
    ones: Vec<f64>,
    /// The forgetful number of samples in the statistics, N <- beta N + T.
    samples: f64,
}

impl<P: Policy> OnNac<P> {
    /// A learner for `policy` starting from theta_0 = `theta0`.
    pub fn new(policy: P, theta0: Vec<f64>, config: ValidOnNacConfig) -> Result<Self, NacError> {
        check_theta(&policy, &theta0)?;
        let q = policy.value_dim().saturating_add(policy.parameter_dim());
        Ok(Self {
            builder: StatisticsBuilder::new(q, config.lstd_params())
                .map_err(|source| NacError::CriticSetup { dim: q, source })?,
            statistics: None,
            features: Vec::new(),
            log_pi: Vec::new(),
            ones: Vec::new(),
            samples: 0.0,
            state: LearnerState::new(policy, theta0, 1),
            config,
        })
    }

    /// The validated settings.
    pub fn config(&self) -> &ValidOnNacConfig {
        &self.config
    }

    /// Adds the newest trajectory's statistics to the forgetful ones and solves.
    fn solve_newest(&mut self) -> Result<NaturalGradient, LstdError> {
        let settings = self.config.get();
        let trajectory = self
            .state
            .store
            .get(1)
            .expect("the episode's trajectory was stored before the critic runs");
        let t_len = trajectory.len();
        let clock = Instant::now();
        let n = self.state.policy.parameter_dim();
        let p = self.state.policy.value_dim();
        self.features.resize(t_len * n, 0.0);
        self.log_pi.resize(t_len, 0.0);
        self.state.policy.compatible_features_batch(
            &self.state.theta,
            trajectory.encodings(),
            trajectory.actions(),
            0..n,
            &mut self.features,
            &mut self.log_pi,
        );
        let saturated = self
            .log_pi
            .iter()
            .filter(|&&lp| saturated_log_probability(lp))
            .count();
        let recompute_time = clock.elapsed();

        let clock = Instant::now();
        let view = AdvantageTrajectory::new(
            p,
            trajectory.value_features(),
            n,
            &self.features,
            trajectory.rewards(),
            trajectory.end(),
        );
        self.builder.finish();
        self.builder.add_advantage(&view)?;
        let fresh = self.builder.finish();
        let (statistics, samples) = match self.statistics.take() {
            None => (fresh, t_len as f64),
            Some(mut old) => {
                old.scale(settings.forgetting)?;
                old.merge(&fresh)?;
                (old, settings.forgetting * self.samples + t_len as f64)
            }
        };
        self.samples = samples;
        let solution = scaled_solve(
            &self.config.solve_options(),
            settings.constants.delta_scale,
            samples,
        )
        .and_then(|solve| statistics.solve_with(&solve));
        self.statistics = Some(statistics);
        let solution = solution?;
        let critic_time: Duration = clock.elapsed();
        let (v, eta) = solution.w.split_at(p);
        // On-policy: every rho_t is one, so F is the plain average over the episode's steps.
        self.ones.resize(t_len, 1.0);
        let fisher_quadratic = fisher_quadratic(&self.features, &self.ones, eta, t_len as f64);
        let gradient = NaturalGradient {
            block: 0..n,
            eta: eta.to_vec(),
            value_weights: v.to_vec(),
            condition: solution.condition,
            eta_norm: euclidean_norm(eta),
            fisher_quadratic,
            samples,
            saturated_share: saturated as f64 / t_len as f64,
            // On-policy: every importance weight is one.
            effective_trajectories: 1.0,
            effective_steps: t_len as f64,
            recompute_time,
            critic_time,
        };
        Ok(gradient)
    }
}

impl<P: Policy> Learner for OnNac<P> {
    type Policy = P;

    /// One episode: collect with pi_theta, update the forgetful statistics, solve, step. A
    /// critic failure is recorded as [`Iteration::Held`](crate::Iteration::Held) and theta stays.
    fn run_episode<E, R>(&mut self, env: &mut E, rng: &mut R) -> Result<EpisodeRecord, NacError>
    where
        E: Environment<Observation = P::Observation, Action = P::Action>,
        R: Rng,
    {
        let l = self.state.episode;
        let clock = Instant::now();
        // The target policy itself generates the episode, from g_0 = 1.
        let mut record =
            self.state
                .collect_on_policy(env, rng, self.config.get().constants.max_steps, clock)?;
        let estimate = self.solve_newest();
        let iteration =
            self.state
                .step_or_hold(estimate, &self.config.get().constants.step_size, l)?;
        record.iterations.push(iteration);
        record.theta = self.state.theta.clone();
        Ok(record)
    }

    learner_state_accessors!();

    fn constants(&self) -> &LearningConstants {
        &self.config.get().constants
    }
}
