//! The claims table: for each of the paper's three comparisons (Table 1: off-NAC beats
//! on-NAC; Table 2: off-NAC_2's exploration beats off-NAC_0; Table 4: the hierarchical policy
//! beats the flat one), the paper's numbers, ours with 95 % intervals, and a verdict, computed
//! from the run files of `reproduce`.
//!
//! Per method: the success rate with its Wilson interval, the episode of the first pass over
//! the runs with one, with bootstrap intervals of its mean and interquartile mean. Per claim:
//! the probability of improvement P(X better than Y) of a random run of X over a random run
//! of Y, with its bootstrap interval, on the per-run order "a successful run beats a failed
//! one; between two of the same verdict, the earlier first pass is better (no pass counts as
//! the episode budget)". The verdict reads that interval: above 1/2 the paper's ordering is
//! reproduced, below 1/2 it is reversed, and an interval containing 1/2 does not reproduce it.

use std::path::{Path, PathBuf};

use anyhow::{Result, bail};
use bench_tasks::experiments::{Experiment, Method, PAPER_RUNS, PaperResult};
use bench_tasks::statistics::{
    Bootstrap, Interval, interquartile_mean, mean, probability_of_improvement, wilson,
};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use crate::store::{RunRecord, load_runs, write_atomic};
use crate::tune::{held_out_plan_name, recorded_choice};

/// Bootstrap resamples of every interval.
pub const RESAMPLES: usize = 5000;

/// Arguments of `cargo xtask claims`.
#[derive(clap::Args, Clone, Debug)]
pub struct ClaimsArgs {
    /// The output directory of earlier `reproduce` calls.
    dir: PathBuf,
    /// Seed of the bootstrap.
    #[arg(long, default_value_t = 2026)]
    seed: u64,
    /// Read each method's held-out runs of `cargo xtask tune` (DIR/tune/EXPERIMENT/tune.json
    /// names the choice) instead of the runs of `reproduce`; an experiment without a tuning
    /// has no data.
    #[arg(long)]
    tuned: bool,
    /// Instead of the paper's claims, compare each method's runs under DIR with the same
    /// method's runs under this directory of another `reproduce` (the same experiments under
    /// other settings, for example `--solver-iterations`): P(a run under DIR is better than
    /// one under AGAINST), written to DIR/agreement.json and DIR/agreement.md. The
    /// agreement reads the runs of `reproduce`, so `--tuned` is refused beside it.
    #[arg(long, value_name = "AGAINST", conflicts_with = "tuned")]
    against: Option<PathBuf>,
}

/// Where the claims read their runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Source {
    /// `DIR/EXPERIMENT/METHOD/`, the runs of `reproduce`.
    Reproduction,
    /// The held-out runs of each method's tuned constants.
    Tuned,
}

/// Writes `claims.json` and `claims.md` into the directory and prints the table.
pub fn run(args: &ClaimsArgs) -> Result<()> {
    if !args.dir.is_dir() {
        bail!("{} is not a directory of results", args.dir.display());
    }
    if let Some(reference) = &args.against {
        if !reference.is_dir() {
            bail!("{} is not a directory of results", reference.display());
        }
        let table = agreement(reference, &args.dir, args.seed)?;
        let text = agreement_markdown(&table, reference, &args.dir);
        return publish(&args.dir, "agreement", &table, &text);
    }
    let source = if args.tuned {
        Source::Tuned
    } else {
        Source::Reproduction
    };
    let table = claims(&args.dir, args.seed, source)?;
    let text = markdown(&table);
    publish(&args.dir, "claims", &table, &text)
}

/// Writes `table` as DIR/NAME.json and `text` as DIR/NAME.md, and prints the text.
fn publish<T: Serialize>(dir: &Path, name: &str, table: &T, text: &str) -> Result<()> {
    write_atomic(
        &dir.join(format!("{name}.json")),
        &serde_json::to_vec_pretty(table)?,
    )?;
    write_atomic(&dir.join(format!("{name}.md")), text.as_bytes())?;
    println!("{text}");
    Ok(())
}

/// One run, as the claims see it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RunResult {
    /// Whether the final test succeeded.
    pub success: bool,
    /// The first learning episode with a pass.
    pub first_pass: Option<usize>,
}

impl RunResult {
    /// The per-run score, larger is better: success dominates, then an early first pass.
    pub fn score(&self, episodes: usize) -> f64 {
        let success = if self.success { episodes + 1 } else { 0 };
        let earliness = episodes - self.first_pass.unwrap_or(episodes).min(episodes);
        (success + earliness) as f64
    }
}

/// One method's results with intervals.
#[derive(Debug, Clone, Serialize)]
pub struct MethodResult {
    /// The method.
    pub method: Method,
    /// The paper's numbers.
    pub paper: PaperResult,
    /// Finished runs.
    pub runs: usize,
    /// Successful runs.
    pub successes: usize,
    /// Wilson 95 % interval of the success rate.
    pub success_rate: Option<Interval>,
    /// Runs with a pass during learning.
    pub runs_with_a_pass: usize,
    /// The mean first-pass episode (runs with a pass) with its bootstrap 95 % interval.
    pub mean_first_pass: Option<Interval>,
    /// The interquartile mean of the same, with its bootstrap 95 % interval.
    pub iqm_first_pass: Option<Interval>,
}

/// What the intervals say about a claim "X is better than Y".
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Verdict {
    /// P(X better than Y) is above 1/2 with 95 % confidence.
    Reproduced,
    /// The interval contains 1/2.
    NotReproduced,
    /// P(X better than Y) is below 1/2 with 95 % confidence.
    Reversed,
    /// A method has no runs.
    NoData,
}

impl Verdict {
    /// The verdict of the interval of P(X better than Y).
    pub fn of(interval: &Interval) -> Verdict {
        if interval.low > 0.5 {
            Verdict::Reproduced
        } else if interval.high < 0.5 {
            Verdict::Reversed
        } else {
            Verdict::NotReproduced
        }
    }

    /// In words.
    pub fn name(self) -> &'static str {
        match self {
            Verdict::Reproduced => "reproduced",
            Verdict::NotReproduced => "not reproduced",
            Verdict::Reversed => "reversed",
            Verdict::NoData => "no data",
        }
    }
}

/// One claim.
#[derive(Debug, Clone, Serialize)]
pub struct Claim {
    /// The claim in words.
    pub claim: &'static str,
    /// The experiment.
    pub experiment: Experiment,
    /// X, the method the paper finds better.
    pub better: MethodResult,
    /// Y.
    pub worse: MethodResult,
    /// P(X better than Y) with its bootstrap 95 % interval.
    pub probability_of_improvement: Option<Interval>,
    /// The verdict.
    pub verdict: Verdict,
}

/// The three comparisons: (claim, X, Y).
pub const CLAIMS: [(&str, Method, Method); 3] = [
    (
        "off-NAC learns more reliably and faster than on-NAC (Table 1)",
        Method::OffNac,
        Method::OnNac,
    ),
    (
        "exploration (off-NAC_2) helps off-NAC from a poor start (Table 2)",
        Method::OffNac2,
        Method::OffNac0,
    ),
    (
        "the hierarchical policy learns where the flat 32-parameter one does not (Table 4)",
        Method::Hierarchical,
        Method::Flat32,
    ),
];

/// The claims' view of `runs`, with the learning episodes of the longest record.
fn results_of(runs: &[RunRecord]) -> (Vec<RunResult>, usize) {
    let episodes = runs
        .iter()
        .map(|r| r.outcome.episodes.len())
        .max()
        .unwrap_or(0);
    let results = runs
        .iter()
        .map(|r| RunResult {
            success: r.outcome.success,
            first_pass: r.outcome.first_pass,
        })
        .collect();
    (results, episodes)
}

/// The claims table from the run files under `dir`; `episodes` per experiment is read from
/// the runs (the length of their records). Seeded: the same files give the same intervals.
pub fn claims(dir: &Path, seed: u64, source: Source) -> Result<Vec<Claim>> {
    let mut out = Vec::new();
    for (i, (claim, x, y)) in CLAIMS.into_iter().enumerate() {
        let experiment = x.experiment();
        let load = |m: Method| -> Result<(Vec<RunResult>, usize)> {
            let runs = match source {
                Source::Reproduction => load_runs(dir, experiment.name(), m.name())?,
                Source::Tuned => match recorded_choice(dir, m)? {
                    Some(choice) => load_runs(
                        &dir.join("tune"),
                        &held_out_plan_name(experiment),
                        &choice.name(m),
                    )?,
                    None => Vec::new(),
                },
            };
            Ok(results_of(&runs))
        };
        let (xs, ex) = load(x)?;
        let (ys, ey) = load(y)?;
        let mut rng = ChaCha8Rng::seed_from_u64(seed.wrapping_add(i as u64));
        out.push(compare(
            claim,
            experiment,
            (x, &xs),
            (y, &ys),
            ex.max(ey),
            &mut rng,
        )?);
    }
    Ok(out)
}

/// One claim from the runs of X and Y, `episodes` learning episodes each.
pub fn compare(
    claim: &'static str,
    experiment: Experiment,
    (x, xs): (Method, &[RunResult]),
    (y, ys): (Method, &[RunResult]),
    episodes: usize,
    rng: &mut ChaCha8Rng,
) -> Result<Claim> {
    let bootstrap = Bootstrap::new(RESAMPLES, 0.95)?;
    let better = method_result(x, xs, &bootstrap, rng)?;
    let worse = method_result(y, ys, &bootstrap, rng)?;
    let (probability, verdict) = if xs.is_empty() || ys.is_empty() {
        (None, Verdict::NoData)
    } else {
        let sx: Vec<f64> = xs.iter().map(|r| r.score(episodes)).collect();
        let sy: Vec<f64> = ys.iter().map(|r| r.score(episodes)).collect();
        let interval = bootstrap.probability_of_improvement(&[&sx], &[&sy], rng)?;
        debug_assert_eq!(
            interval.estimate,
            probability_of_improvement(&[&sx], &[&sy])?
        );
        (Some(interval), Verdict::of(&interval))
    };
    Ok(Claim {
        claim,
        experiment,
        better,
        worse,
        probability_of_improvement: probability,
        verdict,
    })
}

fn method_result(
    method: Method,
    runs: &[RunResult],
    bootstrap: &Bootstrap,
    rng: &mut ChaCha8Rng,
) -> Result<MethodResult> {
    let paper = method
        .experiment()
        .entries()
        .iter()
        .find(|e| e.method == method)
        .map(|e| e.paper)
        .unwrap_or(PaperResult {
            successes: None,
            mean_first_pass: None,
        });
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
    Ok(MethodResult {
        method,
        paper,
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

/// One method's runs under two settings: the reference directory's against the compared
/// one's.
#[derive(Debug, Clone, Serialize)]
pub struct Agreement {
    /// The experiment.
    pub experiment: Experiment,
    /// The method's results under the reference settings.
    pub reference: MethodResult,
    /// The method's results under the compared settings.
    pub compared: MethodResult,
    /// P(a compared run is better than a reference run) with its bootstrap 95 % interval.
    pub probability_of_improvement: Option<Interval>,
    /// What the interval says, in words: "compared better", "reference better" or "no
    /// difference found".
    pub verdict: &'static str,
}

/// The verdict of an agreement row in words.
fn difference(verdict: Verdict) -> &'static str {
    match verdict {
        Verdict::Reproduced => "compared better",
        Verdict::Reversed => "reference better",
        Verdict::NotReproduced => "no difference found",
        Verdict::NoData => "no data",
    }
}

/// Every method with runs in both directories, the compared runs against the reference ones,
/// on the claims' per-run order. Seeded: the same files give the same intervals.
pub fn agreement(reference: &Path, compared: &Path, seed: u64) -> Result<Vec<Agreement>> {
    let mut out = Vec::new();
    for (i, method) in Method::ALL.into_iter().enumerate() {
        let experiment = method.experiment();
        let load = |dir: &Path| -> Result<(Vec<RunResult>, usize)> {
            Ok(results_of(&load_runs(
                dir,
                experiment.name(),
                method.name(),
            )?))
        };
        let (refs, er) = load(reference)?;
        let (comps, ec) = load(compared)?;
        if refs.is_empty() || comps.is_empty() {
            continue;
        }
        if er != ec {
            bail!(
                "{} of {}: {er} learning episodes under {} but {ec} under {}; compare runs of the same length",
                method.name(),
                experiment.name(),
                reference.display(),
                compared.display()
            );
        }
        let mut rng = ChaCha8Rng::seed_from_u64(seed.wrapping_add(i as u64));
        out.push(agree(experiment, method, &refs, &comps, er, &mut rng)?);
    }
    Ok(out)
}

/// One agreement row from the runs of one method under the reference and the compared
/// settings, `episodes` learning episodes each.
pub fn agree(
    experiment: Experiment,
    method: Method,
    reference: &[RunResult],
    compared: &[RunResult],
    episodes: usize,
    rng: &mut ChaCha8Rng,
) -> Result<Agreement> {
    let c = compare(
        "compared against reference",
        experiment,
        (method, compared),
        (method, reference),
        episodes,
        rng,
    )?;
    Ok(Agreement {
        experiment,
        reference: c.worse,
        compared: c.better,
        probability_of_improvement: c.probability_of_improvement,
        verdict: difference(c.verdict),
    })
}

fn interval_text(i: &Option<Interval>, digits: usize) -> String {
    i.map_or("-".to_string(), |i| {
        format!(
            "{:.digits$} [{:.digits$}, {:.digits$}]",
            i.estimate, i.low, i.high
        )
    })
}

/// The agreement table in Markdown.
pub fn agreement_markdown(rows: &[Agreement], reference: &Path, compared: &Path) -> String {
    let method = |m: &MethodResult| {
        format!(
            "{}/{}, first pass {}",
            m.successes,
            m.runs,
            interval_text(&m.mean_first_pass, 1)
        )
    };
    let mut s = format!(
        "Reference: {}; compared: {}.\n\n| experiment | method | reference | compared | P(compared better) | verdict |\n| --- | --- | --- | --- | --- | --- |\n",
        reference.display(),
        compared.display()
    );
    for r in rows {
        s += &format!(
            "| {} | {} | {} | {} | {} | {} |\n",
            r.experiment.name(),
            r.reference.method.name(),
            method(&r.reference),
            method(&r.compared),
            interval_text(&r.probability_of_improvement, 2),
            r.verdict
        );
    }
    s += &format!(
        "\nSuccesses of the final test; mean first-pass episode over the runs with a pass, with its stratified bootstrap 95 % interval ({RESAMPLES} resamples); P(compared better) on the claims' per-run order (success first, then the earlier first pass) with its bootstrap interval.\n"
    );
    s
}

/// The claims table in Markdown.
pub fn markdown(claims: &[Claim]) -> String {
    let method = |m: &MethodResult| {
        let paper = format!(
            "{}/{PAPER_RUNS}, {}",
            m.paper.successes.map_or("-".into(), |s| s.to_string()),
            m.paper
                .mean_first_pass
                .map_or("-".into(), |f| format!("{f:.1}"))
        );
        let rate = m.success_rate.map_or("-".to_string(), |r| {
            format!("[{:.2}, {:.2}]", r.low, r.high)
        });
        format!(
            "{}: paper {paper}; ours {}/{} {rate}, first pass mean {} IQM {}",
            m.method.name(),
            m.successes,
            m.runs,
            interval_text(&m.mean_first_pass, 1),
            interval_text(&m.iqm_first_pass, 1)
        )
    };
    let mut s = String::from(
        "| claim | X | Y | P(X better than Y) | verdict |\n| --- | --- | --- | --- | --- |\n",
    );
    for c in claims {
        s += &format!(
            "| {} | {} | {} | {} | {} |\n",
            c.claim,
            method(&c.better),
            method(&c.worse),
            interval_text(&c.probability_of_improvement, 2),
            c.verdict.name()
        );
    }
    s += &format!(
        "\nSuccess rates with Wilson 95 % intervals; first-pass episodes over the runs with a pass, with stratified bootstrap 95 % intervals ({RESAMPLES} resamples) of the mean and the interquartile mean; P(X better than Y) on the per-run order (success first, then the earlier first pass) with its bootstrap interval.\n"
    );
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The agreement reads the runs of `reproduce` only: `--tuned` beside `--against` is an
    /// error of the command line, not silently ignored.
    #[test]
    fn against_refuses_tuned() {
        use clap::Parser;
        #[derive(clap::Parser, Debug)]
        struct Cli {
            #[command(flatten)]
            claims: ClaimsArgs,
        }
        let parse = |args: &[&str]| Cli::try_parse_from(args.iter().copied());
        let error = parse(&["claims", "new", "--against", "old", "--tuned"]).unwrap_err();
        assert_eq!(error.kind(), clap::error::ErrorKind::ArgumentConflict);
        assert!(parse(&["claims", "new", "--against", "old"]).is_ok());
        assert!(parse(&["claims", "new", "--tuned"]).is_ok());
    }

    fn runs(successes: usize, failures: usize, first: usize) -> Vec<RunResult> {
        (0..successes)
            .map(|i| RunResult {
                success: true,
                first_pass: Some(first + i),
            })
            .chain((0..failures).map(|_| RunResult {
                success: false,
                first_pass: None,
            }))
            .collect()
    }

    #[test]
    fn agreement_reads_the_interval_as_a_difference_between_the_settings() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let (e, m) = (Experiment::Table1, Method::OffNac);
        // The same runs under both settings: P = 1/2 exactly, no difference.
        let same = runs(8, 2, 10);
        let row = agree(e, m, &same, &same, 100, &mut rng).unwrap();
        assert_eq!(row.probability_of_improvement.unwrap().estimate, 0.5);
        assert_eq!(row.verdict, "no difference found");
        // Compared runs all succeed early, reference runs all fail: compared better, and the
        // other way round reference better.
        let good = runs(20, 0, 5);
        let bad = runs(0, 20, 0);
        let row = agree(e, m, &bad, &good, 100, &mut rng).unwrap();
        assert_eq!(row.probability_of_improvement.unwrap().estimate, 1.0);
        assert_eq!(row.verdict, "compared better");
        assert_eq!((row.reference.successes, row.compared.successes), (0, 20));
        let row = agree(e, m, &good, &bad, 100, &mut rng).unwrap();
        assert_eq!(row.verdict, "reference better");
    }

    #[test]
    fn success_dominates_the_score_then_the_first_pass() {
        let early_fail = RunResult {
            success: false,
            first_pass: Some(1),
        };
        let late_success = RunResult {
            success: true,
            first_pass: Some(99),
        };
        let never = RunResult {
            success: false,
            first_pass: None,
        };
        assert!(late_success.score(100) > early_fail.score(100));
        assert!(early_fail.score(100) > never.score(100));
        assert_eq!(never.score(100), 0.0);
    }

    #[test]
    fn verdicts_follow_the_interval_of_the_probability_of_improvement() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        // 20 successes with early passes against 20 failures: P = 1, reproduced.
        let c = compare(
            "x",
            Experiment::Table1,
            (Method::OffNac, &runs(20, 0, 10)),
            (Method::OnNac, &runs(0, 20, 0)),
            100,
            &mut rng,
        )
        .unwrap();
        assert_eq!(c.verdict, Verdict::Reproduced);
        assert_eq!(c.probability_of_improvement.unwrap().estimate, 1.0);
        let rate = c.better.success_rate.unwrap();
        assert_eq!(rate.estimate, 1.0);
        // The same the other way round: reversed.
        let c = compare(
            "x",
            Experiment::Table1,
            (Method::OffNac, &runs(0, 20, 0)),
            (Method::OnNac, &runs(20, 0, 10)),
            100,
            &mut rng,
        )
        .unwrap();
        assert_eq!(c.verdict, Verdict::Reversed);
        // Identical samples: P = 1/2, and the interval contains it.
        let same = runs(5, 5, 10);
        let c = compare(
            "x",
            Experiment::Table1,
            (Method::OffNac, &same),
            (Method::OnNac, &same),
            100,
            &mut rng,
        )
        .unwrap();
        assert_eq!(c.verdict, Verdict::NotReproduced);
        assert_eq!(c.probability_of_improvement.unwrap().estimate, 0.5);
        // No runs of one method.
        let c = compare(
            "x",
            Experiment::Table1,
            (Method::OffNac, &same),
            (Method::OnNac, &[]),
            100,
            &mut rng,
        )
        .unwrap();
        assert_eq!(c.verdict, Verdict::NoData);
        assert!(markdown(&[c]).contains("no data"));
    }
}
