//! The benchmark's per-run table and its scoring: one row per run of a method on a task
//! (`<task>-runs.csv`, written by `python/bench/benchmark.py`), the per-run order that P(X
//! better than Y) is computed on, and the summary of a method's runs on a task.
//!
//! A run is scored by the learning steps it took to reach the task's threshold (its first
//! evaluation at or above it; on the crank course, its first pass). The per-run order ranks a
//! run that reached the threshold above one that did not, an earlier one above a later one,
//! and two that did not by their final return ([`BenchmarkRow::score`]). The steps' mean and
//! IQM count a run that did not reach it at its whole budget
//! ([`BenchmarkRow::steps_or_budget`]), so that a method that rarely reaches the threshold
//! cannot look fast.
//!
//! ```
//! use bench_tasks::experiments::benchmark::{read_csv, summarise};
//! let csv = "task,method,library,candidate,seed,steps_to_threshold,final_return,reached,seconds,env_steps,budget,revision\n\
//!            T,off-nac,offnac,c,1,1000,500.0,true,1.0,5000,5000,r\n\
//!            T,reinforce,offnac,c,1,,80.0,false,1.0,5000,5000,r\n";
//! let rows = read_csv(csv.as_bytes())?;
//! let summaries = summarise(&rows, 1)?;
//! assert_eq!(summaries[1].method, "reinforce");
//! assert_eq!(summaries[1].p_off_nac_better.unwrap().estimate, 1.0);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use std::collections::BTreeMap;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::table::{TableError, pairing_of_seeds, reader_with_header};
use super::verdict::{Comparison, Judgement, VerdictRule, judge};
use crate::statistics::{
    Bootstrap, Interval, Pairing, StatisticsError, interquartile_mean, mean,
    probability_of_improvement_interval, wilson,
};

/// The columns of a benchmark's per-run table, in order.
pub const COLUMNS: [&str; 12] = [
    "task",
    "method",
    "library",
    "candidate",
    "seed",
    "steps_to_threshold",
    "final_return",
    "reached",
    "seconds",
    "env_steps",
    "budget",
    "revision",
];

/// The benchmark's sealed master seed (`docs/benchmark-protocol.md`): its runs give the
/// verdicts, once, from a clean committed revision; 0 seeds the tuning, 2026 the validation
/// runs.
pub const BENCHMARK_SEALED_MASTER_SEED: u64 = 2029;

/// The method every other is compared with.
pub const REFERENCE: &str = "off-nac";

/// One row of a benchmark's per-run table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BenchmarkRow {
    /// The task.
    pub task: String,
    /// The method.
    pub method: String,
    /// Whose implementation.
    pub library: String,
    /// The candidate's settings, as a label.
    pub candidate: String,
    /// The run's seed (the same for every method's run of that index).
    pub seed: u64,
    /// Learning steps to the threshold (empty when it was not reached).
    pub steps_to_threshold: Option<u64>,
    /// The last evaluation's mean return (the crank course: passes per episode over the
    /// last 10 learning episodes).
    pub final_return: f64,
    /// Whether the threshold was reached.
    pub reached: bool,
    /// Wall seconds of learning, evaluations excluded.
    pub seconds: f64,
    /// Learning steps taken.
    pub env_steps: u64,
    /// The learning budget in steps (empty for the crank course's budget of episodes).
    pub budget: Option<u64>,
    /// The code revision of the run.
    pub revision: String,
}

impl BenchmarkRow {
    /// The per-run order's score, larger better: a run that reached the threshold ranks above
    /// one that did not, earlier above later; two that did not rank by their final return.
    /// Only the order matters (P is a rank statistic).
    pub fn score(&self) -> f64 {
        match self.steps_to_threshold {
            Some(steps) if self.reached => 1e12 - steps as f64,
            _ => -1e12 + self.final_return,
        }
    }

    /// The steps to the threshold, or the whole budget (the steps taken where there is no
    /// budget in steps) when it was not reached.
    pub fn steps_or_budget(&self) -> f64 {
        match self.steps_to_threshold {
            Some(s) if self.reached => s as f64,
            _ => self.budget.unwrap_or(self.env_steps) as f64,
        }
    }
}

/// Reads a per-run table, checking its header and refusing a row that contradicts itself:
/// `reached` without its steps (or steps without `reached`), steps to the threshold beyond
/// the steps taken, or a non-finite return or time.
pub fn read_csv(bytes: &[u8]) -> Result<Vec<BenchmarkRow>, TableError> {
    let mut r = reader_with_header(bytes, &COLUMNS)?;
    let mut rows = Vec::new();
    for (i, row) in r.deserialize().enumerate() {
        let row: BenchmarkRow = row?;
        let bad = |why: String| TableError::Inconsistent { row: i + 1, why };
        if row.reached != row.steps_to_threshold.is_some() {
            return Err(bad(format!(
                "reached = {} but steps_to_threshold = {:?}",
                row.reached, row.steps_to_threshold
            )));
        }
        if let Some(s) = row.steps_to_threshold
            && s > row.env_steps
        {
            return Err(bad(format!(
                "{s} steps to the threshold but {} steps taken",
                row.env_steps
            )));
        }
        let valid = row.final_return.is_finite() && row.seconds.is_finite() && row.seconds >= 0.0;
        if !valid {
            return Err(bad(format!(
                "final return {} and seconds {}: not finite",
                row.final_return, row.seconds
            )));
        }
        rows.push(row);
    }
    Ok(rows)
}

/// One method's summary on one task.
#[derive(Debug, Clone, Serialize)]
pub struct MethodSummary {
    /// The method.
    pub method: String,
    /// Its runs.
    pub runs: usize,
    /// Runs that reached the threshold.
    pub reached: usize,
    /// The share of them, with its Wilson 95 % interval.
    pub reached_share: Interval,
    /// Mean steps to the threshold (the budget where not reached), stratified bootstrap 95 %.
    pub mean_steps: Interval,
    /// Their interquartile mean, stratified bootstrap 95 %.
    pub iqm_steps: Interval,
    /// Mean final return.
    pub final_return: f64,
    /// Mean wall seconds of a run's learning.
    pub seconds: f64,
    /// P(off-NAC better than this method) on [`BenchmarkRow::score`], the rank-based score
    /// interval at 95 %, paired by seed where both have the same seeds (None for off-NAC
    /// itself, or without off-NAC runs).
    pub p_off_nac_better: Option<Interval>,
}

/// The summary of one task's rows, one entry per method in name order; `seed` seeds the
/// bootstrap.
pub fn summarise(rows: &[BenchmarkRow], seed: u64) -> Result<Vec<MethodSummary>, StatisticsError> {
    let by_method = runs_by_method(rows);
    let bootstrap = Bootstrap::new(2000, 0.95)?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let reference = by_method.get(REFERENCE);
    let mut out = Vec::new();
    for (method, runs) in &by_method {
        let steps: Vec<f64> = runs.iter().map(|r| r.steps_or_budget()).collect();
        let reached = runs.iter().filter(|r| r.reached).count();
        let p = match reference {
            Some(off) if *method != REFERENCE => Some(p_reference_better(off, runs)?),
            _ => None,
        };
        out.push(MethodSummary {
            method: method.to_string(),
            runs: runs.len(),
            reached,
            reached_share: wilson(reached, runs.len())?,
            mean_steps: bootstrap.interval(&[&steps], mean, &mut rng)?,
            iqm_steps: bootstrap.interval(&[&steps], interquartile_mean, &mut rng)?,
            final_return: mean(&runs.iter().map(|r| r.final_return).collect::<Vec<_>>()),
            seconds: mean(&runs.iter().map(|r| r.seconds).collect::<Vec<_>>()),
            p_off_nac_better: p,
        });
    }
    Ok(out)
}

/// Each method's runs, sorted by seed (so that run i of two methods pairs where their seeds
/// agree).
fn runs_by_method(rows: &[BenchmarkRow]) -> BTreeMap<&str, Vec<&BenchmarkRow>> {
    let mut by_method: BTreeMap<&str, Vec<&BenchmarkRow>> = BTreeMap::new();
    for r in rows {
        by_method.entry(&r.method).or_default().push(r);
    }
    for runs in by_method.values_mut() {
        runs.sort_by_key(|r| r.seed);
    }
    by_method
}

/// The scores of the reference's runs and another method's, and how they pair: the samples
/// of P(off-NAC better).
fn comparison_samples(
    reference: &[&BenchmarkRow],
    other: &[&BenchmarkRow],
) -> (Vec<f64>, Vec<f64>, Pairing) {
    (
        reference.iter().map(|r| r.score()).collect(),
        other.iter().map(|r| r.score()).collect(),
        pairing_of_seeds(
            reference.iter().map(|r| r.seed),
            other.iter().map(|r| r.seed),
        ),
    )
}

/// P(off-NAC better than `other`), the 95 % score interval.
fn p_reference_better(
    reference: &[&BenchmarkRow],
    other: &[&BenchmarkRow],
) -> Result<Interval, StatisticsError> {
    let (x, y, pairing) = comparison_samples(reference, other);
    probability_of_improvement_interval(&x, &y, pairing, 0.95)
}

/// The on-policy gradient baselines of the protocol's goal: off-NAC is to be ahead of every
/// one of them present on a task.
pub const ON_POLICY_BASELINES: [&str; 10] = [
    "on-nac",
    "on-nac-beta0",
    "reinforce",
    "gpomdp",
    "enac",
    "mushroom-reinforce",
    "mushroom-gpomdp",
    "mushroom-gpomdp-padded",
    "mushroom-enac",
    "sb3-ppo",
];

/// The task that is reported beside the family, not in it.
pub const CRANK_TASK: &str = "CrankCourse";

/// The verdict on one standard task: off-NAC against its best baseline, the method other than
/// off-NAC with the lowest estimate of P(off-NAC better) (`docs/benchmark-protocol.md`).
#[derive(Debug, Clone, Serialize)]
pub struct TaskVerdict {
    /// The task.
    pub task: String,
    /// The best baseline.
    pub best_baseline: String,
    /// The family's judgement of P(off-NAC better than the best baseline).
    pub judgement: Judgement,
    /// Whether off-NAC is ahead of every on-policy gradient baseline present (each
    /// uncorrected 95 % interval above 1/2), and the ones it is not ahead of.
    pub ahead_of_every_on_policy_baseline: bool,
    /// The on-policy gradient baselines off-NAC is not ahead of.
    pub not_ahead_of: Vec<String>,
}

/// The family of the standard tasks' verdicts, Holm-corrected over the tasks, from each
/// task's rows; the crank course is left out, as is a task without off-NAC runs or without a
/// baseline.
pub fn family_verdicts(
    tasks: &[(String, Vec<BenchmarkRow>)],
    rule: &VerdictRule,
) -> Result<Vec<TaskVerdict>, StatisticsError> {
    struct Entry {
        task: String,
        baseline: String,
        x: Vec<f64>,
        y: Vec<f64>,
        pairing: Pairing,
        not_ahead_of: Vec<String>,
    }
    let mut entries = Vec::new();
    for (task, rows) in tasks {
        if task == CRANK_TASK {
            continue;
        }
        let by_method = runs_by_method(rows);
        let Some(off) = by_method.get(REFERENCE) else {
            continue;
        };
        let mut best: Option<(f64, &str)> = None;
        let mut not_ahead_of = Vec::new();
        for (method, runs) in by_method.iter().filter(|(m, _)| **m != REFERENCE) {
            let p = p_reference_better(off, runs)?;
            if best.is_none_or(|(estimate, _)| p.estimate < estimate) {
                best = Some((p.estimate, method));
            }
            if ON_POLICY_BASELINES.contains(method) && p.low <= 0.5 {
                not_ahead_of.push(method.to_string());
            }
        }
        let Some((_, best)) = best else {
            continue;
        };
        let (x, y, pairing) = comparison_samples(off, &by_method[best]);
        entries.push(Entry {
            task: task.clone(),
            baseline: best.to_string(),
            x,
            y,
            pairing,
            not_ahead_of,
        });
    }
    let family: Vec<Option<Comparison<'_>>> = entries
        .iter()
        .map(|e| {
            Some(Comparison {
                x: &e.x,
                y: &e.y,
                pairing: e.pairing,
            })
        })
        .collect();
    let judged = judge(&family, rule)?;
    Ok(entries
        .iter()
        .zip(judged)
        .filter_map(|(e, j)| {
            j.map(|judgement| TaskVerdict {
                task: e.task.clone(),
                best_baseline: e.baseline.clone(),
                judgement,
                ahead_of_every_on_policy_baseline: e.not_ahead_of.is_empty(),
                not_ahead_of: e.not_ahead_of.clone(),
            })
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(method: &str, seed: u64, steps: Option<u64>, final_return: f64) -> BenchmarkRow {
        BenchmarkRow {
            task: "T".into(),
            method: method.into(),
            library: "offnac".into(),
            candidate: "c".into(),
            seed,
            steps_to_threshold: steps,
            final_return,
            reached: steps.is_some(),
            seconds: 1.0,
            env_steps: 10_000,
            budget: Some(10_000),
            revision: "r".into(),
        }
    }

    #[test]
    fn the_order_puts_reaching_first_then_fewer_steps_then_the_return() {
        let early = row("a", 1, Some(100), 0.0);
        let late = row("a", 1, Some(900), 0.0);
        let high = row("a", 1, None, 50.0);
        let low = row("a", 1, None, -50.0);
        assert!(early.score() > late.score());
        assert!(late.score() > high.score());
        assert!(high.score() > low.score());
        assert_eq!(low.steps_or_budget(), 10_000.0);
        assert_eq!(late.steps_or_budget(), 900.0);
    }

    #[test]
    fn off_nac_ahead_on_every_seed_gives_p_near_one_and_counts_the_budget() {
        let mut rows = Vec::new();
        for s in 0..20 {
            rows.push(row("off-nac", s, Some(1000 + s), 0.0));
            rows.push(row(
                "reinforce",
                s,
                if s < 5 { Some(5000 + s) } else { None },
                0.0,
            ));
        }
        let summaries = summarise(&rows, 1).unwrap();
        let off = summaries.iter().find(|s| s.method == "off-nac").unwrap();
        let other = summaries.iter().find(|s| s.method == "reinforce").unwrap();
        assert_eq!((off.reached, other.reached), (20, 5));
        assert!(off.p_off_nac_better.is_none());
        let p = other.p_off_nac_better.unwrap();
        assert_eq!(p.estimate, 1.0);
        assert!(p.low > 0.8, "{p:?}");
        // Seeds 0..4 of reinforce reach it after 5000 + s steps; the 15 others count 10,000.
        let expected = (5.0 * 5002.0 + 15.0 * 10_000.0) / 20.0;
        assert!((other.mean_steps.estimate - expected).abs() < 1e-9);
        // The same runs in another order give the same summary (runs pair by seed).
        rows.reverse();
        let again = summarise(&rows, 1).unwrap();
        assert_eq!(again[1].p_off_nac_better, other.p_off_nac_better);
    }

    #[test]
    fn the_family_judges_off_nac_against_the_hardest_baseline_of_each_standard_task() {
        let mut tasks = Vec::new();
        for (name, gap) in [("A", 5000), ("B", 0), ("CrankCourse", 5000)] {
            let mut rows = Vec::new();
            for s in 0..20u64 {
                let task = |mut r: BenchmarkRow| {
                    r.task = name.into();
                    r
                };
                rows.push(task(row("off-nac", s, Some(1000 + s), 0.0)));
                // reinforce is far behind on both tasks; on-nac is `gap` steps behind.
                rows.push(task(row("reinforce", s, None, 0.0)));
                rows.push(task(row("on-nac", s, Some(1000 + gap + s), 0.0)));
            }
            tasks.push((name.to_string(), rows));
        }
        let verdicts = family_verdicts(&tasks, &VerdictRule::default()).unwrap();
        assert_eq!(verdicts.len(), 2, "the crank course is not in the family");
        let (a, b) = (&verdicts[0], &verdicts[1]);
        assert_eq!((a.task.as_str(), a.best_baseline.as_str()), ("A", "on-nac"));
        assert_eq!(
            a.judgement.verdict,
            crate::experiments::verdict::Verdict::Better
        );
        assert!(a.ahead_of_every_on_policy_baseline);
        assert_eq!(a.judgement.family, 2);
        // On B on-nac's runs equal off-NAC's: the best baseline, and off-NAC is not ahead.
        assert_eq!(b.best_baseline, "on-nac");
        assert_ne!(
            b.judgement.verdict,
            crate::experiments::verdict::Verdict::Better
        );
        assert_eq!(b.not_ahead_of, vec!["on-nac".to_string()]);
    }

    #[test]
    fn a_row_that_contradicts_itself_is_refused() {
        let header = COLUMNS.join(",") + "\n";
        let table = |line: &str| format!("{header}{line}\n");
        assert!(read_csv(table("T,a,offnac,c,1,,1.0,true,1.0,10,10,r").as_bytes()).is_err());
        assert!(read_csv(table("T,a,offnac,c,1,5,1.0,false,1.0,10,10,r").as_bytes()).is_err());
        assert!(read_csv(table("T,a,offnac,c,1,20,1.0,true,1.0,10,10,r").as_bytes()).is_err());
        assert!(read_csv(table("T,a,offnac,c,1,5,NaN,true,1.0,10,10,r").as_bytes()).is_err());
        assert!(read_csv(b"task,method\nT,a\n").is_err());
        let rows = read_csv(table("T,a,offnac,c,1,5,1.0,true,1.0,10,10,r").as_bytes()).unwrap();
        assert_eq!(rows[0].steps_to_threshold, Some(5));
        // The crank course's rows have no budget in steps.
        let crank = read_csv(table("CrankCourse,a,offnac,c,1,,0.0,false,1.0,300000,,r").as_bytes())
            .unwrap();
        assert_eq!(crank[0].steps_or_budget(), 300_000.0);
    }
}
