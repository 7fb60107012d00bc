//! The paper's experiments (section 4, Tables 1, 2 and 4): the settings of each method and
//! one seeded learning run.
//!
//! Where the paper gives a number it is used; where it is silent (the step size alpha, the
//! discount gamma, the regulariser delta, on-NAC's forgetting factor beta, the initial tree
//! parameters) the choice is made here, once, and documented in `docs/results.md` (the
//! learning constants and the diagnosis behind them in `docs/learning.md`). The same
//! step rule, alpha, gamma and delta serve off-NAC and its baselines.

use std::time::Instant;

use hier_policy::{CpgObservation, FlatCpgPolicy, HierarchicalCpgPolicy, LayerRelease};
use nac::{
    EpisodeRecord, Exploration, NacError, OffNac, OffNacConfig, OnNac, OnNacConfig, Policy,
    StartWeights, StepSize, Trajectory,
};
use rand::{Rng, RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::learning::{CrankEnvironment, Evaluation, evaluate};
use crate::{CrankConfig, CrankTask, TaskError};

/// A learning method of one of the paper's comparisons.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Method {
    /// Table 1: off-NAC, sigma = 0, K = 10, K0 = 0.
    OffNac,
    /// Table 1: on-NAC (Peters and Schaal 2008), LSTD-Q(lambda) with forgetting factor
    /// beta = [`DEFAULT_BETA`] (tuned for on-NAC).
    OnNac,
    /// Table 1, an extra row: on-NAC without forgetting (beta = 0), the unbiased form that
    /// uses the current episode only.
    OnNacUnbiased,
    /// Table 2: off-NAC_0, sigma = 0, from theta0 ~ U[39, 41]^4.
    OffNac0,
    /// Table 2: off-NAC_2, sigma = 2 / (1 + n / 100), from theta0 ~ U[39, 41]^4.
    OffNac2,
    /// Table 4: hierarchical off-NAC on the 32 leaves of Table 3 (N = 5).
    Hierarchical,
    /// Table 4: flat 32-parameter off-NAC (eq. 33).
    Flat32,
}

impl Method {
    /// Every method.
    pub const ALL: [Method; 7] = [
        Method::OffNac,
        Method::OnNac,
        Method::OnNacUnbiased,
        Method::OffNac0,
        Method::OffNac2,
        Method::Hierarchical,
        Method::Flat32,
    ];

    /// The short name used in file names.
    pub fn name(self) -> &'static str {
        match self {
            Method::OffNac => "off-nac",
            Method::OnNac => "on-nac",
            Method::OnNacUnbiased => "on-nac-beta0",
            Method::OffNac0 => "off-nac0",
            Method::OffNac2 => "off-nac2",
            Method::Hierarchical => "hierarchical",
            Method::Flat32 => "flat32",
        }
    }

    /// The method of a short name.
    pub fn from_name(name: &str) -> Option<Method> {
        Method::ALL.into_iter().find(|m| m.name() == name)
    }
}

/// The policy parameterisation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PolicyForm {
    /// Eq. 28-30: four parameters on the eight Gaussians of section 4.1.
    Flat4,
    /// Eq. 33: 32 parameters on the leaves of Table 3.
    Flat32,
    /// Eq. 31-32: the binary tree of height 5 over the same leaves (62 parameters).
    Hierarchical,
}

/// How theta_0 is drawn.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum InitialTheta {
    /// Every coordinate ~ U[low, high] (Tables 1 and 2).
    Uniform {
        /// Lower end.
        low: f64,
        /// Upper end.
        high: f64,
    },
    /// Table 4 (the paper is silent): the two layer-1 parameters ~ U[low, high] (wall on the
    /// left, wall on the right), every lower tree parameter 1. The flat 32-parameter policy
    /// starts from the same policy: Theta_i = the layer-1 parameter above leaf i.
    TreeTop {
        /// Lower end.
        low: f64,
        /// Upper end.
        high: f64,
    },
}

/// Which learner runs and with which settings.
#[derive(Debug, Clone, PartialEq)]
pub enum Learner {
    /// Algorithm 2.
    OffNac(OffNacConfig),
    /// The on-policy baseline.
    OnNac(OnNacConfig),
}

/// Everything one run of a method needs.
#[derive(Debug, Clone, PartialEq)]
pub struct MethodSettings {
    /// The method.
    pub method: Method,
    /// The policy.
    pub policy: PolicyForm,
    /// theta_0.
    pub initial: InitialTheta,
    /// The task (course, start states, episode rules).
    pub task: CrankConfig,
    /// The learner.
    pub learner: Learner,
    /// The release schedule of the hierarchical method (mu_n, sigma_H), eq. 25.
    pub release: Option<(Vec<f64>, f64)>,
    /// The test after learning: passes wanted without a wall contact.
    pub passes_for_success: usize,
    /// The test's step limit.
    pub evaluation_steps: usize,
}

/// The step size both Table 1 methods use: normalised steps of length alpha
/// (`docs/learning.md` has the sweep that chose it).
pub const DEFAULT_ALPHA: f64 = 8.0;
/// The discount gamma of every method. A crash is credited to turns made hundreds to a
/// thousand steps before it, so the horizon 1 / (1 - gamma) must exceed that; 0.99 (100 steps)
/// could not learn (`docs/learning.md`).
pub const DEFAULT_GAMMA: f64 = 0.9999;
/// The regulariser delta of every method (Algorithm 2, line 29).
///
/// It is large on purpose. The compatible features of eq. 30 are nearly collinear in pairs
/// (psi_1 - psi_5 with psi_3 - psi_7, psi_2 - psi_6 with psi_4 - psi_8), so the policy's
/// Fisher information over a store of ten 3000-step episodes has eigenvalues from about 3 down
/// to 1e-5 (condition 1e3-1e4). With delta = 1e-6 the noise of eta along the two weakest
/// directions is amplified by that condition number and the normalised step spends its whole
/// length there: theta random-walks along them with a random sign. delta = 1000 dominates the
/// advantage block of A (its entries are of order 0.1-10), which damps those directions; eta
/// then points along a baseline-corrected gradient, whose direction agrees with
/// finite differences of the return (`docs/learning.md`).
pub const DEFAULT_DELTA: f64 = 1000.0;
/// On-NAC's forgetting factor beta, tuned with the same budget as off-NAC's constants
/// (`docs/learning.md`: at the shared alpha, gamma and delta, beta = 0.9 passed 16 of 16 seeds,
/// against 9 of 16 at beta = 0).
pub const DEFAULT_BETA: f64 = 0.9;

impl MethodSettings {
    /// The paper's settings of `method`, with this project's choices where it is silent.
    pub fn paper(method: Method) -> Self {
        let off = OffNacConfig {
            capacity: 10,
            initial_trajectories: 0,
            iterations: 1,
            step_size: StepSize::Normalised {
                alpha: DEFAULT_ALPHA,
            },
            gamma: DEFAULT_GAMMA,
            lambda: 0.999,
            delta: DEFAULT_DELTA,
            max_steps: 3000,
            exploration: Exploration::Constant { sigma: 0.0 },
            start_weights: StartWeights::InitialState,
            ..OffNacConfig::default()
        };
        let table1_theta = InitialTheta::Uniform {
            low: -10.0,
            high: 0.0,
        };
        let table2_theta = InitialTheta::Uniform {
            low: 39.0,
            high: 41.0,
        };
        let hier = OffNacConfig {
            capacity: 50,
            initial_trajectories: 9,
            iterations: 5,
            start_weights: StartWeights::paper_collision_window(),
            ..off.clone()
        };
        let base = |policy, initial, task, learner| MethodSettings {
            method,
            policy,
            initial,
            task,
            learner,
            release: None,
            passes_for_success: 2,
            evaluation_steps: 40_000,
        };
        match method {
            Method::OffNac => base(
                PolicyForm::Flat4,
                table1_theta,
                CrankConfig::default(),
                Learner::OffNac(off),
            ),
            Method::OnNac | Method::OnNacUnbiased => base(
                PolicyForm::Flat4,
                table1_theta,
                CrankConfig::default(),
                Learner::OnNac(OnNacConfig {
                    step_size: StepSize::Normalised {
                        alpha: DEFAULT_ALPHA,
                    },
                    gamma: DEFAULT_GAMMA,
                    lambda: 0.999,
                    delta: DEFAULT_DELTA,
                    forgetting: if method == Method::OnNac {
                        DEFAULT_BETA
                    } else {
                        0.0
                    },
                    max_steps: 3000,
                    ..OnNacConfig::default()
                }),
            ),
            Method::OffNac0 => base(
                PolicyForm::Flat4,
                table2_theta,
                CrankConfig::default(),
                Learner::OffNac(off),
            ),
            Method::OffNac2 => base(
                PolicyForm::Flat4,
                table2_theta,
                CrankConfig::default(),
                Learner::OffNac(OffNacConfig {
                    exploration: Exploration::hyperbolic(2.0),
                    ..off
                }),
            ),
            Method::Hierarchical => MethodSettings {
                release: Some((vec![10.0, 30.0, 50.0, 70.0, 90.0], 20.0)),
                ..base(
                    PolicyForm::Hierarchical,
                    InitialTheta::TreeTop {
                        low: -10.0,
                        high: 10.0,
                    },
                    CrankConfig::experiment_4_3(),
                    Learner::OffNac(hier),
                )
            },
            Method::Flat32 => base(
                PolicyForm::Flat32,
                InitialTheta::TreeTop {
                    low: -10.0,
                    high: 10.0,
                },
                CrankConfig::experiment_4_3(),
                Learner::OffNac(hier),
            ),
        }
    }

    /// Sets alpha (keeping the step rule).
    pub fn with_alpha(mut self, alpha: f64) -> Self {
        let set = |s: &mut StepSize| {
            *s = match *s {
                StepSize::Plain { .. } => StepSize::Plain { alpha },
                StepSize::Normalised { .. } => StepSize::Normalised { alpha },
            }
        };
        match &mut self.learner {
            Learner::OffNac(c) => set(&mut c.step_size),
            Learner::OnNac(c) => set(&mut c.step_size),
        }
        self
    }

    /// Sets gamma.
    pub fn with_gamma(mut self, gamma: f64) -> Self {
        match &mut self.learner {
            Learner::OffNac(c) => c.gamma = gamma,
            Learner::OnNac(c) => c.gamma = gamma,
        }
        self
    }

    /// Sets the regulariser delta.
    pub fn with_delta(mut self, delta: f64) -> Self {
        match &mut self.learner {
            Learner::OffNac(c) => c.delta = delta,
            Learner::OnNac(c) => c.delta = delta,
        }
        self
    }

    /// The settings as name-value pairs, for the records.
    pub fn describe(&self) -> Vec<(String, String)> {
        let mut out = vec![
            ("method".to_string(), self.method.name().to_string()),
            ("policy".to_string(), format!("{:?}", self.policy)),
            ("initial_theta".to_string(), format!("{:?}", self.initial)),
            ("start_states".to_string(), format!("{:?}", self.task.start)),
            (
                "episode_length".to_string(),
                self.task.episode_length.to_string(),
            ),
            (
                "wall_rule".to_string(),
                format!("{:?}", self.task.wall_rule),
            ),
            (
                "stuck".to_string(),
                format!(
                    "progress < {} m over {} steps",
                    self.task.stuck_min_progress, self.task.stuck_window
                ),
            ),
            (
                "passes_for_success".to_string(),
                self.passes_for_success.to_string(),
            ),
            (
                "evaluation_steps".to_string(),
                self.evaluation_steps.to_string(),
            ),
        ];
        match &self.learner {
            Learner::OffNac(c) => {
                out.push(("learner".into(), "off-NAC (Algorithm 2)".into()));
                out.push(("K".into(), c.capacity.to_string()));
                out.push(("K0".into(), c.initial_trajectories.to_string()));
                out.push(("M".into(), c.iterations.to_string()));
                out.push(("step_size".into(), format!("{:?}", c.step_size)));
                out.push(("gamma".into(), c.gamma.to_string()));
                out.push(("lambda".into(), c.lambda.to_string()));
                out.push(("delta".into(), c.delta.to_string()));
                out.push(("exploration".into(), format!("{:?}", c.exploration)));
                out.push(("start_weights".into(), format!("{:?}", c.start_weights)));
                out.push(("restart".into(), format!("{:?}", c.restart)));
            }
            Learner::OnNac(c) => {
                out.push((
                    "learner".into(),
                    "on-NAC (LSTD-Q(lambda), forgetting beta)".into(),
                ));
                out.push(("step_size".into(), format!("{:?}", c.step_size)));
                out.push(("gamma".into(), c.gamma.to_string()));
                out.push(("lambda".into(), c.lambda.to_string()));
                out.push(("delta".into(), c.delta.to_string()));
                out.push(("beta".into(), c.forgetting.to_string()));
            }
        }
        if let Some((mu, sigma)) = &self.release {
            out.push(("release_mu".into(), format!("{mu:?}")));
            out.push(("release_sigma_h".into(), sigma.to_string()));
        }
        out
    }
}

/// What can stop a run.
#[derive(Debug, thiserror::Error)]
pub enum ExperimentError {
    /// The task refused a setting or the simulator failed.
    #[error(transparent)]
    Task(#[from] TaskError),
    /// The learner failed (other than a critic failure, which skips one update).
    #[error(transparent)]
    Learner(#[from] NacError),
    /// A learner setting is invalid.
    #[error(transparent)]
    Config(#[from] nac::ConfigError),
    /// The release schedule is invalid.
    #[error(transparent)]
    Release(#[from] hier_policy::ReleaseError),
}

/// One episode of a run, as the experiments plot it.
#[derive(Debug, Clone, PartialEq)]
pub struct EpisodeSummary {
    /// Episode index.
    pub episode: usize,
    /// Steps.
    pub steps: usize,
    /// Began at a start state.
    pub started_fresh: bool,
    /// Sum of rewards.
    pub total_reward: f64,
    /// Steps with a wall contact.
    pub contacts: usize,
    /// Passes.
    pub passes: usize,
    /// sigma of eq. 21.
    pub sigma: f64,
    /// theta after the episode.
    pub theta: Vec<f64>,
    /// The effective leaf coefficients (hierarchical policy only).
    pub leaf_theta: Vec<f64>,
    /// The tree layer of the last iteration (hierarchical only).
    pub layer: Option<usize>,
    /// |eta| of the last iteration.
    pub eta_norm: Option<f64>,
    /// Kish's effective number of stored trajectories in the last iteration.
    pub effective_trajectories: Option<f64>,
    /// Policy-improvement iterations whose critic failed (their update was skipped).
    pub failed_iterations: usize,
    /// Seconds spent.
    pub seconds: f64,
}

/// The result of one learning run.
#[derive(Debug, Clone, PartialEq)]
pub struct RunOutcome {
    /// theta_0.
    pub theta0: Vec<f64>,
    /// The learning curve.
    pub episodes: Vec<EpisodeSummary>,
    /// The first episode with a pass.
    pub first_pass: Option<usize>,
    /// The test of the final policy.
    pub evaluation: Evaluation,
    /// Whether the test met the success criterion.
    pub success: bool,
}

/// The seeds one run draws from its run seed: theta_0, the task's start states, the
/// learner's random numbers, the test.
fn derive_seeds(seed: u64) -> (ChaCha8Rng, u64, ChaCha8Rng, u64, ChaCha8Rng) {
    let stream = |s: u64| {
        let mut r = ChaCha8Rng::seed_from_u64(seed);
        r.set_stream(s);
        r
    };
    let theta_rng = stream(1);
    let task_seed = stream(2).next_u64();
    let learner_rng = stream(3);
    let eval_seed = stream(4).next_u64();
    let eval_rng = stream(5);
    (theta_rng, task_seed, learner_rng, eval_seed, eval_rng)
}

/// theta_0 for the policy form.
pub fn initial_theta<R: Rng + ?Sized>(
    form: PolicyForm,
    initial: InitialTheta,
    rng: &mut R,
) -> Vec<f64> {
    let dim = match form {
        PolicyForm::Flat4 => 4,
        PolicyForm::Flat32 => 32,
        PolicyForm::Hierarchical => HierarchicalCpgPolicy::new().parameter_dim(),
    };
    match initial {
        InitialTheta::Uniform { low, high } => {
            (0..dim).map(|_| rng.random_range(low..=high)).collect()
        }
        InitialTheta::TreeTop { low, high } => {
            let top = [rng.random_range(low..=high), rng.random_range(low..=high)];
            match form {
                PolicyForm::Hierarchical => HierarchicalCpgPolicy::new().initial_theta(top),
                // Leaves 1-16 sit under the layer-1 node 1, leaves 17-32 under node 2.
                PolicyForm::Flat32 => (0..32)
                    .map(|i| if i < 16 { top[0] } else { top[1] })
                    .collect(),
                PolicyForm::Flat4 => vec![top[0], top[0], top[1], top[1]],
            }
        }
    }
}

/// Runs `settings` for `episodes` learning episodes from run seed `seed`, calling
/// `on_episode` after each, then tests the final policy.
pub fn run(
    settings: &MethodSettings,
    seed: u64,
    episodes: usize,
    on_episode: &mut dyn FnMut(&EpisodeSummary),
) -> Result<RunOutcome, ExperimentError> {
    match settings.policy {
        PolicyForm::Flat4 => run_with(
            FlatCpgPolicy::four(),
            settings,
            seed,
            episodes,
            on_episode,
            |_| Vec::new(),
        ),
        PolicyForm::Flat32 => run_with(
            FlatCpgPolicy::thirty_two(),
            settings,
            seed,
            episodes,
            on_episode,
            |_| Vec::new(),
        ),
        PolicyForm::Hierarchical => {
            let policy = HierarchicalCpgPolicy::new();
            let tree = policy.tree();
            run_with(policy, settings, seed, episodes, on_episode, move |theta| {
                let mut leaves = vec![0.0; tree.leaf_count()];
                tree.effective_coefficients(theta, &mut leaves);
                leaves
            })
        }
    }
}

/// Either learner, driven episode by episode.
enum Driver<P: Policy> {
    Off(Box<OffNac<P>>),
    On(Box<OnNac<P>>),
}

impl<P: Policy<Observation = CpgObservation>> Driver<P> {
    fn run_episode(
        &mut self,
        env: &mut CrankEnvironment,
        rng: &mut ChaCha8Rng,
    ) -> Result<EpisodeRecord, NacError> {
        match self {
            Driver::Off(learner) => learner.run_episode(env, rng),
            Driver::On(learner) => learner.run_episode(env, rng),
        }
    }

    fn theta(&self) -> &[f64] {
        match self {
            Driver::Off(learner) => learner.theta(),
            Driver::On(learner) => learner.theta(),
        }
    }

    /// The trajectory of the last episode.
    fn newest(&self) -> Option<&Trajectory> {
        match self {
            Driver::Off(learner) => learner.store().get(1),
            Driver::On(learner) => Some(learner.last_trajectory()),
        }
    }
}

fn run_with<P>(
    policy: P,
    settings: &MethodSettings,
    seed: u64,
    episodes: usize,
    on_episode: &mut dyn FnMut(&EpisodeSummary),
    leaf_theta: impl Fn(&[f64]) -> Vec<f64>,
) -> Result<RunOutcome, ExperimentError>
where
    P: Policy<Observation = CpgObservation> + Clone + Send + 'static,
{
    let (mut theta_rng, task_seed, mut rng, eval_seed, mut eval_rng) = derive_seeds(seed);
    let theta0 = initial_theta(settings.policy, settings.initial, &mut theta_rng);
    let mut env = CrankEnvironment::new(CrankTask::new(settings.task.clone(), task_seed)?);
    let tree = HierarchicalCpgPolicy::new().tree();
    let mut driver = match &settings.learner {
        Learner::OffNac(c) => {
            let mut learner = OffNac::new(policy.clone(), theta0.clone(), c.validate()?)?;
            if let Some((mu, sigma_h)) = &settings.release {
                let release =
                    LayerRelease::new(tree, c.initial_trajectories, mu.clone(), *sigma_h)?;
                learner = learner.with_block_schedule(Box::new(release));
            }
            Driver::Off(Box::new(learner))
        }
        Learner::OnNac(c) => Driver::On(Box::new(OnNac::new(
            policy.clone(),
            theta0.clone(),
            c.validate()?,
        )?)),
    };
    let mut out = Vec::with_capacity(episodes);
    let mut first_pass = None;
    for l in 0..episodes {
        let clock = Instant::now();
        let summary = match driver.run_episode(&mut env, &mut rng) {
            Ok(record) => summarise(&record, &leaf_theta, settings, &tree, clock),
            Err(NacError::Critic { .. }) => {
                // The trajectory was collected and stored; only the update failed. Record the
                // episode from the stored trajectory and go on.
                let theta = driver.theta();
                let t = driver
                    .newest()
                    .expect("a failed critic follows a stored trajectory");
                EpisodeSummary {
                    episode: l,
                    steps: t.len(),
                    started_fresh: t.started_fresh(),
                    total_reward: t.total_reward(),
                    contacts: t.collisions(),
                    passes: t.successes(),
                    sigma: t.sigma(),
                    leaf_theta: leaf_theta(theta),
                    theta: theta.to_vec(),
                    layer: None,
                    eta_norm: None,
                    effective_trajectories: None,
                    failed_iterations: 1,
                    seconds: clock.elapsed().as_secs_f64(),
                }
            }
            Err(e) => return Err(e.into()),
        };
        if summary.passes > 0 && first_pass.is_none() {
            first_pass = Some(l);
        }
        on_episode(&summary);
        out.push(summary);
    }
    let evaluation = evaluate(
        &policy,
        driver.theta(),
        &settings.task,
        eval_seed,
        settings.passes_for_success,
        settings.evaluation_steps,
        &mut eval_rng,
    )?;
    let success = evaluation.passes >= settings.passes_for_success && !evaluation.contact;
    Ok(RunOutcome {
        theta0,
        episodes: out,
        first_pass,
        evaluation,
        success,
    })
}

fn summarise(
    record: &EpisodeRecord,
    leaf_theta: &impl Fn(&[f64]) -> Vec<f64>,
    settings: &MethodSettings,
    tree: &hier_policy::BinaryTree,
    clock: Instant,
) -> EpisodeSummary {
    let last = record.iterations.last();
    EpisodeSummary {
        episode: record.episode,
        steps: record.steps,
        started_fresh: record.started_fresh,
        total_reward: record.total_reward,
        contacts: record.collisions,
        passes: record.successes,
        sigma: record.sigma,
        theta: record.theta.clone(),
        leaf_theta: leaf_theta(&record.theta),
        layer: match settings.policy {
            PolicyForm::Hierarchical => last.and_then(|i| tree.layer_of(&i.gradient.block)),
            _ => None,
        },
        eta_norm: last.map(|i| i.gradient.eta.iter().map(|x| x * x).sum::<f64>().sqrt()),
        effective_trajectories: record.effective_sample_size(),
        failed_iterations: 0,
        seconds: clock.elapsed().as_secs_f64(),
    }
}
