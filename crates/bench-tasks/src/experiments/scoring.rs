//! What counts as a successful run, and the other pure parts of the experiment protocol:
//! how runs are scored, compared, summarised and tuned. The command line reads run files,
//! draws figures and writes tables; every number it prints about a set of runs comes from
//! here, from the per-run table ([`table`](super::table)) and from the verdict rule
//! ([`verdict`](super::verdict)).
//!
//! - **Success** is the paper's test (section 4): after learning, the final policy passes the
//!   course [`passes_for_success`](super::MethodSettings::passes_for_success) times (two)
//!   without a wall contact, within the test's step limit. [`success`] is that rule;
//!   [`run`](super::run) applies it and records the verdict in
//!   [`RunOutcome::success`], which everything above reads: the runner, the tuning's
//!   ranking, the claims and the summaries. It is defined nowhere else.
//! - **The |Theta| bound** is a second reading, not a second definition: [`stable_success`]
//!   is a success whose leaf coefficients Theta (the flat policy's theta) stayed within
//!   [`THETA_BOUND`] in every episode. It is reported beside the first reading (the per-run
//!   table's `bounded` column, Table 4 under both readings); no ranking or verdict uses it.
//! - **The per-run order** of the comparisons ([`RunResult::score`]): a successful run beats a
//!   failed one; between two of the same verdict the earlier first pass is better. The
//!   tuning's ranking is the same order over a candidate's runs: more successes first, then
//!   the earlier mean first pass.
//! - **Summaries** of one method's runs: in plain numbers ([`Summary`]: successes, the first
//!   pass's mean, spread and range, the final reward per step) and with 95 % intervals
//!   ([`IntervalSummary`]: Wilson for the success rate, the bootstrap for the first pass).
//! - **The tuning** (successive halving over a declared grid with the same budget for every
//!   method): the grid's values and order ([`GridAxes`]), the schedule ([`Halving`]), a
//!   candidate's score on its training runs ([`TrainingScore`]) and the ranking ([`rank`]).
//!
//! The functions over runs take any slice of things that are [`AsRef<RunOutcome>`]: outcomes
//! as [`run`](super::run) returns them, or (with the `serde` feature) the run records read
//! from files.
//!
//! ```
//! use bench_tasks::experiments::scoring::{RunResult, success};
//! use bench_tasks::learning::Evaluation;
//!
//! // Two passes and no contact: a success; a contact fails the test whatever the passes.
//! assert!(success(&Evaluation { passes: 2, contact: false, steps: 9000 }, 2));
//! assert!(!success(&Evaluation { passes: 2, contact: true, steps: 9000 }, 2));
//! // On the per-run order a late success beats an early failure.
//! let late = RunResult { success: true, first_pass: Some(90) };
//! let early = RunResult { success: false, first_pass: Some(3) };
//! assert!(late.score(100) > early.score(100));
//! ```

use std::cmp::Ordering;

use nac::{EpisodeRecord, StepSize};
use rand::Rng;

use super::{Method, MethodSettings, PolicyForm, Profile, RunOutcome, max_abs_leaf_coefficient};
use crate::learning::Evaluation;
use crate::statistics::{Bootstrap, Interval, StatisticsError, interquartile_mean, mean, wilson};

/// The paper's success criterion, the verdict of the test after learning: at least
/// `passes_for_success` passes and no wall contact. The test stops at the wanted passes, at
/// a contact or at its step limit, so a test that ran out of steps before its passes fails.
pub fn success(evaluation: &Evaluation, passes_for_success: usize) -> bool {
    evaluation.passes >= passes_for_success && !evaluation.contact
}

/// The largest |Theta| a run may reach (in any episode) and still be a
/// [`stable_success`] (the second reading of success).
pub const THETA_BOUND: f64 = 1e3;

/// The largest leaf coefficient |Theta_i| of a run over all its episodes
/// ([`max_abs_leaf_coefficient`]: the tree's effective coefficients of eq. 32, the flat
/// 32-parameter policy's theta itself); a non-finite parameter makes it infinite. `None` for
/// the 4-parameter policy, which has no leaves, and for a run without episodes.
pub fn max_leaf_coefficient(policy: PolicyForm, outcome: &RunOutcome) -> Option<f64> {
    outcome
        .episodes
        .iter()
        .filter_map(|e| {
            let m = max_abs_leaf_coefficient(policy, &e.theta)?;
            Some(if e.theta.iter().all(|v| v.is_finite()) {
                m
            } else {
                f64::INFINITY
            })
        })
        .reduce(f64::max)
}

/// The largest |Theta_i| of one parameter vector of a policy of form `policy`: its leaf
/// coefficients ([`max_abs_leaf_coefficient`]) where it has leaves, the parameters themselves
/// for the 4-parameter policy; infinite if a parameter is not finite.
pub fn max_abs_theta(policy: PolicyForm, theta: &[f64]) -> f64 {
    if theta.iter().any(|v| !v.is_finite()) {
        return f64::INFINITY;
    }
    max_abs_leaf_coefficient(policy, theta)
        .unwrap_or_else(|| theta.iter().fold(0.0, |m: f64, v| m.max(v.abs())))
}

/// Whether a run's largest leaf coefficient ([`max_leaf_coefficient`]) stays within
/// [`THETA_BOUND`]; NaN does not. No leaves (`None`): within.
pub fn within_theta_bound(largest: Option<f64>) -> bool {
    largest.is_none_or(|m| m <= THETA_BOUND)
}

/// The second reading of [`success`]: the run succeeded (its recorded
/// [`RunOutcome::success`]) and its leaf coefficients stayed within [`THETA_BOUND`] in every
/// episode. A policy whose coefficients ran away has saturated: it may pass the test while
/// its coefficients keep growing. Every stable success is a success; reported beside the
/// successes, never ranked or judged on.
pub fn stable_success(policy: PolicyForm, outcome: &RunOutcome) -> bool {
    outcome.success && within_theta_bound(max_leaf_coefficient(policy, outcome))
}

/// How far the leaf coefficients of a set of runs went.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Runaway {
    /// Runs whose coefficients exceeded [`THETA_BOUND`] in some episode.
    pub runs: usize,
    /// The largest |Theta| over every run and episode (`None`: no leaves).
    pub max_theta: Option<f64>,
}

impl Runaway {
    /// The runaway runs of `runs` of a method with policy form `policy`.
    pub fn of<R: AsRef<RunOutcome>>(policy: PolicyForm, runs: &[R]) -> Runaway {
        let largest: Vec<Option<f64>> = runs
            .iter()
            .map(|r| max_leaf_coefficient(policy, r.as_ref()))
            .collect();
        Runaway {
            runs: largest.iter().filter(|&&m| !within_theta_bound(m)).count(),
            max_theta: largest.iter().flatten().copied().reduce(f64::max),
        }
    }
}

/// Average reward per step of an episode (figure 5a): the total reward over the steps, 0 for
/// an episode without steps. The reward is -1 at a wall contact and 0 otherwise, so an
/// episode that crashes later scores closer to 0.
pub fn average_reward(e: &EpisodeRecord) -> f64 {
    if e.steps > 0 {
        e.total_reward / e.steps as f64
    } else {
        0.0
    }
}

/// The mean of [`average_reward`] over the last tenth of `episodes` (at least one), `None`
/// without episodes: how close to 0 a run's reward per step ends.
pub fn final_average_reward(episodes: &[EpisodeRecord]) -> Option<f64> {
    if episodes.is_empty() {
        return None;
    }
    let tail = (episodes.len() / 10).max(1);
    let last = &episodes[episodes.len() - tail..];
    Some(last.iter().map(average_reward).sum::<f64>() / last.len() as f64)
}

/// Episodes since the last episode with a wall contact, per episode (figure 5c): 0 in an
/// episode with a contact, one more than the episode before otherwise.
pub fn episodes_since_contact(episodes: &[EpisodeRecord]) -> Vec<usize> {
    let mut since = 0usize;
    episodes
        .iter()
        .map(|e| {
            since = if e.collisions > 0 { 0 } else { since + 1 };
            since
        })
        .collect()
}

/// One method's runs in plain numbers, as the summaries of a reproduction show them beside
/// the paper's. The per-run table's [`summary`](super::table::summary) gives the same numbers
/// from the table's rows.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct Summary {
    /// Runs.
    pub runs: usize,
    /// Runs that met the success criterion ([`RunOutcome::success`]).
    pub successes: usize,
    /// Runs with at least one pass during learning.
    pub runs_with_a_pass: usize,
    /// Mean first-pass episode over the runs with a pass.
    pub mean_first_pass: Option<f64>,
    /// Standard deviation (over n, not n - 1) of the first-pass episode over the runs with a
    /// pass.
    pub sd_first_pass: Option<f64>,
    /// Smallest and largest first-pass episode.
    pub range_first_pass: Option<(usize, usize)>,
    /// The mean over runs of [`final_average_reward`].
    pub final_average_reward: Option<f64>,
    /// Mean environment steps to the first pass (up to and including its episode) over the
    /// runs with a pass.
    pub mean_steps_to_first_pass: Option<f64>,
    /// Mean environment steps of learning over the runs.
    pub mean_learning_steps: Option<f64>,
}

impl Summary {
    /// The summary of `runs`.
    pub fn of<R: AsRef<RunOutcome>>(runs: &[R]) -> Summary {
        let firsts: Vec<usize> = runs.iter().filter_map(|r| r.as_ref().first_pass).collect();
        let finals: Vec<f64> = runs
            .iter()
            .filter_map(|r| final_average_reward(&r.as_ref().episodes))
            .collect();
        let to_first: Vec<f64> = runs
            .iter()
            .filter_map(|r| r.as_ref().steps_to_first_pass().map(|s| s as f64))
            .collect();
        let learning: Vec<f64> = runs
            .iter()
            .map(|r| r.as_ref().learning_steps() as f64)
            .collect();
        let successes = runs.iter().filter(|r| r.as_ref().success).count();
        Summary::from_values(
            runs.len(),
            successes,
            &firsts,
            &finals,
            &to_first,
            &learning,
        )
    }

    /// The summary of `runs` runs of which `successes` succeeded, from the first-pass episodes
    /// of the runs with a pass, the final rewards per step and the steps to the first pass of
    /// the runs that have them, and the learning steps of every run: the one computation
    /// behind [`Summary::of`] and the per-run table's `table::summary`.
    pub(crate) fn from_values(
        runs: usize,
        successes: usize,
        firsts: &[usize],
        finals: &[f64],
        to_first: &[f64],
        learning: &[f64],
    ) -> Summary {
        let n = firsts.len() as f64;
        let mean_first = (!firsts.is_empty()).then(|| firsts.iter().sum::<usize>() as f64 / n);
        let sd = mean_first
            .map(|m| (firsts.iter().map(|&f| (f as f64 - m).powi(2)).sum::<f64>() / n).sqrt());
        let range = firsts
            .iter()
            .min()
            .copied()
            .zip(firsts.iter().max().copied());
        Summary {
            runs,
            successes,
            runs_with_a_pass: firsts.len(),
            mean_first_pass: mean_first,
            sd_first_pass: sd,
            range_first_pass: range,
            final_average_reward: (!finals.is_empty())
                .then(|| finals.iter().sum::<f64>() / finals.len() as f64),
            mean_steps_to_first_pass: (!to_first.is_empty()).then(|| mean(to_first)),
            mean_learning_steps: (!learning.is_empty()).then(|| mean(learning)),
        }
    }
}

/// One run, as the comparisons see it: its verdict and its first pass.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RunResult {
    /// Whether the final test succeeded ([`RunOutcome::success`]).
    pub success: bool,
    /// The first learning episode with a pass.
    pub first_pass: Option<usize>,
}

impl RunResult {
    /// The comparisons' view of an outcome.
    pub fn of(outcome: &RunOutcome) -> RunResult {
        RunResult {
            success: outcome.success,
            first_pass: outcome.first_pass,
        }
    }

    /// The per-run score of runs of `episodes` learning episodes, larger is better: success
    /// dominates (it is worth `episodes + 1`, more than any earliness), then an early first
    /// pass (`episodes` minus its episode; no pass counts as the episode budget and earns 0).
    pub fn score(&self, episodes: usize) -> f64 {
        let success = if self.success { episodes + 1 } else { 0 };
        let earliness = episodes - self.first_pass.unwrap_or(episodes).min(episodes);
        (success + earliness) as f64
    }
}

/// The comparisons' view of `runs`, with the learning episodes of the longest one (the
/// episode budget of [`RunResult::score`]).
pub fn run_results<R: AsRef<RunOutcome>>(runs: &[R]) -> (Vec<RunResult>, usize) {
    let episodes = runs
        .iter()
        .map(|r| r.as_ref().episodes.len())
        .max()
        .unwrap_or(0);
    let results = runs.iter().map(|r| RunResult::of(r.as_ref())).collect();
    (results, episodes)
}

/// One method's runs with 95 % intervals: the success rate with its Wilson interval, the
/// first-pass episode over the runs with a pass with the bootstrap intervals of its mean and
/// its interquartile mean.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct IntervalSummary {
    /// Runs.
    pub runs: usize,
    /// Successful runs.
    pub successes: usize,
    /// Wilson 95 % interval of the success rate (`None` without runs).
    pub success_rate: Option<Interval>,
    /// Runs with a pass during learning.
    pub runs_with_a_pass: usize,
    /// The mean first-pass episode (runs with a pass) with its bootstrap 95 % interval.
    pub mean_first_pass: Option<Interval>,
    /// The interquartile mean of the same, with its bootstrap 95 % interval.
    pub iqm_first_pass: Option<Interval>,
}

impl IntervalSummary {
    /// The intervals of `runs`; the bootstrap draws from `rng`, the mean's resamples first.
    pub fn of<R: Rng + ?Sized>(
        runs: &[RunResult],
        bootstrap: &Bootstrap,
        rng: &mut R,
    ) -> Result<IntervalSummary, StatisticsError> {
        let successes = runs.iter().filter(|r| r.success).count();
        let first: Vec<f64> = runs
            .iter()
            .filter_map(|r| r.first_pass.map(|f| f as f64))
            .collect();
        let (mean_first_pass, iqm_first_pass) = if first.is_empty() {
            (None, None)
        } else {
            (
                Some(bootstrap.interval(&[&first], mean, rng)?),
                Some(bootstrap.interval(&[&first], interquartile_mean, rng)?),
            )
        };
        Ok(IntervalSummary {
            runs: runs.len(),
            successes,
            success_rate: if runs.is_empty() {
                None
            } else {
                Some(wilson(successes, runs.len())?)
            },
            runs_with_a_pass: first.len(),
            mean_first_pass,
            iqm_first_pass,
        })
    }
}

/// The Fisher lengths alpha of the declared tuning grid. A first quick tuning of Table 1 (30
/// episodes, one then two training runs per candidate, over 0.03, 0.1 and 0.3) chose 0.3, the
/// top of that grid, for all three methods, and 0.03 passed last or never; the grid is
/// centred one step higher.
pub const GRID_ALPHAS: [f64; 3] = [0.1, 0.3, 1.0];
/// The per-sample regularisers delta of the declared grid.
pub const GRID_DELTAS: [f64; 3] = [1e-3, 1e-2, 1e-1];
/// The dampings eps of the Fisher-normalised step. eps bounds the Euclidean step by
/// alpha / sqrt(eps) where the store's Fisher information vanishes (a saturated policy):
/// first tunings of Table 4 with eps = 1e-4 drove the tree's max |Theta| to 1e3-7e4 within 20
/// episodes, with eps = 1e-2 and alpha <= 0.3 it stayed at 12-233.
pub const GRID_DAMPINGS: [f64; 3] = [1e-4, 1e-2, 1e-1];
/// The Fisher length caps of the capped step: a trust region from a tenth of the faithful
/// profile's Fisher step to three times it.
pub const GRID_CAPS: [f64; 3] = [0.1, 0.3, 1.0];

/// The profile every candidate of a tuning modifies.
pub const TUNING_PROFILE: Profile = Profile::Faithful;

/// The settings of `method` at a point of a tuning grid: [`TUNING_PROFILE`] with the step
/// rule `step_size` and the regulariser `delta` (per sample).
pub fn tuning_settings(method: Method, step_size: StepSize, delta: f64) -> MethodSettings {
    let mut settings = MethodSettings::with_profile(method, TUNING_PROFILE).with_delta(delta);
    settings.constants_mut().step_size = step_size;
    settings
}

/// The values of a tuning grid: every alpha with every cap with every damping with every
/// delta. A step rule without a cap (or without a damping) has the one placeholder value 0
/// on that axis; which rule the numbers are for is the caller's.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct GridAxes {
    /// alpha of the step.
    pub alphas: Vec<f64>,
    /// eps, the damping of the step.
    pub dampings: Vec<f64>,
    /// The Fisher length caps of the capped step.
    pub caps: Vec<f64>,
    /// delta per sample.
    pub deltas: Vec<f64>,
}

/// One point of a grid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridPoint {
    /// alpha.
    pub alpha: f64,
    /// The Fisher length cap (0 where the rule has none).
    pub cap: f64,
    /// eps (0 where the rule has none).
    pub damping: f64,
    /// delta per sample.
    pub delta: f64,
}

impl GridAxes {
    /// The declared grid of the Fisher-normalised step: [`GRID_ALPHAS`] x [`GRID_DAMPINGS`] x
    /// [`GRID_DELTAS`], no cap.
    pub fn declared() -> GridAxes {
        GridAxes {
            alphas: GRID_ALPHAS.to_vec(),
            dampings: GRID_DAMPINGS.to_vec(),
            caps: vec![0.0],
            deltas: GRID_DELTAS.to_vec(),
        }
    }

    /// The points in the grid's declared order, which is the ranking's last tie-breaker:
    /// alpha outermost, then the cap, then eps, then delta.
    pub fn points(&self) -> Vec<GridPoint> {
        let mut points = Vec::new();
        for &alpha in &self.alphas {
            for &cap in &self.caps {
                for &damping in &self.dampings {
                    for &delta in &self.deltas {
                        points.push(GridPoint {
                            alpha,
                            cap,
                            damping,
                            delta,
                        });
                    }
                }
            }
        }
        points
    }
}

/// The schedule of successive halving: round r runs every surviving candidate on the
/// training runs 0 .. R_0 2^r (reusing the runs of earlier rounds), then keeps the better
/// half (rounded up); the last round keeps one, the choice. Every method has the same grid
/// and the same schedule, hence the same budget.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Halving {
    /// R_0, the training runs per candidate in round 0.
    pub first_runs: usize,
    /// The rounds.
    pub rounds: usize,
    /// The candidates of the grid.
    pub candidates: usize,
}

impl Halving {
    /// The training runs per candidate in round `round`: R_0 2^r.
    pub fn runs(&self, round: usize) -> usize {
        self.first_runs << round
    }

    /// The candidates that enter round `round`: ceil(N / 2^r) of the grid's N (at least one).
    pub fn entering(&self, round: usize) -> usize {
        self.candidates.div_ceil(1 << round).max(1)
    }

    /// How many of the `entering` candidates of round `round` go on: the better half,
    /// rounded up, or in the last round one.
    pub fn kept(&self, round: usize, entering: usize) -> usize {
        if round + 1 == self.rounds {
            1
        } else {
            entering.div_ceil(2)
        }
    }

    /// The runs of round `round` - 1 that round `round` reuses: each survivor already has the
    /// previous round's runs.
    pub fn reused(&self, round: usize) -> usize {
        if round == 0 {
            0
        } else {
            self.entering(round) * self.runs(round - 1)
        }
    }

    /// The training runs one method computes over all rounds, each counted once.
    pub fn training_runs(&self) -> usize {
        (0..self.rounds)
            .map(|r| self.entering(r) * self.runs(r) - self.reused(r))
            .sum()
    }
}

/// A tuning candidate's training runs in one round.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct TrainingScore {
    /// Training runs.
    pub runs: usize,
    /// Successful runs ([`RunOutcome::success`], the paper's test).
    pub successes: usize,
    /// Of them, the stable successes ([`stable_success`]): reported, not ranked on.
    pub stable_successes: usize,
    /// Runs whose coefficients exceeded [`THETA_BOUND`] (reported, not ranked on).
    pub runaway: usize,
    /// The largest |Theta| (tree) or |theta| (flat 32) over every run and episode; `None`
    /// for the 4-parameter policy, which has no leaf coefficients.
    pub max_theta: Option<f64>,
    /// Mean first-pass episode, a run without a pass counted as the episode budget.
    pub mean_first_pass: f64,
    /// Mean environment steps to the first pass (up to and including its episode) over the
    /// runs with a pass; reported, not ranked on.
    pub mean_steps_to_first_pass: Option<f64>,
    /// Mean over the runs of [`final_average_reward`] (the reward is -1 at a crash, so a run
    /// that crashes later scores closer to 0): the tie-break between candidates that never
    /// pass. Without episodes, -1, the worst reward per step there is.
    pub final_reward: f64,
}

impl TrainingScore {
    /// The score of the training `runs` of `episodes` learning episodes of a method with
    /// policy form `policy`.
    pub fn of<R: AsRef<RunOutcome>>(
        policy: PolicyForm,
        runs: &[R],
        episodes: usize,
    ) -> TrainingScore {
        let first: Vec<f64> = runs
            .iter()
            .map(|r| r.as_ref().first_pass.unwrap_or(episodes) as f64)
            .collect();
        let runaway = Runaway::of(policy, runs);
        let finals: Vec<f64> = runs
            .iter()
            .filter_map(|r| final_average_reward(&r.as_ref().episodes))
            .collect();
        let to_first: Vec<f64> = runs
            .iter()
            .filter_map(|r| r.as_ref().steps_to_first_pass().map(|s| s as f64))
            .collect();
        TrainingScore {
            runs: runs.len(),
            mean_steps_to_first_pass: (!to_first.is_empty()).then(|| mean(&to_first)),
            successes: runs.iter().filter(|r| r.as_ref().success).count(),
            stable_successes: runs
                .iter()
                .filter(|r| stable_success(policy, r.as_ref()))
                .count(),
            runaway: runaway.runs,
            max_theta: runaway.max_theta,
            mean_first_pass: mean(&first),
            final_reward: if finals.is_empty() {
                -1.0
            } else {
                mean(&finals)
            },
        }
    }

    /// The ranking's order, best first: more successes, then an earlier mean first pass,
    /// then (between candidates that never pass) the higher final reward.
    pub fn best_first(&self, other: &TrainingScore) -> Ordering {
        other
            .successes
            .cmp(&self.successes)
            .then(self.mean_first_pass.total_cmp(&other.mean_first_pass))
            .then(other.final_reward.total_cmp(&self.final_reward))
    }
}

/// Ranks `items` best first by their [`TrainingScore`]s ([`TrainingScore::best_first`]); the
/// sort is stable, so ties keep the given order (the grid's).
pub fn rank<T>(items: &mut [T], score: impl Fn(&T) -> &TrainingScore) {
    items.sort_by(|a, b| score(a).best_first(score(b)));
}

impl AsRef<RunOutcome> for RunOutcome {
    fn as_ref(&self) -> &RunOutcome {
        self
    }
}

#[cfg(feature = "serde")]
impl AsRef<RunOutcome> for super::record::RunRecord {
    fn as_ref(&self) -> &RunOutcome {
        &self.outcome
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hier_policy::HierarchicalCpgPolicy;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn episode(i: usize, theta: Vec<f64>) -> EpisodeRecord {
        EpisodeRecord {
            episode: i,
            steps: 10,
            started_fresh: true,
            terminal: false,
            total_reward: 0.0,
            collisions: 0,
            successes: 0,
            sigma: 0.0,
            behaviour_theta: theta.clone(),
            theta,
            iterations: Vec::new(),
            stored_trajectories: 1,
            collect_time: std::time::Duration::ZERO,
        }
    }

    /// A run whose episodes end at the given thetas; its test is passed exactly when
    /// `success` is.
    fn outcome(success: bool, first_pass: Option<usize>, thetas: &[Vec<f64>]) -> RunOutcome {
        RunOutcome {
            theta0: thetas.first().cloned().unwrap_or_default(),
            episodes: thetas
                .iter()
                .enumerate()
                .map(|(i, t)| episode(i, t.clone()))
                .collect(),
            first_pass,
            evaluation: Evaluation {
                passes: if success { 2 } else { 0 },
                contact: !success,
                steps: 100,
            },
            success,
        }
    }

    #[test]
    fn a_success_is_the_wanted_passes_without_a_contact() {
        let e = |passes, contact| Evaluation {
            passes,
            contact,
            steps: 40_000,
        };
        assert!(success(&e(2, false), 2));
        assert!(success(&e(3, false), 2));
        // One pass short: the test ran out of steps.
        assert!(!success(&e(1, false), 2));
        // A contact fails the test even after the passes.
        assert!(!success(&e(2, true), 2));
        assert!(!success(&e(0, true), 2));
        assert!(success(&e(1, false), 1));
    }

    #[test]
    fn a_stable_success_is_a_success_whose_leaves_stayed_within_the_bound() {
        let small = vec![1.0; 32];
        let mut at_bound = vec![1.0; 32];
        at_bound[5] = -THETA_BOUND;
        let mut large = vec![1.0; 32];
        large[7] = -2.0 * THETA_BOUND;
        let mut nan = vec![1.0; 32];
        nan[3] = f64::NAN;
        let flat = PolicyForm::Flat32;
        // The bound itself is within it.
        let bounded = outcome(true, Some(3), &[at_bound.clone(), small.clone()]);
        assert_eq!(max_leaf_coefficient(flat, &bounded), Some(1e3));
        assert!(stable_success(flat, &bounded));
        // A runaway in an early episode undone by the last one still counts.
        let undone = outcome(true, Some(5), &[large.clone(), small.clone()]);
        assert_eq!(max_leaf_coefficient(flat, &undone), Some(2e3));
        assert!(undone.success && !stable_success(flat, &undone));
        // A non-finite parameter is an infinite coefficient.
        let broken = outcome(true, Some(7), &[nan, small.clone()]);
        assert_eq!(max_leaf_coefficient(flat, &broken), Some(f64::INFINITY));
        assert!(!stable_success(flat, &broken));
        // A failed test is no stable success, however small theta stays.
        let failed = outcome(false, None, std::slice::from_ref(&small));
        assert!(!stable_success(flat, &failed));
        let runs = [bounded, undone, broken, failed];
        assert_eq!(
            Runaway::of(flat, &runs),
            Runaway {
                runs: 2,
                max_theta: Some(f64::INFINITY)
            }
        );
        assert!(!within_theta_bound(Some(f64::NAN)));

        // The tree: every lower parameter 1 gives Theta_i = the top value above leaf i (7.5
        // at most); every parameter times 5 multiplies each Theta_i by 5^5 = 3125 (five
        // factors on each path): 7.5 * 3125 = 23437.5, a runaway.
        let tree = HierarchicalCpgPolicy::new().initial_theta([-3.0, 7.5]);
        let scaled: Vec<f64> = tree.iter().map(|t| 5.0 * t).collect();
        let h = PolicyForm::Hierarchical;
        let calm = outcome(true, Some(1), std::slice::from_ref(&tree));
        let wild = outcome(true, Some(1), &[tree.clone(), scaled]);
        assert_eq!(max_leaf_coefficient(h, &calm), Some(7.5));
        assert_eq!(max_leaf_coefficient(h, &wild), Some(23437.5));
        assert!(stable_success(h, &calm) && !stable_success(h, &wild));

        // The 4-parameter policy has no leaves: never a runaway, whatever theta is.
        let four = outcome(true, Some(3), &[vec![5e3; 4]]);
        assert_eq!(max_leaf_coefficient(PolicyForm::Flat4, &four), None);
        assert!(stable_success(PolicyForm::Flat4, &four));
        assert_eq!(
            Runaway::of(PolicyForm::Flat4, &[four]),
            Runaway {
                runs: 0,
                max_theta: None
            }
        );
    }

    #[test]
    fn the_rewards_per_step_and_the_episodes_since_a_contact() {
        let mut episodes: Vec<EpisodeRecord> = (0..20).map(|i| episode(i, vec![0.0])).collect();
        // 20 episodes: the last two (a tenth) end in a crash after 100 and 300 steps.
        for (i, e) in episodes.iter_mut().enumerate() {
            e.steps = if i == 18 { 100 } else { 300 };
            e.total_reward = -1.0;
            e.collisions = usize::from(i % 3 == 0);
        }
        assert_eq!(average_reward(&episodes[18]), -0.01);
        let expected = (-0.01 - 1.0 / 300.0) / 2.0;
        let got = final_average_reward(&episodes).unwrap();
        assert!((got - expected).abs() < 1e-15, "{got}");
        // Fewer than ten episodes: the last one alone.
        assert_eq!(final_average_reward(&episodes[..9]), Some(-1.0 / 300.0));
        assert_eq!(final_average_reward(&[]), None);
        let mut empty = episode(0, vec![]);
        empty.steps = 0;
        empty.total_reward = -1.0;
        assert_eq!(average_reward(&empty), 0.0);
        // Contacts in episodes 0, 3, 6, ...
        assert_eq!(
            episodes_since_contact(&episodes[..8]),
            vec![0, 1, 2, 0, 1, 2, 0, 1]
        );
    }

    #[test]
    fn the_summary_counts_successes_and_describes_the_first_passes() {
        let mut runs = vec![
            outcome(true, Some(2), &vec![vec![0.0]; 10]),
            outcome(false, None, &vec![vec![0.0]; 10]),
            outcome(true, Some(6), &vec![vec![0.0]; 10]),
            outcome(false, Some(4), &vec![vec![0.0]; 10]),
        ];
        // Final rewards per step: -1/10 in the last episode of run 0, 0 elsewhere.
        runs[0].episodes[9].total_reward = -1.0;
        let s = Summary::of(&runs);
        assert_eq!((s.runs, s.successes, s.runs_with_a_pass), (4, 2, 3));
        assert_eq!(s.mean_first_pass, Some(4.0));
        // Deviations -2, 2, 0 from the mean 4, over n = 3.
        assert_eq!(s.sd_first_pass, Some((8.0f64 / 3.0).sqrt()));
        assert_eq!(s.range_first_pass, Some((2, 6)));
        assert_eq!(s.final_average_reward, Some(-0.1 / 4.0));
        let none = Summary::of::<RunOutcome>(&[]);
        assert_eq!(
            (
                none.mean_first_pass,
                none.range_first_pass,
                none.final_average_reward
            ),
            (None, None, None)
        );
    }

    #[test]
    fn success_dominates_the_per_run_score_then_the_first_pass() {
        let r = |success, first_pass| RunResult {
            success,
            first_pass,
        };
        // Out of 100 episodes: success is worth 101, the first pass at episode f 100 - f.
        assert_eq!(r(true, Some(99)).score(100), 102.0);
        assert_eq!(r(true, None).score(100), 101.0);
        assert_eq!(r(false, Some(1)).score(100), 99.0);
        assert_eq!(r(false, None).score(100), 0.0);
        // A first pass beyond the budget earns nothing.
        assert_eq!(r(false, Some(150)).score(100), 0.0);
        // The latest success beats the earliest failure.
        assert!(r(true, None).score(100) > r(false, Some(0)).score(100));
        let runs = [
            outcome(true, Some(4), &vec![vec![0.0]; 5]),
            outcome(false, None, &vec![vec![0.0]; 7]),
        ];
        let (results, episodes) = run_results(&runs);
        assert_eq!(results, vec![r(true, Some(4)), r(false, None)]);
        assert_eq!(episodes, 7);
    }

    #[test]
    fn the_interval_summary_has_wilsons_rate_and_the_first_passes_bootstrap() {
        let bootstrap = Bootstrap::new(500, 0.95).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let runs = [
            RunResult {
                success: true,
                first_pass: Some(3),
            },
            RunResult {
                success: false,
                first_pass: Some(5),
            },
            RunResult {
                success: true,
                first_pass: None,
            },
            RunResult {
                success: false,
                first_pass: None,
            },
        ];
        let s = IntervalSummary::of(&runs, &bootstrap, &mut rng).unwrap();
        assert_eq!((s.runs, s.successes, s.runs_with_a_pass), (4, 2, 2));
        // 2 of 4: Wilson's centre 0.5 and half-width 0.350 (z = 1.96, by hand).
        let rate = s.success_rate.unwrap();
        assert!((rate.low - 0.150).abs() < 1e-3 && (rate.high - 0.850).abs() < 1e-3);
        // First passes 3 and 5: mean 4; the IQM of two values drops none.
        let m = s.mean_first_pass.unwrap();
        assert_eq!(m.estimate, 4.0);
        assert!(m.low >= 3.0 && m.high <= 5.0);
        assert_eq!(s.iqm_first_pass.unwrap().estimate, 4.0);
        let none = IntervalSummary::of(&[], &bootstrap, &mut rng).unwrap();
        assert_eq!(
            (none.success_rate, none.mean_first_pass, none.iqm_first_pass),
            (None, None, None)
        );
    }

    #[test]
    fn the_grid_is_in_its_declared_order() {
        let axes = GridAxes {
            alphas: vec![1.0, 2.0],
            dampings: vec![0.5, 0.25],
            caps: vec![7.0],
            deltas: vec![10.0, 20.0],
        };
        let order: Vec<(f64, f64, f64)> = axes
            .points()
            .iter()
            .map(|p| (p.alpha, p.damping, p.delta))
            .collect();
        assert_eq!(
            order,
            vec![
                (1.0, 0.5, 10.0),
                (1.0, 0.5, 20.0),
                (1.0, 0.25, 10.0),
                (1.0, 0.25, 20.0),
                (2.0, 0.5, 10.0),
                (2.0, 0.5, 20.0),
                (2.0, 0.25, 10.0),
                (2.0, 0.25, 20.0),
            ]
        );
        assert!(axes.points().iter().all(|p| p.cap == 7.0));
        let declared = GridAxes::declared().points();
        assert_eq!(declared.len(), 27);
        assert_eq!(
            declared[0],
            GridPoint {
                alpha: 0.1,
                cap: 0.0,
                damping: 1e-4,
                delta: 1e-3
            }
        );
        assert_eq!(
            declared[26],
            GridPoint {
                alpha: 1.0,
                cap: 0.0,
                damping: 0.1,
                delta: 0.1
            }
        );
    }

    #[test]
    fn the_tuning_settings_are_the_profiles_with_the_points_step_and_delta() {
        let step = StepSize::Capped {
            alpha: 30.0,
            cap: 0.3,
            damping: 1e-2,
        };
        for method in Method::ALL {
            let s = tuning_settings(method, step, 0.05);
            assert_eq!(s.constants().step_size, step);
            assert_eq!(s.constants().delta, 0.05);
            let mut profile = MethodSettings::with_profile(method, Profile::Faithful);
            *profile.constants_mut() = s.constants().clone();
            assert_eq!(s, profile, "{}", method.name());
        }
    }

    #[test]
    fn the_halving_budget_counts_each_training_run_once() {
        // 9 candidates, 2 runs, 3 rounds: round 0 runs 9 x 2; round 1 keeps 5 with 4 runs
        // (2 new each); round 2 keeps 3 with 8 runs (4 new each): 18 + 10 + 12 = 40 runs.
        let h = Halving {
            first_runs: 2,
            rounds: 3,
            candidates: 9,
        };
        assert_eq!(
            (0..3).map(|r| h.entering(r)).collect::<Vec<_>>(),
            vec![9, 5, 3]
        );
        assert_eq!((h.runs(0), h.runs(1), h.runs(2)), (2, 4, 8));
        assert_eq!((h.reused(0), h.reused(1), h.reused(2)), (0, 10, 12));
        assert_eq!((h.kept(0, 9), h.kept(1, 5), h.kept(2, 3)), (5, 3, 1));
        assert_eq!(h.training_runs(), 40);
        // Two candidates of one run in two rounds: 2 runs, then the survivor's second.
        let tiny = Halving {
            first_runs: 1,
            rounds: 2,
            candidates: 2,
        };
        assert_eq!(tiny.training_runs(), 3);
    }

    fn score(successes: usize, mean_first_pass: f64, final_reward: f64) -> TrainingScore {
        TrainingScore {
            runs: 4,
            successes,
            stable_successes: successes,
            runaway: 0,
            max_theta: None,
            mean_steps_to_first_pass: None,
            mean_first_pass,
            final_reward,
        }
    }

    #[test]
    fn the_rank_puts_successes_first_then_an_early_pass_then_the_reward_then_the_grid() {
        let mut scores = vec![
            (1, score(2, 10.0, -0.01)),
            (2, score(3, 90.0, -0.01)),
            (3, score(2, 5.0, -0.01)),
            (4, score(2, 5.0, -0.01)),
        ];
        rank(&mut scores, |s| &s.1);
        let order: Vec<i32> = scores.iter().map(|s| s.0).collect();
        assert_eq!(order, vec![2, 3, 4, 1]);
        // Candidates that never pass (first pass at the budget of 100) tie on the first two
        // keys; the one whose runs crash later (reward per step closer to 0) goes first,
        // and equal rewards keep the given order.
        let mut never = vec![
            (1, score(0, 100.0, -0.004)),
            (2, score(0, 100.0, -0.001)),
            (3, score(0, 100.0, -0.004)),
            (4, score(1, 100.0, -0.02)),
        ];
        rank(&mut never, |s| &s.1);
        let order: Vec<i32> = never.iter().map(|s| s.0).collect();
        assert_eq!(order, vec![4, 2, 1, 3]);
    }

    #[test]
    fn a_training_score_counts_successes_reports_the_stable_ones_and_the_budget_for_no_pass() {
        let small = vec![1.0; 32];
        let mut large = vec![1.0; 32];
        large[7] = -2.0 * THETA_BOUND;
        let mut runs = vec![
            outcome(true, Some(3), &[small.clone(), small.clone()]),
            outcome(true, Some(5), &[large, small.clone()]),
            outcome(false, Some(7), &[small.clone(), small.clone()]),
            outcome(false, None, &[small.clone(), small.clone()]),
        ];
        // Crashes after 100 and 400 steps in the last episodes of runs 0 and 1.
        runs[0].episodes[1].steps = 100;
        runs[0].episodes[1].total_reward = -1.0;
        runs[1].episodes[1].steps = 400;
        runs[1].episodes[1].total_reward = -1.0;
        let s = TrainingScore::of(PolicyForm::Flat32, &runs, 100);
        // Both successes count; the one whose coefficients ran away is not a stable one.
        assert_eq!(
            (s.runs, s.successes, s.stable_successes, s.runaway),
            (4, 2, 1, 1)
        );
        assert_eq!(s.max_theta, Some(2e3));
        assert_eq!(s.mean_first_pass, (3.0 + 5.0 + 7.0 + 100.0) / 4.0);
        assert_eq!(s.final_reward, (-0.01 - 0.0025) / 4.0);
        // The first passes lie beyond these two-episode runs: no steps to count.
        assert_eq!(s.mean_steps_to_first_pass, None);
        // A pass in episode 1 of two 10-step episodes, and one in episode 0: 20 and 10.
        let early = [
            outcome(true, Some(1), &[small.clone(), small.clone()]),
            outcome(true, Some(0), &[small.clone(), small.clone()]),
        ];
        let s = TrainingScore::of(PolicyForm::Flat32, &early, 100);
        assert_eq!(s.mean_steps_to_first_pass, Some(15.0));
        // Without episodes, the worst reward per step.
        let bare = outcome(true, None, &[]);
        let s = TrainingScore::of(PolicyForm::Flat4, &[bare], 20);
        assert_eq!(
            (s.final_reward, s.mean_first_pass, s.successes),
            (-1.0, 20.0, 1)
        );
    }
}
