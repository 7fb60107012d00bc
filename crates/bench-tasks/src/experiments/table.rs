//! The per-run table: one row per run, the numbers every claim, summary and verdict is
//! computed from, written as CSV beside them (`runs.csv`) so that a reader can recompute each
//! number without the run files.
//!
//! A row holds a run's place (experiment, method, variant, study, run, seed), its verdict
//! under both readings of success ([`RunRow::success`], the paper's test, the one
//! definition; [`RunRow::bounded`], whether its leaf coefficients stayed within
//! [`THETA_BOUND`], which the second reading adds), its first pass in episodes and in
//! environment steps, its steps of learning and of the test, and the diagnostics a reader
//! checks a verdict against (the largest |Theta|, the iterations whose step was held, the
//! final reward per step).
//!
//! Environment steps to the first pass count every step of every learning episode up to and
//! including the episode of the first pass: the pass happens within that episode, whose
//! steps after the pass are counted too (a bound at most one episode high, the same for
//! every method).
//!
//! ```
//! use bench_tasks::experiments::table::{RunRow, read_csv, write_csv};
//! use bench_tasks::experiments::{Experiment, Method};
//!
//! let row = RunRow {
//!     experiment: Experiment::Table1,
//!     method: Method::OffNac,
//!     variant: String::new(),
//!     study: String::new(),
//!     run: 0,
//!     seed: 7,
//!     episodes: 500,
//!     success: true,
//!     first_pass: Some(12),
//!     steps_to_first_pass: Some(31_000),
//!     learning_steps: 400_000,
//!     test_steps: 9_000,
//!     max_abs_theta: 12.5,
//!     bounded: true,
//!     held_iterations: 0,
//!     final_reward_per_step: Some(-1e-4),
//! };
//! let bytes = write_csv(std::slice::from_ref(&row))?;
//! assert_eq!(read_csv(&bytes)?, vec![row]);
//! # Ok::<(), bench_tasks::experiments::table::TableError>(())
//! ```

use rand::Rng;
use serde::{Deserialize, Serialize};

use super::record::RunRecord;
use super::scoring::{
    RunResult, Summary, THETA_BOUND, final_average_reward, max_abs_theta, max_leaf_coefficient,
    within_theta_bound,
};
use super::{Experiment, Method, MethodSettings, PolicyForm};
use crate::statistics::{Bootstrap, Interval, Pairing, StatisticsError, interquartile_mean, mean};

/// The file name of a directory's per-run table.
pub const RUNS_CSV: &str = "runs.csv";

/// The columns, in order: the header of every per-run table.
pub const COLUMNS: [&str; 16] = [
    "experiment",
    "method",
    "variant",
    "study",
    "run",
    "seed",
    "episodes",
    "success",
    "first_pass",
    "steps_to_first_pass",
    "learning_steps",
    "test_steps",
    "max_abs_theta",
    "bounded",
    "held_iterations",
    "final_reward_per_step",
];

/// Which reading of success a comparison uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Reading {
    /// The paper's test after learning ([`RunRow::success`]): the one definition.
    Test,
    /// The test, and |Theta| within [`THETA_BOUND`] in every episode ([`RunRow::bounded`]):
    /// a second reading, reported beside the first for the tree, whose coefficients grow
    /// without bound while its actions saturate.
    Bounded,
}

impl Reading {
    /// In words.
    pub fn name(self) -> &'static str {
        match self {
            Reading::Test => "the test",
            Reading::Bounded => "the test and |Theta| <= 1e3",
        }
    }
}

/// One run of the per-run table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunRow {
    /// The experiment.
    pub experiment: Experiment,
    /// The method.
    pub method: Method,
    /// The variant label (empty for the catalogue's own settings).
    pub variant: String,
    /// The study directory when it is not the experiment's (empty otherwise).
    pub study: String,
    /// Run index i.
    pub run: usize,
    /// The run's seed.
    pub seed: u64,
    /// Learning episodes (the episode budget of the per-run score).
    pub episodes: usize,
    /// The paper's test after learning passed (the one definition of success).
    pub success: bool,
    /// The first learning episode with a pass (from 0), if any.
    pub first_pass: Option<usize>,
    /// Environment steps of the learning episodes up to and including the first pass's.
    pub steps_to_first_pass: Option<u64>,
    /// Environment steps of all the learning episodes.
    pub learning_steps: u64,
    /// Environment steps of the test after learning.
    pub test_steps: usize,
    /// The largest |Theta_i| over every episode: the leaf coefficients of the tree and of
    /// the flat 32-parameter policy, the parameters themselves for the 4-parameter policy
    /// (infinite if a parameter was not finite).
    pub max_abs_theta: f64,
    /// The leaf coefficients stayed within [`THETA_BOUND`] (always true for the 4-parameter
    /// policy, which has no leaves).
    pub bounded: bool,
    /// Policy-improvement iterations whose step was held (the critic did not solve).
    pub held_iterations: usize,
    /// The mean reward per step over the last tenth of the episodes.
    pub final_reward_per_step: Option<f64>,
}

impl RunRow {
    /// The row of a run record.
    pub fn of(record: &RunRecord) -> RunRow {
        let outcome = &record.outcome;
        let policy = record.id.settings.method.policy;
        let leaves = max_leaf_coefficient(policy, outcome);
        let max_abs_theta = outcome
            .episodes
            .iter()
            .map(|e| max_abs_theta(policy, &e.theta))
            .fold(0.0, f64::max);
        RunRow {
            experiment: record.id.experiment,
            method: record.id.method,
            variant: record.id.variant.clone().unwrap_or_default(),
            study: record.id.study.clone().unwrap_or_default(),
            run: record.id.run,
            seed: record.id.seed,
            episodes: record.id.settings.episodes,
            success: outcome.success,
            first_pass: outcome.first_pass,
            steps_to_first_pass: outcome.steps_to_first_pass(),
            learning_steps: outcome.learning_steps(),
            test_steps: outcome.evaluation.steps,
            max_abs_theta,
            bounded: within_theta_bound(leaves),
            held_iterations: outcome.episodes.iter().map(|e| e.held_iterations()).sum(),
            final_reward_per_step: final_average_reward(&outcome.episodes),
        }
    }

    /// Success under `reading`.
    pub fn succeeded(&self, reading: Reading) -> bool {
        match reading {
            Reading::Test => self.success,
            Reading::Bounded => self.success && self.bounded,
        }
    }

    /// The comparisons' view of the run under `reading`.
    pub fn result(&self, reading: Reading) -> RunResult {
        RunResult {
            success: self.succeeded(reading),
            first_pass: self.first_pass,
        }
    }

    /// The per-run score under `reading` ([`RunResult::score`] with the run's episodes).
    pub fn score(&self, reading: Reading) -> f64 {
        self.result(reading).score(self.episodes)
    }

    /// The per-run order with the first pass counted in environment steps, larger is better:
    /// a success is worth 2^52, more than any earliness; then 2^50 minus the steps to the
    /// first pass (0 without a pass, and for a count of 2^50 steps or more). Exact: every
    /// value is an integer below 2^53.
    pub fn steps_score(&self, reading: Reading) -> f64 {
        const SUCCESS: u64 = 1 << 52;
        const HORIZON: u64 = 1 << 50;
        let earliness = self
            .steps_to_first_pass
            .map_or(0, |s| HORIZON - s.min(HORIZON));
        let success = if self.succeeded(reading) { SUCCESS } else { 0 };
        (success + earliness) as f64
    }
}

/// What can go wrong with a per-run table.
#[derive(Debug, thiserror::Error)]
pub enum TableError {
    /// The CSV could not be written or read.
    #[error("the per-run table: {0}")]
    Csv(#[from] csv::Error),
    /// The header is not [`COLUMNS`].
    #[error("the per-run table's header is {found:?}, not the columns {expected:?}")]
    Header {
        /// The header found.
        found: Vec<String>,
        /// The columns expected.
        expected: Vec<String>,
    },
    /// A row contradicts itself.
    #[error("row {row} of the per-run table: {why}")]
    Inconsistent {
        /// The row (from 1, after the header).
        row: usize,
        /// What is wrong.
        why: String,
    },
}

/// A CSV reader over `bytes` whose header has been checked to be `columns`
/// ([`TableError::Header`] otherwise).
pub(crate) fn reader_with_header<'a>(
    bytes: &'a [u8],
    columns: &[&str],
) -> Result<csv::Reader<&'a [u8]>, TableError> {
    let mut r = csv::ReaderBuilder::new().from_reader(bytes);
    let header: Vec<String> = r.headers()?.iter().map(str::to_string).collect();
    if header != columns {
        return Err(TableError::Header {
            found: header,
            expected: columns.iter().map(|c| c.to_string()).collect(),
        });
    }
    Ok(r)
}

/// The rows as CSV, with the header [`COLUMNS`]; floats written in their shortest form that
/// reads back to the same value.
pub fn write_csv(rows: &[RunRow]) -> Result<Vec<u8>, TableError> {
    let mut w = csv::WriterBuilder::new()
        .has_headers(false)
        .from_writer(Vec::new());
    w.write_record(COLUMNS)?;
    for row in rows {
        w.serialize(row)?;
    }
    w.flush().map_err(csv::Error::from)?;
    w.into_inner()
        .map_err(|e| TableError::Csv(csv::Error::from(e.into_error())))
}

/// Reads a per-run table written by [`write_csv`] (or by hand, with the same columns):
/// refuses another header, a value that does not parse, a first pass beyond the episodes, a
/// step count of the first pass beyond the learning steps and a first pass without its
/// steps (or the reverse).
pub fn read_csv(bytes: &[u8]) -> Result<Vec<RunRow>, TableError> {
    let mut r = reader_with_header(bytes, &COLUMNS)?;
    let mut rows = Vec::new();
    for (i, row) in r.deserialize().enumerate() {
        let row: RunRow = row?;
        let bad = |why: String| TableError::Inconsistent { row: i + 1, why };
        match (row.first_pass, row.steps_to_first_pass) {
            (Some(f), _) if f >= row.episodes => {
                return Err(bad(format!(
                    "first pass in episode {f} of a run of {} episodes",
                    row.episodes
                )));
            }
            (Some(_), Some(s)) if s > row.learning_steps => {
                return Err(bad(format!(
                    "{s} steps to the first pass but {} steps of learning",
                    row.learning_steps
                )));
            }
            (Some(_), None) | (None, Some(_)) => {
                return Err(bad(
                    "a first pass needs its steps, and steps a first pass".to_string()
                ));
            }
            _ => {}
        }
        if row.max_abs_theta.is_nan() || row.max_abs_theta < 0.0 {
            return Err(bad(format!("max |Theta| = {}", row.max_abs_theta)));
        }
        if row.max_abs_theta > THETA_BOUND
            && row.bounded
            && MethodSettings::paper(row.method).policy != PolicyForm::Flat4
        {
            return Err(bad(format!(
                "bounded, but max |Theta| = {} exceeds {THETA_BOUND}",
                row.max_abs_theta
            )));
        }
        rows.push(row);
    }
    Ok(rows)
}

/// The summary of one method's rows: the numbers [`Summary::of`] gives from its run
/// records.
pub fn summary(rows: &[&RunRow]) -> Summary {
    let firsts: Vec<usize> = rows.iter().filter_map(|r| r.first_pass).collect();
    let finals: Vec<f64> = rows
        .iter()
        .filter_map(|r| r.final_reward_per_step)
        .collect();
    let to_first: Vec<f64> = rows
        .iter()
        .filter_map(|r| r.steps_to_first_pass.map(|s| s as f64))
        .collect();
    let learning: Vec<f64> = rows.iter().map(|r| r.learning_steps as f64).collect();
    let successes = rows.iter().filter(|r| r.success).count();
    Summary::from_values(
        rows.len(),
        successes,
        &firsts,
        &finals,
        &to_first,
        &learning,
    )
}

/// The environment steps to the first pass of one method's rows (the runs with a pass), with
/// the bootstrap intervals of their mean and interquartile mean.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct StepsSummary {
    /// Runs with a pass.
    pub runs_with_a_pass: usize,
    /// The mean steps to the first pass, with its bootstrap interval.
    pub mean: Option<Interval>,
    /// The interquartile mean, with its bootstrap interval.
    pub iqm: Option<Interval>,
}

impl StepsSummary {
    /// The steps of `rows`; the bootstrap draws from `rng`, the mean's resamples first.
    pub fn of<R: Rng + ?Sized>(
        rows: &[&RunRow],
        bootstrap: &Bootstrap,
        rng: &mut R,
    ) -> Result<StepsSummary, StatisticsError> {
        let steps: Vec<f64> = rows
            .iter()
            .filter_map(|r| r.steps_to_first_pass.map(|s| s as f64))
            .collect();
        if steps.is_empty() {
            return Ok(StepsSummary {
                runs_with_a_pass: 0,
                mean: None,
                iqm: None,
            });
        }
        Ok(StepsSummary {
            runs_with_a_pass: steps.len(),
            mean: Some(bootstrap.interval(&[&steps], mean, rng)?),
            iqm: Some(bootstrap.interval(&[&steps], interquartile_mean, rng)?),
        })
    }
}

/// The per-run scores ([`RunRow::score`]'s order under `reading`) of two sets of rows to be
/// compared, on one episode budget, the longest run's of either: a run without a pass earns
/// the same on both sides.
pub fn scores(x: &[&RunRow], y: &[&RunRow], reading: Reading) -> (Vec<f64>, Vec<f64>) {
    let episodes = x.iter().chain(y).map(|r| r.episodes).max().unwrap_or(0);
    let score = |rows: &[&RunRow]| -> Vec<f64> {
        rows.iter()
            .map(|r| r.result(reading).score(episodes))
            .collect()
    };
    (score(x), score(y))
}

/// How the runs of two methods are related: [`Pairing::Paired`] where run i of each has the
/// same seed for every i (the experiments draw a run's seed from the master seed and the run
/// index, not the method), otherwise [`Pairing::Independent`].
pub fn pairing(x: &[&RunRow], y: &[&RunRow]) -> Pairing {
    pairing_of_seeds(x.iter().map(|r| r.seed), y.iter().map(|r| r.seed))
}

/// [`Pairing::Paired`] where the two runs' seeds are equal in order, one for one.
pub(crate) fn pairing_of_seeds(
    x: impl ExactSizeIterator<Item = u64>,
    y: impl ExactSizeIterator<Item = u64>,
) -> Pairing {
    if x.len() == y.len() && x.zip(y).all(|(a, b)| a == b) {
        Pairing::Paired
    } else {
        Pairing::Independent
    }
}

/// The rows of `method` (any variant and study) in `rows`, by run index.
pub fn rows_of(rows: &[RunRow], method: Method) -> Vec<&RunRow> {
    let mut of: Vec<&RunRow> = rows.iter().filter(|r| r.method == method).collect();
    of.sort_by_key(|r| r.run);
    of
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row() -> RunRow {
        RunRow {
            experiment: Experiment::Table4,
            method: Method::Hierarchical,
            variant: "k10".into(),
            study: "reuse".into(),
            run: 3,
            seed: u64::MAX,
            episodes: 100,
            success: true,
            first_pass: Some(12),
            steps_to_first_pass: Some(40_000),
            learning_steps: 1_000_000,
            test_steps: 40_000,
            max_abs_theta: 2.978e6,
            bounded: false,
            held_iterations: 2,
            final_reward_per_step: Some(-3.0e-5),
        }
    }

    #[test]
    fn a_table_reads_back_what_was_written_with_every_column() {
        let mut none = row();
        none.first_pass = None;
        none.steps_to_first_pass = None;
        none.final_reward_per_step = None;
        none.max_abs_theta = f64::INFINITY;
        let rows = vec![row(), none];
        let bytes = write_csv(&rows).unwrap();
        let text = String::from_utf8(bytes.clone()).unwrap();
        assert_eq!(text.lines().next().unwrap(), COLUMNS.join(","));
        assert_eq!(read_csv(&bytes).unwrap(), rows);
    }

    #[test]
    fn a_table_that_contradicts_itself_is_refused() {
        type Edit = Box<dyn Fn(&mut RunRow)>;
        let cases: Vec<(Edit, &str)> = vec![
            (
                Box::new(|r| r.first_pass = Some(100)),
                "first pass in episode 100",
            ),
            (
                Box::new(|r| r.steps_to_first_pass = Some(2_000_000)),
                "steps of learning",
            ),
            (
                Box::new(|r| r.steps_to_first_pass = None),
                "needs its steps",
            ),
            (Box::new(|r| r.max_abs_theta = f64::NAN), "max |Theta|"),
            (Box::new(|r| r.bounded = true), "bounded, but"),
        ];
        for (edit, message) in cases {
            let mut r = row();
            edit(&mut r);
            let bytes = write_csv(&[r]).unwrap();
            let e = read_csv(&bytes).unwrap_err().to_string();
            assert!(e.contains(message), "{e}");
        }
        let e = read_csv(b"experiment,method\n").unwrap_err();
        assert!(matches!(e, TableError::Header { .. }), "{e}");
        let mut text = String::from_utf8(write_csv(&[row()]).unwrap()).unwrap();
        text = text.replace(",true,", ",maybe,");
        assert!(matches!(read_csv(text.as_bytes()), Err(TableError::Csv(_))));
    }

    #[test]
    fn the_steps_order_puts_success_first_then_fewer_steps() {
        let fast = RunRow {
            steps_to_first_pass: Some(10),
            ..row()
        };
        let slow = RunRow {
            steps_to_first_pass: Some(20_000),
            ..row()
        };
        let failed = RunRow {
            success: false,
            steps_to_first_pass: Some(1),
            ..row()
        };
        let never = RunRow {
            success: false,
            first_pass: None,
            steps_to_first_pass: None,
            ..row()
        };
        let order = [fast, slow, failed, never];
        for pair in order.windows(2) {
            assert!(pair[0].steps_score(Reading::Test) > pair[1].steps_score(Reading::Test));
        }
        assert_eq!(order[3].steps_score(Reading::Test), 0.0);
        // The unbounded success of `row` fails the second reading.
        assert_eq!(
            order[0].steps_score(Reading::Bounded),
            (1u64 << 50) as f64 - 10.0
        );
    }

    #[test]
    fn the_two_readings_differ_only_for_an_unbounded_success() {
        let r = row();
        assert!(r.succeeded(Reading::Test) && !r.succeeded(Reading::Bounded));
        // Success is worth the budget plus one; the earliness 100 - 12 follows.
        assert_eq!(r.score(Reading::Test), 101.0 + 88.0);
        assert_eq!(r.score(Reading::Bounded), 88.0);
        let calm = RunRow {
            bounded: true,
            max_abs_theta: 10.0,
            ..row()
        };
        assert_eq!(calm.score(Reading::Test), calm.score(Reading::Bounded));
    }
}
