//! One seeded learning run of a method: theta_0, the learning episodes through the
//! [`nac::Learner`] trait, the test of the final policy.

use hier_policy::{CpgObservation, FlatCpgPolicy, HierarchicalCpgPolicy, LayerRelease};
use nac::{EpisodeRecord, Learner, NacError, OffNac, OnNac, Policy};
use rand::{RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::{LearnerSettings, MethodSettings, PolicyForm, initial_theta, scoring};
use crate::learning::{CrankEnvironment, Evaluation, evaluate};
use crate::{CrankTask, TaskError};

/// What can stop a run. A critic failure does not: it is recorded in the episode's
/// [`EpisodeRecord`] as a held iteration.
#[derive(Debug, thiserror::Error)]
pub enum ExperimentError {
    /// The task refused a setting or the simulator failed.
    #[error(transparent)]
    Task(#[from] TaskError),
    /// The learner failed.
    #[error(transparent)]
    Learner(#[from] NacError),
    /// A learner setting is invalid.
    #[error(transparent)]
    Config(#[from] nac::ConfigError),
    /// The release schedule is invalid.
    #[error(transparent)]
    Release(#[from] hier_policy::ReleaseError),
    /// theta_0's range cannot be drawn from.
    #[error("theta_0's range [{low}, {high}] {reason}")]
    InitialTheta {
        /// Lower end.
        low: f64,
        /// Upper end.
        high: f64,
        /// What is wrong with it.
        reason: &'static str,
    },
    /// The test after learning wants no pass or has no step.
    #[error(
        "the test after learning needs at least one pass and one step, got {passes} passes in {steps} steps"
    )]
    Test {
        /// Passes wanted.
        passes: usize,
        /// The step limit.
        steps: usize,
    },
    /// The diagnostics of [`run_diagnosed`] need an off-NAC learner.
    #[error("the split-half diagnostic needs off-NAC's store; on-NAC keeps one trajectory")]
    DiagnosticNeedsOffNac,
    /// A scale of no runs or episodes, or beyond what one machine can plan.
    #[error("{what} must lie in 1 ..= {max}, got {value}")]
    Scale {
        /// `runs` or `episodes`.
        what: &'static str,
        /// The value asked for.
        value: usize,
        /// The bound.
        max: usize,
    },
}

/// The result of one learning run.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct RunOutcome {
    /// theta_0.
    pub theta0: Vec<f64>,
    /// The learning episodes, in order.
    pub episodes: Vec<EpisodeRecord>,
    /// The first episode with a pass.
    pub first_pass: Option<usize>,
    /// The test of the final policy.
    pub evaluation: Evaluation,
    /// Whether the test met the success criterion ([`scoring::success`]).
    pub success: bool,
}

impl RunOutcome {
    /// Environment steps of all the learning episodes.
    pub fn learning_steps(&self) -> u64 {
        self.episodes.iter().map(|e| e.steps as u64).sum()
    }

    /// Environment steps of the learning episodes up to and including the episode of the
    /// first pass (`None` without a pass).
    pub fn steps_to_first_pass(&self) -> Option<u64> {
        let episodes = self.episodes.get(..=self.first_pass?)?;
        Some(episodes.iter().map(|e| e.steps as u64).sum())
    }
}

/// What a run draws from its run seed before its first episode, for a driver of its own
/// (the Python agent, which steps the task from Python): theta_0, the seed of the task's
/// start states and the learner's random-number generator. A driver that builds the task with
/// `settings.task` and `task_seed`, the learner from `settings.learner` and `theta0`, and
/// runs its episodes with `learner_rng`, computes the same run as [`run`].
#[derive(Debug, Clone)]
pub struct RunStart {
    /// theta_0.
    pub theta0: Vec<f64>,
    /// The seed of the task's start-state generator.
    pub task_seed: u64,
    /// The learner's random numbers (behaviour parameters, actions).
    pub learner_rng: ChaCha8Rng,
}

/// The start of run `seed` of `settings` (see [`RunStart`]). Errors: theta_0's range cannot
/// be drawn from ([`InitialTheta::check`](super::InitialTheta::check)).
pub fn run_start(settings: &MethodSettings, seed: u64) -> Result<RunStart, ExperimentError> {
    settings.initial.check()?;
    let (mut theta_rng, task_seed, learner_rng, _, _) = derive_seeds(seed);
    Ok(RunStart {
        theta0: initial_theta(settings.policy, settings.initial, &mut theta_rng),
        task_seed,
        learner_rng,
    })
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

/// Runs `settings` for `episodes` learning episodes from run seed `seed`, calling
/// `on_episode` after each, then tests the final policy. A pure function of its arguments.
/// The settings are checked first ([`MethodSettings::validate`]).
pub fn run(
    settings: &MethodSettings,
    seed: u64,
    episodes: usize,
    on_episode: &mut dyn FnMut(&EpisodeRecord),
) -> Result<RunOutcome, ExperimentError> {
    settings.validate()?;
    dispatch(settings, seed, episodes, on_episode, None)
}

/// What the mechanism study records after each learning episode of an off-NAC run
/// ([`run_diagnosed`]).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct EpisodeDiagnostic {
    /// The episode l.
    pub episode: usize,
    /// The cosine similarity of eta estimated from two random halves of the store, for the
    /// block of the episode's last iteration, at the theta after the episode's updates
    /// ([`OffNac::split_half_cosine`]); `None` before the first iteration, with one stored
    /// trajectory, or where a half's critic did not solve.
    pub split_half_cosine: Option<f64>,
    /// The mean over the states of the episode's trajectory of KL(pi_before || pi_after),
    /// the policies before and after the episode's updates.
    pub mean_kl: f64,
    /// The share of those states whose most probable action the updates changed.
    pub changed_actions: f64,
    /// The largest |Theta_i| after the episode (the leaf coefficients; the parameters of the
    /// 4-parameter policy).
    pub max_abs_theta: f64,
}

/// [`run`] with the mechanism study's diagnostics after every episode
/// ([`EpisodeDiagnostic`]): the same learning and test as [`run`] (the diagnostics draw from
/// a generator of their own), for off-NAC learners only.
pub fn run_diagnosed(
    settings: &MethodSettings,
    seed: u64,
    episodes: usize,
) -> Result<(RunOutcome, Vec<EpisodeDiagnostic>), ExperimentError> {
    settings.validate()?;
    if !matches!(settings.learner, LearnerSettings::OffNac(_)) {
        return Err(ExperimentError::DiagnosticNeedsOffNac);
    }
    let mut diagnostics = Vec::with_capacity(episodes);
    let outcome = dispatch(
        settings,
        seed,
        episodes,
        &mut |_| {},
        Some(&mut diagnostics),
    )?;
    Ok((outcome, diagnostics))
}

fn dispatch(
    settings: &MethodSettings,
    seed: u64,
    episodes: usize,
    on_episode: &mut dyn FnMut(&EpisodeRecord),
    diagnostics: Option<&mut Vec<EpisodeDiagnostic>>,
) -> Result<RunOutcome, ExperimentError> {
    match settings.policy {
        PolicyForm::Flat4 => run_with(
            FlatCpgPolicy::four(),
            settings,
            seed,
            episodes,
            on_episode,
            diagnostics,
        ),
        PolicyForm::Flat32 => run_with(
            FlatCpgPolicy::thirty_two(),
            settings,
            seed,
            episodes,
            on_episode,
            diagnostics,
        ),
        PolicyForm::Hierarchical => run_with(
            HierarchicalCpgPolicy::new(),
            settings,
            seed,
            episodes,
            on_episode,
            diagnostics,
        ),
    }
}

fn run_with<P>(
    policy: P,
    settings: &MethodSettings,
    seed: u64,
    episodes: usize,
    on_episode: &mut dyn FnMut(&EpisodeRecord),
    diagnostics: Option<&mut Vec<EpisodeDiagnostic>>,
) -> Result<RunOutcome, ExperimentError>
where
    P: Policy<Observation = CpgObservation, Action = usize> + Clone + Send + 'static,
{
    let RunStart {
        theta0,
        task_seed,
        learner_rng: mut rng,
    } = run_start(settings, seed)?;
    let (_, _, _, eval_seed, mut eval_rng) = derive_seeds(seed);
    let mut env = CrankEnvironment::new(CrankTask::new(settings.task.clone(), task_seed)?);
    let (records, theta) = match &settings.learner {
        LearnerSettings::OffNac(c) => {
            let mut learner = OffNac::new(policy.clone(), theta0.clone(), c.validate()?)?;
            if let Some((mu, sigma_h)) = &settings.release {
                let tree = HierarchicalCpgPolicy::new().tree();
                let release =
                    LayerRelease::new(tree, c.initial_trajectories, mu.clone(), *sigma_h)?;
                learner = learner.with_block_schedule(Box::new(release));
            }
            match diagnostics {
                Some(out) => {
                    let mut probe = diagnostic_rng(seed);
                    drive_diagnosed(
                        &mut learner,
                        &mut env,
                        &mut rng,
                        episodes,
                        settings.policy,
                        &mut probe,
                        out,
                    )?
                }
                None => drive(&mut learner, &mut env, &mut rng, episodes, on_episode)?,
            }
        }
        LearnerSettings::OnNac(c) => {
            let mut learner = OnNac::new(policy.clone(), theta0.clone(), c.validate()?)?;
            drive(&mut learner, &mut env, &mut rng, episodes, on_episode)?
        }
    };
    let first_pass = records.iter().position(|r| r.successes > 0);
    let evaluation = evaluate(
        &policy,
        &theta,
        &settings.evaluation_task(),
        eval_seed,
        settings.passes_for_success,
        settings.evaluation_steps,
        &mut eval_rng,
    )?;
    let success = scoring::success(&evaluation, settings.passes_for_success);
    Ok(RunOutcome {
        theta0,
        episodes: records,
        first_pass,
        evaluation,
        success,
    })
}

/// The diagnostics' own generator: stream 6 of the run seed, apart from every stream the
/// learning and the test draw from.
fn diagnostic_rng(seed: u64) -> ChaCha8Rng {
    let mut r = ChaCha8Rng::seed_from_u64(seed);
    r.set_stream(6);
    r
}

/// [`drive`] for off-NAC, with the diagnostics after each episode.
fn drive_diagnosed<P, R>(
    learner: &mut OffNac<P>,
    env: &mut CrankEnvironment,
    rng: &mut R,
    episodes: usize,
    form: PolicyForm,
    probe: &mut ChaCha8Rng,
    out: &mut Vec<EpisodeDiagnostic>,
) -> Result<(Vec<EpisodeRecord>, Vec<f64>), ExperimentError>
where
    P: Policy<Observation = CpgObservation, Action = usize>,
    R: rand::Rng,
{
    let mut records = Vec::with_capacity(episodes);
    for _ in 0..episodes {
        let before = learner.theta().to_vec();
        let record = learner.run_episode(env, rng)?;
        let (mean_kl, changed_actions) = match learner.store().get(1) {
            Some(t) => policy_change(learner.policy(), &before, learner.theta(), t.encodings()),
            None => (0.0, 0.0),
        };
        let split_half_cosine = match record.iterations.last() {
            Some(last) => learner.split_half_cosine(last.block().clone(), probe)?,
            None => None,
        };
        let max_abs_theta = scoring::max_abs_theta(form, learner.theta());
        out.push(EpisodeDiagnostic {
            episode: record.episode,
            split_half_cosine,
            mean_kl,
            changed_actions,
            max_abs_theta,
        });
        records.push(record);
    }
    Ok((records, learner.theta().to_vec()))
}

/// The mean KL(pi_before || pi_after) over the states `encodings` (row by row), and the
/// share of them whose most probable action differs between the two (0 and 0 without
/// states).
fn policy_change<P: Policy<Action = usize>>(
    policy: &P,
    before: &[f64],
    after: &[f64],
    encodings: &[f64],
) -> (f64, f64) {
    let e = policy.encoding_dim();
    let actions = policy.action_count();
    let states = encodings.len().checked_div(e).unwrap_or(0);
    if states == 0 {
        return (0.0, 0.0);
    }
    // log pi(a | s) for every action a (row a) at every state, by the policy's batch call,
    // which computes per-theta quantities (the tree's effective coefficients) once per call.
    let table = |theta: &[f64]| {
        let mut out = vec![0.0; actions * states];
        let mut taken = vec![0usize; states];
        for (a, row) in out.chunks_exact_mut(states).enumerate() {
            taken.fill(a);
            policy.log_probabilities(theta, encodings, &taken, row);
        }
        out
    };
    let (lb, la) = (table(before), table(after));
    let at = |l: &[f64], s: usize, a: usize| l[a * states + s];
    let argmax = |l: &[f64], s: usize| {
        (0..actions)
            .max_by(|&i, &j| at(l, s, i).total_cmp(&at(l, s, j)))
            .unwrap_or(0)
    };
    let (mut kl, mut changed) = (0.0, 0usize);
    for s in 0..states {
        kl += (0..actions)
            .map(|a| (at(&lb, s, a), at(&la, s, a)))
            .filter(|(b, _)| b.is_finite())
            .map(|(b, a)| b.exp() * (b - a))
            .sum::<f64>();
        changed += usize::from(argmax(&lb, s) != argmax(&la, s));
    }
    (kl / states as f64, changed as f64 / states as f64)
}

/// Runs `episodes` learning episodes of any learner; returns their records and the final
/// theta.
fn drive<L, R>(
    learner: &mut L,
    env: &mut CrankEnvironment,
    rng: &mut R,
    episodes: usize,
    on_episode: &mut dyn FnMut(&EpisodeRecord),
) -> Result<(Vec<EpisodeRecord>, Vec<f64>), ExperimentError>
where
    L: Learner,
    L::Policy: Policy<Observation = CpgObservation, Action = usize>,
    R: rand::Rng,
{
    let mut records = Vec::with_capacity(episodes);
    for _ in 0..episodes {
        let record = learner.run_episode(env, rng)?;
        on_episode(&record);
        records.push(record);
    }
    Ok((records, learner.theta().to_vec()))
}
