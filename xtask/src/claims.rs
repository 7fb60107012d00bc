//! The claims table: for each of the paper's three comparisons (Table 1: off-NAC beats
//! on-NAC; Table 2: off-NAC_2's exploration beats off-NAC_0; Table 4: the hierarchical policy
//! beats the flat one; the catalogue's `Experiment::claim`), the paper's numbers, ours with
//! 95 % intervals, and a verdict, computed from the per-run table (`runs.csv`) that the
//! command writes from the run files of `reproduce` and reads back.
//!
//! Per method: the success rate with its Wilson interval, the first pass over the runs with
//! one, in episodes and in environment steps, with bootstrap intervals of its mean and
//! interquartile mean. Per claim: the probability of improvement P(X better than Y) of a
//! random run of X over a random run of Y on the per-run order "a successful run beats a
//! failed one; between two of the same verdict, the earlier first pass is better (no pass
//! counts as the episode budget)" (`scoring::RunResult::score`), with the rank-based score
//! interval (paired where the runs share their seeds), and the verdict in four words over
//! the family of the three claims with Holm's correction (`bench_tasks::experiments::verdict`):
//! better, worse, equivalent (inside the margin [0.40, 0.60]) or inconclusive. The claims
//! whose policy has leaves (Table 4) are reported under the second reading of success as well
//! (the test and |Theta| within the bound); the verdict is the first reading's.
//!
//! The run files are checked before they are read, as `report` checks them: the runs of
//! `reproduce` must be those of the plan the settings flags give (`experiments::check_runs`),
//! the held-out runs of `--tuned` those of the recorded choice, and each method's runs under
//! either directory of `--against` must share one settings value and one code revision.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use bench_tasks::experiments::scoring::{IntervalSummary, RunResult};
use bench_tasks::experiments::table::{self, RUNS_CSV, Reading, RunRow, StepsSummary};
use bench_tasks::experiments::verdict::{self, Comparison, Judgement, Verdict, VerdictRule};
use bench_tasks::experiments::{
    Experiment, Method, MethodSettings, PAPER_RUNS, PaperResult, PolicyForm, Profile,
};
use bench_tasks::statistics::{Bootstrap, Interval};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use crate::experiments::{self, Overrides, Scale};
use crate::store::{RunId, RunRecord, load_runs, record_path, write_atomic};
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
    /// has no data. The held-out runs must have the choice's settings, and (unless
    /// --any-revision) one code revision per method; the settings flags do not apply.
    #[arg(long)]
    tuned: bool,
    /// Instead of the paper's claims, compare each method's runs under DIR with the same
    /// method's runs under this directory of another `reproduce` (the same experiments under
    /// other settings, for example `--solver-iterations`): P(a run under DIR is better than
    /// one under AGAINST), written to DIR/agreement.json and DIR/agreement.md. The
    /// agreement reads the runs of `reproduce`, so `--tuned` is refused beside it. Each
    /// method's runs must share one settings value and (unless --any-revision) one code
    /// revision within each directory; the settings flags do not apply.
    #[arg(long, value_name = "AGAINST", conflicts_with = "tuned")]
    against: Option<PathBuf>,
    /// The settings the runs of `reproduce` under DIR were made with: every run file the
    /// claims read must be a run of the plan they give (the check of `report`).
    #[command(flatten)]
    settings: crate::SettingsArgs,
    /// Read runs computed by different code revisions (when the changes between them are
    /// known not to alter results).
    #[arg(long)]
    any_revision: bool,
}

/// Where the claims read their runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Source {
    /// `DIR/EXPERIMENT/METHOD/`, the runs of `reproduce`.
    Reproduction,
    /// The held-out runs of each method's tuned constants.
    Tuned,
}

/// What the run files read must be: for the runs of `reproduce`, those of the plan of
/// `profile` and `overrides`; for every source, of one code revision per method (per
/// experiment for `reproduce`) unless `any_revision`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Check {
    /// The profile the runs of `reproduce` started from.
    pub profile: Profile,
    /// The overrides they were made with.
    pub overrides: Overrides,
    /// Accept runs of several code revisions.
    pub any_revision: bool,
}

impl Default for Check {
    /// The command line's defaults: the tuned profile, no overrides, one revision.
    fn default() -> Check {
        Check {
            profile: Profile::Tuned,
            overrides: Overrides::default(),
            any_revision: false,
        }
    }
}

/// Writes `claims.json` and `claims.md` into the directory and prints the table.
pub fn run(args: &ClaimsArgs) -> Result<()> {
    if !args.dir.is_dir() {
        bail!("{} is not a directory of results", args.dir.display());
    }
    let check = Check {
        profile: args.settings.profile(),
        overrides: args.settings.overrides(),
        any_revision: args.any_revision,
    };
    let settings_given = check.profile != Profile::Tuned || check.overrides != Overrides::default();
    if settings_given && (args.tuned || args.against.is_some()) {
        bail!(
            "the settings flags (--profile and the overrides) describe the runs of `reproduce` under DIR; {} checks its runs without them",
            if args.tuned { "--tuned" } else { "--against" }
        );
    }
    if let Some(reference) = &args.against {
        if !reference.is_dir() {
            bail!("{} is not a directory of results", reference.display());
        }
        let table = agreement(reference, &args.dir, args.seed, args.any_revision)?;
        let text = agreement_markdown(&table, reference, &args.dir);
        return publish(&args.dir, "agreement", &table, &text);
    }
    let source = if args.tuned {
        Source::Tuned
    } else {
        Source::Reproduction
    };
    let table = claims(&args.dir, args.seed, source, &check)?;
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

/// One method's results with intervals, under one reading of success.
#[derive(Debug, Clone, Serialize)]
pub struct MethodResult {
    /// The method.
    pub method: Method,
    /// The paper's numbers.
    pub paper: PaperResult,
    /// Runs, successes and the first passes (in episodes), with their intervals.
    #[serde(flatten)]
    pub results: IntervalSummary,
    /// The environment steps to the first pass, with their intervals.
    pub steps_to_first_pass: StepsSummary,
    /// Runs whose leaf coefficients stayed within the |Theta| bound.
    pub bounded_runs: usize,
}

/// One claim's row.
#[derive(Debug, Clone, Serialize)]
pub struct ClaimRow {
    /// The claim in words.
    pub claim: &'static str,
    /// The experiment.
    pub experiment: Experiment,
    /// The reading of success the row uses.
    pub reading: Reading,
    /// X, the method the paper finds better.
    pub better: MethodResult,
    /// Y.
    pub worse: MethodResult,
    /// The score interval of P(X better than Y), its p-values and the verdict (`None`: no
    /// data).
    pub judgement: Option<Judgement>,
    /// The verdict.
    pub verdict: Verdict,
}

/// `claims.json`: the family of the paper's three claims under the one definition of
/// success, and the claims whose policy has leaves (Table 4) under the second reading.
#[derive(Debug, Clone, Serialize)]
pub struct ClaimsTable {
    /// The per-run table every number is computed from, beside this file.
    pub table: &'static str,
    /// The verdict rule.
    pub rule: VerdictRule,
    /// The family: one row per claim, under the test (the one definition of success).
    pub claims: Vec<ClaimRow>,
    /// The claims of a policy with leaves under the second reading (the test and |Theta|
    /// within the bound), each judged in the family with the others' first reading.
    pub second_reading: Vec<ClaimRow>,
}

/// The claims table from the run files under `dir`. Every run file read is checked first
/// (`check`; see the module's documentation); the per-run table is written to
/// `dir/runs.csv`, read back, and every number comes from the rows read
/// ([`claims_from_rows`]). Seeded: the same files give the same intervals.
pub fn claims(dir: &Path, seed: u64, source: Source, check: &Check) -> Result<ClaimsTable> {
    let mut rows = Vec::new();
    for experiment in Experiment::ALL {
        let claim = experiment.claim();
        let (x, y) = (claim.better, claim.worse);
        let runs = match source {
            Source::Reproduction => {
                let mut runs = load_runs(dir, experiment.name(), x.name())?;
                runs.extend(load_runs(dir, experiment.name(), y.name())?);
                check_reproduction(dir, experiment, &runs, check)?;
                runs
            }
            Source::Tuned => {
                let mut runs = tuned_runs(dir, experiment, x, check.any_revision)?;
                runs.extend(tuned_runs(dir, experiment, y, check.any_revision)?);
                runs
            }
        };
        rows.extend(runs.iter().map(RunRow::of));
    }
    let rows = crate::store::write_and_read_table(&dir.join(RUNS_CSV), &rows)?;
    claims_from_rows(&rows, seed)
}

/// The claims table from a per-run table's rows alone: for each of the catalogue's claims the
/// rows of X and of Y (by run index), their summaries, and the family's verdicts
/// (`verdict::judge`, the default rule). The bootstrap intervals of each experiment draw from
/// `seed` plus its place in the catalogue.
pub fn claims_from_rows(rows: &[RunRow], seed: u64) -> Result<ClaimsTable> {
    let rule = VerdictRule::default();
    let sides: Vec<(Experiment, Vec<&RunRow>, Vec<&RunRow>)> = Experiment::ALL
        .into_iter()
        .map(|experiment| {
            let claim = experiment.claim();
            let of = |m: Method| {
                let mut r: Vec<&RunRow> = rows
                    .iter()
                    .filter(|r| r.experiment == experiment && r.method == m)
                    .collect();
                r.sort_by_key(|r| r.run);
                r
            };
            (experiment, of(claim.better), of(claim.worse))
        })
        .collect();
    let first = family(&sides, &[Reading::Test; 3], seed, &rule)?;
    let mut second = Vec::new();
    for (k, (experiment, xs, ys)) in sides.iter().enumerate() {
        let claim = experiment.claim();
        let has_leaves = [claim.better, claim.worse]
            .iter()
            .any(|&m| MethodSettings::paper(m).policy != PolicyForm::Flat4);
        if has_leaves && !(xs.is_empty() || ys.is_empty()) {
            let mut readings = [Reading::Test; 3];
            readings[k] = Reading::Bounded;
            second.push(family(&sides, &readings, seed, &rule)?.swap_remove(k));
        }
    }
    Ok(ClaimsTable {
        table: RUNS_CSV,
        rule,
        claims: first,
        second_reading: second,
    })
}

/// The rows of a family of claims, claim k under `readings[k]`.
fn family(
    sides: &[(Experiment, Vec<&RunRow>, Vec<&RunRow>)],
    readings: &[Reading],
    seed: u64,
    rule: &VerdictRule,
) -> Result<Vec<ClaimRow>> {
    let scores: Vec<(Vec<f64>, Vec<f64>)> = sides
        .iter()
        .zip(readings)
        .map(|((_, xs, ys), &reading)| table::scores(xs, ys, reading))
        .collect();
    let comparisons: Vec<Option<Comparison>> = sides
        .iter()
        .zip(&scores)
        .map(|((_, xs, ys), (sx, sy))| {
            (!(xs.is_empty() || ys.is_empty())).then(|| Comparison {
                x: sx,
                y: sy,
                pairing: table::pairing(xs, ys),
            })
        })
        .collect();
    let judged = verdict::judge(&comparisons, rule)?;
    let bootstrap = Bootstrap::new(RESAMPLES, 0.95)?;
    sides
        .iter()
        .zip(readings)
        .zip(judged)
        .enumerate()
        .map(|(i, (((experiment, xs, ys), &reading), judgement))| {
            let claim = experiment.claim();
            let mut rng = ChaCha8Rng::seed_from_u64(seed.wrapping_add(i as u64));
            Ok(ClaimRow {
                claim: claim.statement,
                experiment: *experiment,
                reading,
                better: method_result(claim.better, xs, reading, &bootstrap, &mut rng)?,
                worse: method_result(claim.worse, ys, reading, &bootstrap, &mut rng)?,
                verdict: judgement.map_or(Verdict::NoData, |j| j.verdict),
                judgement,
            })
        })
        .collect()
}

/// Checks that `runs` of `experiment` under `dir` are runs of the plan of `check`'s settings
/// at the scale their files give (quick or not, episodes, runs, master seed), as `report`
/// does: [`experiments::check_runs`], which names every file that differs.
fn check_reproduction(
    dir: &Path,
    experiment: Experiment,
    runs: &[RunRecord],
    check: &Check,
) -> Result<()> {
    let Some(first) = runs.first() else {
        return Ok(());
    };
    let plan = experiments::plan(
        experiment,
        &Scale {
            quick: first.id.settings.quick,
            runs: runs.iter().map(|r| r.id.run + 1).max(),
            episodes: Some(first.id.settings.episodes),
            profile: check.profile,
            overrides: check.overrides,
        },
    )?;
    experiments::check_runs(dir, &plan, runs, first.id.master_seed, check.any_revision)
}

/// The held-out runs of `method`'s tuned choice under `dir/tune` (none without a choice),
/// checked to be runs of the choice's settings.
fn tuned_runs(
    dir: &Path,
    experiment: Experiment,
    method: Method,
    any_revision: bool,
) -> Result<Vec<RunRecord>> {
    let Some(choice) = recorded_choice(dir, method)? else {
        return Ok(Vec::new());
    };
    let tune = dir.join("tune");
    let runs = load_runs(&tune, &held_out_plan_name(experiment), &choice.name(method))?;
    let differing = uniform(&tune, &runs, Some(&choice.settings(method)), any_revision);
    if !differing.is_empty() {
        bail!(
            "{} held-out run files of {} in {} are not runs of the choice that {} records (\"the plan\": the choice's settings{}):\n{}\nRun `tune` again to recompute them{}",
            differing.len(),
            method.name(),
            tune.display(),
            tune.join(experiment.name()).join("tune.json").display(),
            if any_revision {
                ""
            } else {
                " and the first run's code revision"
            },
            differing.join("\n"),
            if any_revision {
                ""
            } else {
                ", or give --any-revision if only the code revision differs and the change is known not to alter results"
            }
        );
    }
    Ok(runs)
}

/// The files among one method's `runs` under `dir` whose settings are not `settings` (not
/// the first run's, when `None`) or, unless `any_revision`, whose code revision is not the
/// first run's: each with its differences, in words.
fn uniform(
    dir: &Path,
    runs: &[RunRecord],
    settings: Option<&MethodSettings>,
    any_revision: bool,
) -> Vec<String> {
    let Some(first) = runs.first() else {
        return Vec::new();
    };
    let mut wanted = first.id.settings.clone();
    if let Some(s) = settings {
        wanted.method = s.clone();
    }
    runs.iter()
        .filter_map(|r| {
            // The run's own seeds and place: only its settings and revision are compared.
            let expected = RunId {
                settings: wanted.clone(),
                revision: first.id.revision.clone(),
                ..r.id.clone()
            };
            let d = crate::resume::differences(r, &expected, any_revision);
            (!d.is_empty())
                .then(|| format!("{}: {}", record_path(dir, &r.id).display(), d.join("; ")))
        })
        .collect()
}

fn method_result(
    method: Method,
    rows: &[&RunRow],
    reading: Reading,
    bootstrap: &Bootstrap,
    rng: &mut ChaCha8Rng,
) -> Result<MethodResult> {
    let results: Vec<RunResult> = rows.iter().map(|r| r.result(reading)).collect();
    Ok(MethodResult {
        method,
        paper: method.entry().paper,
        results: IntervalSummary::of(&results, bootstrap, rng)?,
        steps_to_first_pass: StepsSummary::of(rows, bootstrap, rng)?,
        bounded_runs: rows.iter().filter(|r| r.bounded).count(),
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
    /// The score interval of P(a compared run is better than a reference run), its p-values
    /// and the verdict, in the family of every method compared.
    pub judgement: Judgement,
    /// What the verdict says, in words: "compared better", "reference better",
    /// "equivalent" or "inconclusive".
    pub verdict: &'static str,
}

/// The verdict of an agreement row in words.
fn difference(verdict: Verdict) -> &'static str {
    match verdict {
        Verdict::Better => "compared better",
        Verdict::Worse => "reference better",
        Verdict::Equivalent => "equivalent",
        Verdict::Inconclusive => "inconclusive",
        Verdict::NoData => "no data",
    }
}

/// The study label of the reference runs in an agreement's per-run table.
pub const REFERENCE: &str = "reference";
/// The study label of the compared runs.
pub const COMPARED: &str = "compared";

/// Every method with runs in both directories, the compared runs against the reference ones,
/// on the claims' per-run order, judged as one family. Each method's runs must share one
/// settings value and, unless `any_revision`, one code revision within each directory. The
/// per-run table of both (study `reference` or `compared`) is written to
/// `compared/agreement-runs.csv`, and the rows read back are what the table is computed from.
pub fn agreement(
    reference: &Path,
    compared: &Path,
    seed: u64,
    any_revision: bool,
) -> Result<Vec<Agreement>> {
    let mut rows = Vec::new();
    for method in Method::ALL {
        let experiment = method.experiment();
        let load = |dir: &Path| -> Result<Vec<RunRecord>> {
            let runs = load_runs(dir, experiment.name(), method.name())?;
            let differing = uniform(dir, &runs, None, any_revision);
            if !differing.is_empty() {
                bail!(
                    "{} run files of {} in {} differ from the method's first run there (\"the plan\": its settings{}); a comparison needs one settings value{} per method and directory:\n{}\nRemove the files of other settings{}",
                    differing.len(),
                    method.name(),
                    dir.join(experiment.name()).display(),
                    if any_revision {
                        ""
                    } else {
                        " and code revision"
                    },
                    if any_revision {
                        ""
                    } else {
                        " and one revision"
                    },
                    differing.join("\n"),
                    if any_revision {
                        ""
                    } else {
                        ", or give --any-revision if only the code revision differs and the change is known not to alter results"
                    }
                );
            }
            Ok(runs)
        };
        let refs = load(reference)?;
        let comps = load(compared)?;
        if refs.is_empty() || comps.is_empty() {
            continue;
        }
        let (er, ec) = (refs[0].id.settings.episodes, comps[0].id.settings.episodes);
        if er != ec {
            bail!(
                "{} of {}: {er} learning episodes under {} but {ec} under {}; compare runs of the same length",
                method.name(),
                experiment.name(),
                reference.display(),
                compared.display()
            );
        }
        let labelled = |runs: &[RunRecord], study: &str| {
            runs.iter()
                .map(|r| RunRow {
                    study: study.to_string(),
                    ..RunRow::of(r)
                })
                .collect::<Vec<_>>()
        };
        rows.extend(labelled(&refs, REFERENCE));
        rows.extend(labelled(&comps, COMPARED));
    }
    let rows = crate::store::write_and_read_table(&compared.join("agreement-runs.csv"), &rows)?;
    agreement_from_rows(&rows, seed)
}

/// The agreement table from a per-run table's rows alone (study `reference` or `compared`).
pub fn agreement_from_rows(rows: &[RunRow], seed: u64) -> Result<Vec<Agreement>> {
    let rule = VerdictRule::default();
    let sides: Vec<(Method, Vec<&RunRow>, Vec<&RunRow>)> = Method::ALL
        .into_iter()
        .map(|m| {
            let of = |study: &str| {
                let mut r: Vec<&RunRow> = rows
                    .iter()
                    .filter(|r| r.method == m && r.study == study)
                    .collect();
                r.sort_by_key(|r| r.run);
                r
            };
            (m, of(REFERENCE), of(COMPARED))
        })
        .filter(|(_, r, c)| !(r.is_empty() || c.is_empty()))
        .collect();
    let scores: Vec<(Vec<f64>, Vec<f64>)> = sides
        .iter()
        .map(|(_, r, c)| table::scores(c, r, Reading::Test))
        .collect();
    let comparisons: Vec<Option<Comparison>> = sides
        .iter()
        .zip(&scores)
        .map(|((_, r, c), (sc, sr))| {
            Some(Comparison {
                x: sc,
                y: sr,
                pairing: table::pairing(c, r),
            })
        })
        .collect();
    let judged = verdict::judge(&comparisons, &rule)?;
    let bootstrap = Bootstrap::new(RESAMPLES, 0.95)?;
    sides
        .iter()
        .zip(judged)
        .map(|((method, r, c), judgement)| {
            let i = Method::ALL.iter().position(|m| m == method).unwrap_or(0);
            let mut rng = ChaCha8Rng::seed_from_u64(seed.wrapping_add(i as u64));
            let judgement = judgement.context("every agreement row has runs on both sides")?;
            Ok(Agreement {
                experiment: method.experiment(),
                reference: method_result(*method, r, Reading::Test, &bootstrap, &mut rng)?,
                compared: method_result(*method, c, Reading::Test, &bootstrap, &mut rng)?,
                verdict: difference(judgement.verdict),
                judgement,
            })
        })
        .collect()
}

/// An interval as the tables print it: `estimate [low, high]` with `digits` decimals.
pub(crate) fn interval_text(i: &Option<Interval>, digits: usize) -> String {
    i.map_or("-".to_string(), |i| {
        format!(
            "{:.digits$} [{:.digits$}, {:.digits$}]",
            i.estimate, i.low, i.high
        )
    })
}

/// Steps in thousands, with the interval.
pub(crate) fn steps_text(i: &Option<Interval>) -> String {
    i.map_or("-".to_string(), |i| {
        format!(
            "{:.1}k [{:.1}k, {:.1}k]",
            i.estimate / 1e3,
            i.low / 1e3,
            i.high / 1e3
        )
    })
}

/// A method's cell: successes with Wilson's interval, the first pass in episodes and in
/// environment steps.
fn method_cell(m: &MethodResult) -> String {
    let rate = m.results.success_rate.map_or("-".to_string(), |r| {
        format!("[{:.2}, {:.2}]", r.low, r.high)
    });
    format!(
        "{}/{} {rate}; first pass {} episodes, {} steps",
        m.results.successes,
        m.results.runs,
        interval_text(&m.results.mean_first_pass, 1),
        steps_text(&m.steps_to_first_pass.mean),
    )
}

/// The p-value as the tables print it.
fn p_text(p: f64) -> String {
    if p < 1e-4 {
        "< 1e-4".to_string()
    } else {
        format!("{p:.4}")
    }
}

/// A verdict with what an inconclusive one needs.
fn verdict_text(j: &Option<Judgement>, verdict: Verdict) -> String {
    match j {
        Some(Judgement {
            runs_needed: Some(n),
            ..
        }) => format!(
            "{} (about {n} runs per method would decide)",
            verdict.name()
        ),
        _ => verdict.name().to_string(),
    }
}

/// The agreement table in Markdown.
pub fn agreement_markdown(rows: &[Agreement], reference: &Path, compared: &Path) -> String {
    let mut s = format!(
        "Reference: {}; compared: {}. Per-run table: `agreement-runs.csv`.\n\n| experiment | method | reference | compared | P(compared better), 95 % | simultaneous | Holm p (difference, equivalence) | verdict |\n| --- | --- | --- | --- | --- | --- | --- | --- |\n",
        reference.display(),
        compared.display()
    );
    for r in rows {
        let j = &r.judgement;
        s += &format!(
            "| {} | {} | {} | {} | {} | {} | {}, {} | {} |\n",
            r.experiment.name(),
            r.reference.method.name(),
            method_cell(&r.reference),
            method_cell(&r.compared),
            interval_text(&Some(j.interval), 2),
            interval_text(&Some(j.simultaneous), 2),
            p_text(j.p_difference_holm),
            p_text(j.p_equivalence_holm),
            verdict_text(&Some(*j), j.verdict),
        );
    }
    s += &rule_note(&VerdictRule::default(), rows.len());
    s
}

/// The note under a table of verdicts.
fn rule_note(rule: &VerdictRule, family: usize) -> String {
    format!(
        "\nSuccess rates with Wilson 95 % intervals; first passes over the runs with a pass, in learning episodes and in environment steps (up to and including the episode of the first pass), with stratified bootstrap 95 % intervals of the mean ({RESAMPLES} resamples). P(X better than Y) on the per-run order (success first, then the earlier first pass): the rank-based score interval (docs/interval.md), paired where the runs share their seeds, at 95 % and simultaneous at 1 - {} / {family}. Verdicts over the family of {family} with Holm's correction at {}: better or worse where P = 1/2 is rejected, equivalent where the margin [{}, {}] holds P, otherwise inconclusive.\n",
        rule.alpha, rule.alpha, rule.margin_low, rule.margin_high
    )
}

/// The claims table in Markdown.
pub fn markdown(table: &ClaimsTable) -> String {
    let method = |m: &MethodResult| {
        let paper = format!(
            "{}/{PAPER_RUNS}, {}",
            m.paper.successes.map_or("-".into(), |s| s.to_string()),
            m.paper
                .mean_first_pass
                .map_or("-".into(), |f| format!("{f:.1}"))
        );
        format!(
            "{}: paper {paper}; ours {}",
            m.method.name(),
            method_cell(m)
        )
    };
    let mut s = format!(
        "Per-run table: `{}`.\n\n| claim | success | X | Y | P(X better than Y), 95 % | simultaneous | Holm p (difference, equivalence) | verdict |\n| --- | --- | --- | --- | --- | --- | --- | --- |\n",
        table.table
    );
    for c in table.claims.iter().chain(&table.second_reading) {
        let (p, simultaneous, holm) = match &c.judgement {
            Some(j) => (
                interval_text(&Some(j.interval), 2),
                interval_text(&Some(j.simultaneous), 2),
                format!(
                    "{}, {}",
                    p_text(j.p_difference_holm),
                    p_text(j.p_equivalence_holm)
                ),
            ),
            None => ("-".into(), "-".into(), "-".into()),
        };
        s += &format!(
            "| {} | {} | {} | {} | {p} | {simultaneous} | {holm} | {} |\n",
            c.claim,
            c.reading.name(),
            method(&c.better),
            method(&c.worse),
            verdict_text(&c.judgement, c.verdict)
        );
    }
    let family = table
        .claims
        .iter()
        .filter(|c| c.judgement.is_some())
        .count();
    s += &rule_note(&table.rule, family);
    if !table.second_reading.is_empty() {
        s += "\nThe verdicts are those under the test (the paper's success, the one definition); a row under \"the test and |Theta| <= 1e3\" is the second reading, judged in the family with the other claims' first reading, and reported only.\n";
    }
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

    /// Rows of `method`: `successes` successful runs passing first in episodes `first`,
    /// `first + 1`, ..., then `failures` runs without a pass, 100 episodes of 1000 steps each;
    /// run i has seed i.
    fn rows(method: Method, successes: usize, failures: usize, first: usize) -> Vec<RunRow> {
        (0..successes + failures)
            .map(|i| {
                let pass = (i < successes).then_some(first + i);
                RunRow {
                    experiment: method.experiment(),
                    method,
                    variant: String::new(),
                    study: String::new(),
                    run: i,
                    seed: i as u64,
                    episodes: 100,
                    success: pass.is_some(),
                    first_pass: pass,
                    steps_to_first_pass: pass.map(|f| 1000 * (f as u64 + 1)),
                    learning_steps: 100_000,
                    test_steps: 5000,
                    max_abs_theta: 1.0,
                    bounded: true,
                    held_iterations: 0,
                    final_reward_per_step: Some(0.0),
                }
            })
            .collect()
    }

    fn labelled(mut rows: Vec<RunRow>, study: &str) -> Vec<RunRow> {
        for r in &mut rows {
            r.study = study.to_string();
        }
        rows
    }

    #[test]
    fn agreement_reads_the_interval_as_a_difference_between_the_settings() {
        let m = Method::OffNac;
        // The same runs under both settings: P = 1/2 exactly; 10 runs cannot tell.
        let same = rows(m, 8, 2, 10);
        let mut table = labelled(same.clone(), REFERENCE);
        table.extend(labelled(same, COMPARED));
        let row = &agreement_from_rows(&table, 3).unwrap()[0];
        assert_eq!(row.judgement.interval.estimate, 0.5);
        assert_eq!(row.verdict, "inconclusive");
        assert!(row.judgement.runs_needed.unwrap() > 10);
        // Compared runs all succeed early, reference runs all fail: compared better, and the
        // other way round reference better.
        let good = rows(m, 20, 0, 5);
        let bad = rows(m, 0, 20, 0);
        let mut table = labelled(bad.clone(), REFERENCE);
        table.extend(labelled(good.clone(), COMPARED));
        let row = &agreement_from_rows(&table, 3).unwrap()[0];
        assert_eq!(row.judgement.interval.estimate, 1.0);
        assert_eq!(row.verdict, "compared better");
        assert_eq!(
            (
                row.reference.results.successes,
                row.compared.results.successes
            ),
            (0, 20)
        );
        let mut table = labelled(good, REFERENCE);
        table.extend(labelled(bad, COMPARED));
        assert_eq!(
            agreement_from_rows(&table, 3).unwrap()[0].verdict,
            "reference better"
        );
    }

    #[test]
    fn verdicts_come_from_the_rows_in_four_words() {
        // Table 1: 20 early successes against 20 failures, better. Table 2: the same the other
        // way round, worse. Table 4: no flat runs, no data (and not in the family).
        let mut table = rows(Method::OffNac, 20, 0, 10);
        table.extend(rows(Method::OnNac, 0, 20, 0));
        table.extend(rows(Method::OffNac2, 0, 20, 0));
        table.extend(rows(Method::OffNac0, 20, 0, 10));
        table.extend(rows(Method::Hierarchical, 5, 5, 10));
        let claims = claims_from_rows(&table, 1).unwrap();
        let verdicts: Vec<Verdict> = claims.claims.iter().map(|c| c.verdict).collect();
        assert_eq!(
            verdicts,
            vec![Verdict::Better, Verdict::Worse, Verdict::NoData]
        );
        let j = claims.claims[0].judgement.unwrap();
        assert_eq!((j.interval.estimate, j.family), (1.0, 2));
        assert_eq!(j.pairing, bench_tasks::statistics::Pairing::Paired);
        let rate = claims.claims[0].better.results.success_rate.unwrap();
        assert_eq!(rate.estimate, 1.0);
        // Steps to the first pass: 1000 per episode up to and including the pass's, passes
        // in episodes 10..29: mean 20.5 thousand.
        let steps = claims.claims[0].better.steps_to_first_pass.mean.unwrap();
        assert_eq!(steps.estimate, 20_500.0);
        assert!(claims.second_reading.is_empty(), "Table 4 has no data");
        let text = markdown(&claims);
        assert!(text.contains("no data") && text.contains("20.5k"), "{text}");
    }

    #[test]
    fn table_4_is_read_twice_and_judged_on_the_test() {
        // Every tree run succeeds but half ran away; the flat runs succeed in 4 of 20, late,
        // all bounded. Under the test the tree is better; under the second reading P falls.
        let mut tree = rows(Method::Hierarchical, 20, 0, 10);
        for r in tree.iter_mut().step_by(2) {
            r.bounded = false;
            r.max_abs_theta = 3e6;
        }
        let mut table = tree;
        table.extend(rows(Method::Flat32, 4, 16, 50));
        let claims = claims_from_rows(&table, 1).unwrap();
        let test = &claims.claims[2];
        assert_eq!(
            (test.reading, test.verdict),
            (Reading::Test, Verdict::Better)
        );
        assert_eq!(claims.second_reading.len(), 1);
        let second = &claims.second_reading[0];
        assert_eq!(second.reading, Reading::Bounded);
        assert_eq!(second.better.results.successes, 10);
        assert_eq!(second.better.bounded_runs, 10);
        assert!(
            second.judgement.unwrap().interval.estimate < test.judgement.unwrap().interval.estimate
        );
    }

    /// A synthetic outcome of `episodes` episodes: a success with a pass at episode 1 for
    /// even runs, a failure without a pass for odd ones.
    fn outcome(run: usize, episodes: usize) -> bench_tasks::experiments::RunOutcome {
        let success = run.is_multiple_of(2);
        bench_tasks::experiments::RunOutcome {
            theta0: vec![0.0; 4],
            episodes: (0..episodes)
                .map(|i| nac::EpisodeRecord {
                    episode: i,
                    steps: 10,
                    started_fresh: i == 0,
                    terminal: false,
                    total_reward: 0.0,
                    collisions: 0,
                    successes: usize::from(success && i == 1),
                    sigma: 0.0,
                    behaviour_theta: vec![0.0; 4],
                    theta: vec![0.0; 4],
                    iterations: Vec::new(),
                    stored_trajectories: 1,
                    collect_time: std::time::Duration::ZERO,
                })
                .collect(),
            first_pass: success.then_some(1),
            evaluation: bench_tasks::learning::Evaluation {
                passes: if success { 2 } else { 0 },
                contact: !success,
                steps: 10,
            },
            success,
        }
    }

    /// Writes the run files of Table 1's plan at `overrides` (2 quick runs of 3 episodes,
    /// master seed 11) under `dir`, as `reproduce` would, computed by `revision`.
    fn reproduction(dir: &Path, overrides: Overrides, revision: &str) {
        let plan = experiments::plan(
            Experiment::Table1,
            &Scale {
                quick: true,
                runs: Some(2),
                episodes: Some(3),
                profile: Profile::Tuned,
                overrides,
            },
        )
        .unwrap();
        for m in &plan.methods {
            for run in 0..plan.runs {
                let id = experiments::expected(&plan, m, run, 11, revision).unwrap();
                let record = RunRecord::seal(id, outcome(run, plan.episodes)).unwrap();
                let timing = crate::store::Timing {
                    seconds: 1.0,
                    jobs: 1,
                };
                crate::store::save_run(dir, &record, &timing).unwrap();
            }
        }
    }

    fn alpha(a: f64) -> Overrides {
        Overrides {
            alpha: Some(a),
            ..Overrides::default()
        }
    }

    fn copy_run(from: &Path, to: &Path, method: &str, run: usize) {
        let file = format!("table1/{method}/run-{run:03}.json");
        std::fs::copy(from.join(&file), to.join(&file)).unwrap();
    }

    #[test]
    fn the_claims_refuse_runs_of_other_settings_than_the_flags_give() {
        let dir = tempfile::tempdir().unwrap();
        let (runs, ablation) = (dir.path().join("runs"), dir.path().join("ablation"));
        reproduction(&runs, Overrides::default(), "rev");
        reproduction(&ablation, alpha(0.7), "rev");
        let check = Check::default();
        let table = claims(&runs, 1, Source::Reproduction, &check).unwrap();
        // Off-NAC's even runs succeed and on-NAC's do too: the same runs, 1 of 2 each.
        assert_eq!(table.claims[0].better.results.successes, 1);
        assert_eq!(table.claims[0].verdict, Verdict::Inconclusive);
        assert_eq!(table.claims[1].verdict, Verdict::NoData);
        // The per-run table beside it holds the four runs, and the claims follow from it.
        let rows = table::read_csv(&std::fs::read(runs.join(RUNS_CSV)).unwrap()).unwrap();
        assert_eq!(rows.len(), 4);
        // A summary of the rows is the summary of the run records they came from.
        for method in [Method::OffNac, Method::OnNac] {
            let records = load_runs(&runs, "table1", method.name()).unwrap();
            let of: Vec<&RunRow> = rows.iter().filter(|r| r.method == method).collect();
            assert_eq!(
                table::summary(&of),
                bench_tasks::experiments::scoring::Summary::of(&records)
            );
            assert_eq!(table::summary(&of).mean_steps_to_first_pass, Some(20.0));
        }
        assert_eq!(
            serde_json::to_value(claims_from_rows(&rows, 1).unwrap()).unwrap(),
            serde_json::to_value(&table).unwrap()
        );
        // The ablation's runs are read under its own flags only.
        let e = claims(&ablation, 1, Source::Reproduction, &check).unwrap_err();
        assert!(
            format!("{e:#}").contains("are not runs of the plan the settings flags give"),
            "{e:#}"
        );
        let ablated = Check {
            overrides: alpha(0.7),
            ..check
        };
        claims(&ablation, 1, Source::Reproduction, &ablated).unwrap();
        // An `--alpha 0.7` run copied in among the default ones is refused, and named.
        copy_run(&ablation, &runs, "on-nac", 1);
        let e = format!(
            "{:#}",
            claims(&runs, 1, Source::Reproduction, &check).unwrap_err()
        );
        assert!(e.contains("1 run files in"), "{e}");
        assert!(e.contains("on-nac/run-001.json: settings."), "{e}");
        assert!(e.contains("0.7"), "{e}");
        assert!(!e.contains("off-nac/run-"), "{e}");
        // Runs of another revision are refused unless --any-revision.
        let other = dir.path().join("other");
        reproduction(&other, Overrides::default(), "rev2");
        copy_run(&other, &runs, "on-nac", 1);
        let e = format!(
            "{:#}",
            claims(&runs, 1, Source::Reproduction, &check).unwrap_err()
        );
        assert!(e.contains("code revision rev2 (now: rev)"), "{e}");
        let any = Check {
            any_revision: true,
            ..check
        };
        claims(&runs, 1, Source::Reproduction, &any).unwrap();
    }

    #[test]
    fn the_agreement_needs_one_setting_and_one_revision_per_method_and_directory() {
        let dir = tempfile::tempdir().unwrap();
        let (a, b) = (dir.path().join("a"), dir.path().join("b"));
        reproduction(&a, Overrides::default(), "rev");
        reproduction(&b, alpha(0.7), "rev");
        // Two directories of different settings are what the agreement compares.
        let rows = agreement(&a, &b, 1, false).unwrap();
        assert_eq!(rows.len(), 3);
        // A run of other settings among a directory's runs is refused.
        copy_run(&b, &a, "off-nac", 0);
        let e = format!("{:#}", agreement(&a, &b, 1, false).unwrap_err());
        assert!(
            e.contains("differ from the method's first run there"),
            "{e}"
        );
        assert!(e.contains("off-nac/run-001.json: settings."), "{e}");
        // So is one of another revision, unless --any-revision.
        let c = dir.path().join("c");
        reproduction(&c, alpha(0.7), "rev2");
        copy_run(&c, &b, "on-nac", 1);
        let e = format!("{:#}", agreement(&c, &b, 1, false).unwrap_err());
        assert!(e.contains("on-nac/run-001.json: code revision rev2"), "{e}");
        assert_eq!(agreement(&c, &b, 1, true).unwrap().len(), 3);
    }

    #[test]
    fn the_tuned_claims_read_only_the_held_out_runs_of_the_choice() {
        let dir = tempfile::tempdir().unwrap();
        let tune = dir.path().join("tune");
        let choice = crate::tune::Candidate {
            step: experiments::StepRule::Fisher,
            alpha: 0.3,
            delta: 0.01,
            damping: 0.01,
            cap: 0.0,
        };
        let record = serde_json::json!({"methods": [{"method": "off-nac", "choice": choice}]});
        let file = tune.join("table1/tune.json");
        std::fs::create_dir_all(file.parent().unwrap()).unwrap();
        std::fs::write(&file, serde_json::to_vec(&record).unwrap()).unwrap();
        let held_out = |run: usize, settings: MethodSettings| {
            let id = RunId {
                experiment: Experiment::Table1,
                method: Method::OffNac,
                variant: Some(choice.variant()),
                study: Some(held_out_plan_name(Experiment::Table1)),
                run,
                master_seed: 11,
                seed: Experiment::Table1.run_seed(11, run),
                settings: crate::store::RunSettings {
                    method: settings,
                    quick: false,
                    episodes: 3,
                },
                revision: "rev".into(),
            };
            let record = RunRecord::seal(id, outcome(run, 3)).unwrap();
            let timing = crate::store::Timing {
                seconds: 1.0,
                jobs: 1,
            };
            crate::store::save_run(&tune, &record, &timing).unwrap();
        };
        held_out(0, choice.settings(Method::OffNac));
        held_out(1, choice.settings(Method::OffNac));
        let table = claims(dir.path(), 1, Source::Tuned, &Check::default()).unwrap();
        assert_eq!(table.claims[0].better.results.runs, 2);
        // On-NAC has no choice: no data.
        assert_eq!(table.claims[0].verdict, Verdict::NoData);
        // A held-out run of another candidate's settings is refused.
        let other = crate::tune::Candidate {
            alpha: 1.0,
            ..choice
        };
        held_out(1, other.settings(Method::OffNac));
        let e = format!(
            "{:#}",
            claims(dir.path(), 1, Source::Tuned, &Check::default()).unwrap_err()
        );
        assert!(e.contains("are not runs of the choice"), "{e}");
        assert!(e.contains("run-001.json: settings."), "{e}");
    }

    /// The settings flags describe the runs of `reproduce`: beside `--tuned` or `--against`,
    /// which check their runs without them, they are refused.
    #[test]
    fn the_settings_flags_are_refused_where_they_do_not_apply() {
        use clap::Parser;
        #[derive(clap::Parser, Debug)]
        struct Cli {
            #[command(flatten)]
            claims: ClaimsArgs,
        }
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path().to_str().unwrap();
        for extra in [&["--tuned"][..], &["--against", d]] {
            let mut args = vec!["claims", d, "--alpha", "0.7"];
            args.extend_from_slice(extra);
            let cli = Cli::try_parse_from(args).unwrap();
            let e = run(&cli.claims).unwrap_err().to_string();
            assert!(e.contains("the settings flags"), "{e}");
        }
    }

    /// Every committed claims file with a per-run table beside it is what `claims` computes
    /// from that table alone (the command's default bootstrap seed, 2026).
    #[test]
    fn the_committed_claims_follow_from_their_per_run_tables() {
        let results = Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/figures/results");
        let mut checked = 0;
        // The results' directories and theirs (the archive's ablations sit one level down).
        let subdirectories = |dir: &Path| -> Vec<std::path::PathBuf> {
            std::fs::read_dir(dir)
                .unwrap()
                .map(|e| e.unwrap().path())
                .filter(|p| p.is_dir())
                .collect()
        };
        let dirs: Vec<_> = subdirectories(&results)
            .into_iter()
            .flat_map(|d| std::iter::once(d.clone()).chain(subdirectories(&d)))
            .collect();
        for dir in dirs {
            let (claims_file, table_file) = (dir.join("claims.json"), dir.join(RUNS_CSV));
            if !(claims_file.is_file() && table_file.is_file()) {
                continue;
            }
            let rows = table::read_csv(&std::fs::read(&table_file).unwrap()).unwrap();
            let committed: serde_json::Value =
                serde_json::from_slice(&std::fs::read(&claims_file).unwrap()).unwrap();
            let recomputed = serde_json::to_value(claims_from_rows(&rows, 2026).unwrap()).unwrap();
            assert_eq!(recomputed, committed, "{}", claims_file.display());
            checked += 1;
        }
        // sealed, the archive's five claims directories and its three ablations.
        assert!(
            checked >= 9,
            "{checked} committed claims files with their per-run tables, expected at least 9"
        );
    }
}
