//! The on-policy NAC baseline (Peters and Schaal 2008, as RECONSTRUCTION.md describes it).

use std::time::{Duration, Instant};

use lstdq::{AdvantageTrajectory, EpisodeEnd, Statistics, StatisticsBuilder};
use rand::Rng;

use crate::collect::collect;
use crate::off_nac::{apply_step, check_theta};
use crate::{
    Environment, EpisodeRecord, Iteration, NacError, NaturalGradient, Policy, Trajectory,
    ValidOnNacConfig,
};

/// On-NAC: LSTD-Q(lambda) on samples of the current policy only, one update per episode.
///
/// Per episode: run the target policy pi_theta itself (no behaviour policy, rho = 1,
/// g_0 = 1); add the episode's statistics to the old ones scaled by the forgetting factor
/// beta, A <- beta A + A_new, b <- beta b + b_new; solve [v; eta] = (A + delta I)^{-1} b;
/// theta <- theta + alpha eta. With beta = 0 every gradient comes from one episode (unbiased,
/// high variance); beta > 0 reuses old statistics computed under old policies (biased).
pub struct OnNac<P: Policy> {
    policy: P,
    config: ValidOnNacConfig,
    theta: Vec<f64>,
    builder: StatisticsBuilder,
    statistics: Option<Statistics>,
    trajectory: Trajectory,
    features: Vec<f64>,
    log_pi: Vec<f64>,
    episode: usize,
    last_terminal: bool,
}

impl<P: Policy> OnNac<P> {
    /// A learner for `policy` starting from theta_0 = `theta0`.
    pub fn new(policy: P, theta0: Vec<f64>, config: ValidOnNacConfig) -> Result<Self, NacError> {
        check_theta(&policy, &theta0)?;
        let q = policy.value_dim() + policy.parameter_dim();
        Ok(Self {
            builder: StatisticsBuilder::new(q, config.lstd_params()),
            trajectory: Trajectory::empty(
                policy.encoding_dim(),
                policy.value_dim(),
                policy.parameter_dim(),
            ),
            statistics: None,
            features: Vec::new(),
            log_pi: Vec::new(),
            episode: 0,
            last_terminal: false,
            theta: theta0,
            policy,
            config,
        })
    }

    /// The current parameters theta.
    pub fn theta(&self) -> &[f64] {
        &self.theta
    }

    /// The policy family.
    pub fn policy(&self) -> &P {
        &self.policy
    }

    /// The index of the next episode.
    pub fn episode(&self) -> usize {
        self.episode
    }

    /// The last episode's trajectory.
    pub fn last_trajectory(&self) -> &Trajectory {
        &self.trajectory
    }

    /// One episode: collect with pi_theta, update the forgetful statistics, solve, step.
    pub fn run_episode<E, R>(&mut self, env: &mut E, rng: &mut R) -> Result<EpisodeRecord, NacError>
    where
        E: Environment<Observation = P::Observation>,
        R: Rng,
    {
        let l = self.episode;
        let settings = self.config.get().clone();
        let clock = Instant::now();
        collect(
            &self.policy,
            env,
            &self.theta,
            0.0,
            settings.max_steps,
            l,
            self.last_terminal,
            rng,
            &mut self.trajectory,
        )?;
        let t_len = self.trajectory.len();
        self.trajectory.start_weights.fill(0.0);
        self.trajectory.start_weights[0] = 1.0;
        self.last_terminal = self.trajectory.end() == EpisodeEnd::Terminal;
        let collect_time = clock.elapsed();
        self.episode += 1;

        let critic_error = |source| NacError::Critic {
            episode: l,
            iteration: 0,
            source,
        };
        let clock = Instant::now();
        let n = self.policy.parameter_dim();
        let p = self.policy.value_dim();
        self.features.resize(t_len * n, 0.0);
        self.log_pi.resize(t_len, 0.0);
        self.policy.compatible_features_batch(
            &self.theta,
            self.trajectory.encodings(),
            self.trajectory.actions(),
            0..n,
            &mut self.features,
            &mut self.log_pi,
        );
        let recompute_time = clock.elapsed();

        let clock = Instant::now();
        let view = AdvantageTrajectory::new(
            p,
            self.trajectory.value_features(),
            n,
            &self.features,
            self.trajectory.rewards(),
            self.trajectory.end(),
        );
        self.builder.finish();
        self.builder.add_advantage(&view).map_err(critic_error)?;
        let fresh = self.builder.finish();
        let statistics = match self.statistics.take() {
            None => fresh,
            Some(mut old) => {
                old.scale(settings.forgetting).map_err(critic_error)?;
                old.merge(&fresh).map_err(critic_error)?;
                old
            }
        };
        let solution = statistics
            .solve_with(&self.config.solve_options())
            .map_err(critic_error);
        self.statistics = Some(statistics);
        let solution = solution?;
        let critic_time: Duration = clock.elapsed();
        let (v, eta) = solution.w.split_at(p);
        let gradient = NaturalGradient {
            block: 0..n,
            eta: eta.to_vec(),
            value_weights: v.to_vec(),
            condition: solution.condition,
            // On-policy: every importance weight is one.
            effective_trajectories: 1.0,
            effective_steps: t_len as f64,
            recompute_time,
            critic_time,
        };
        let step_factor = settings.step_size.factor(&gradient.eta);
        apply_step(&mut self.theta, &gradient, step_factor, l, 0)?;
        Ok(EpisodeRecord {
            episode: l,
            steps: t_len,
            started_fresh: self.trajectory.started_fresh(),
            terminal: self.last_terminal,
            total_reward: self.trajectory.total_reward(),
            collisions: self.trajectory.collisions(),
            successes: self.trajectory.successes(),
            sigma: 0.0,
            behaviour_theta: self.trajectory.behaviour_theta().to_vec(),
            theta: self.theta.clone(),
            iterations: vec![Iteration {
                gradient,
                step_factor,
            }],
            stored_trajectories: 1,
            collect_time,
        })
    }
}
