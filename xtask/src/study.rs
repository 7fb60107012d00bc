//! `cargo xtask study`: the two studies of `docs/protocol.md` beyond the paper's tables.
//!
//! - **reuse**: off-NAC with store size K in {1, 2, 5, 10, 20, 50} on Table 1's task (the flat
//!   policy) and Table 4's (the tree), the iterations per episode M in {1, 2, 5} at each task's
//!   own K, and on Table 1 on-NAC with beta = 0 under off-NAC's constants (the check of
//!   K = 1). Every cell has the `tuned` profile's constants of the task's method and differs
//!   from it in K, K0 or M only; the first pass is counted in environment steps. Verdicts: the
//!   family of P(K = 10 better than K = 1) on both tasks, Holm-corrected, in four words; the
//!   best K per task (descriptive); K = 1 against on-NAC with beta = 0 on its own.
//! - **mechanism**: the flat 32-parameter policy of Table 4 with the plain step at alpha in
//!   {1e3, ..., 1e6} (the dose-response of its step), and diagnosed runs of the flat policy
//!   and the tree at the `tuned` profile (`run_diagnosed`): the split-half agreement of eta
//!   per episode, and the KL and changed greedy actions of each episode's update against
//!   the tree's |Theta| (saturation).
//!
//! Runs are the ordinary run files under `OUT/reuse-table1/`, `OUT/reuse-table4/` and
//! `OUT/mechanism-flat/`, resumable and shardable like `reproduce`'s; each directory gets its
//! per-run table `runs.csv` (the diagnosed runs also `episodes.csv`, one row per episode,
//! with their diagnostics in `run-III.diagnostics.json` beside each run file), and
//! `OUT/reuse/verdicts.{json,md}` (or `OUT/mechanism/summary.md`) is computed from the rows
//! read back from those tables.

use anyhow::{Context, Result};
use bench_tasks::experiments::table::{self, RUNS_CSV, Reading, RunRow, StepsSummary};
use bench_tasks::experiments::verdict::{self, Comparison, Judgement, VerdictRule};
use bench_tasks::experiments::{
    Experiment, FigureRun, LearnerSettings, MECHANISM_SEED_STREAM, Method, MethodSettings,
    PaperResult, Profile, REUSE_SEED_STREAM, Scale as RunsAndEpisodes, record,
};
use bench_tasks::statistics::{Bootstrap, Interval, probability_of_improvement_interval, wilson};
use nac::StepSize;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

use bench_tasks::experiments::{EpisodeDiagnostic, run_diagnosed};

use crate::RunContext;
use crate::claims::{interval_text, steps_text};
use crate::experiments::{ExperimentPlan, MethodPlan, Scale, custom_plan};
use crate::store::{RunId, RunRecord, load_runs, write_and_read_table, write_atomic};

/// The store sizes K of the reuse study.
pub const STORE_SIZES: [usize; 6] = [1, 2, 5, 10, 20, 50];
/// The iterations per episode M of the reuse study.
pub const ITERATIONS: [usize; 3] = [1, 2, 5];
/// The flat policy's plain-step alphas of the mechanism study.
pub const FLAT_ALPHAS: [f64; 7] = [1e3, 3e3, 1e4, 3e4, 1e5, 3e5, 1e6];

/// Which study.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Which {
    /// Store size K and iterations M (Tables 1 and 4).
    Reuse,
    /// The flat policy's step on Table 4's task.
    Mechanism,
}

/// A reuse cell's variant label.
fn cell(k: usize, m: usize) -> String {
    format!("k{k}_m{m}")
}

/// `settings` (an off-NAC learner) with store size `k` and `m` iterations per episode; K0
/// becomes min(K0, K), and a release schedule's means move by the difference so that its
/// layers are released in the same episodes.
fn with_reuse(mut settings: MethodSettings, k: usize, m: usize) -> Result<MethodSettings> {
    let LearnerSettings::OffNac(c) = &mut settings.learner else {
        anyhow::bail!("the reuse study varies off-NAC's store, not on-NAC's");
    };
    let k0 = c.initial_trajectories.min(k);
    let shift = (c.initial_trajectories - k0) as f64;
    c.capacity = k;
    c.iterations = m;
    c.initial_trajectories = k0;
    if let Some((mu, _)) = &mut settings.release {
        for mu_n in mu.iter_mut() {
            *mu_n += shift;
        }
    }
    Ok(settings)
}

/// The store size and iterations of an off-NAC method's settings.
fn store_of(settings: &MethodSettings) -> Option<(usize, usize)> {
    match &settings.learner {
        LearnerSettings::OffNac(c) => Some((c.capacity, c.iterations)),
        LearnerSettings::OnNac(_) => None,
    }
}

/// A cell of a study: `settings` under the variant label `variant` (`None`: the method's own
/// directory), without paper numbers.
fn cell_plan(variant: Option<String>, label: String, settings: MethodSettings) -> MethodPlan {
    MethodPlan {
        name: record::method_dir(settings.method, variant.as_deref()),
        variant,
        label,
        settings,
        paper: PaperResult {
            successes: None,
            mean_first_pass: None,
        },
        figure_run: FigureRun::Typical,
    }
}

/// A study of `experiment`'s task into directory `name` on seed stream `stream`: `runs` runs
/// per cell of the experiment's full episode count, or in the quick form 2 runs of its quick
/// count.
fn study_plan(
    name: &'static str,
    experiment: Experiment,
    title: &'static str,
    stream: u64,
    methods: Vec<MethodPlan>,
    scale: &Scale,
    runs: usize,
) -> Result<ExperimentPlan> {
    custom_plan(
        name,
        experiment,
        title,
        stream,
        methods,
        scale,
        RunsAndEpisodes {
            runs,
            episodes: experiment.full_scale().episodes,
        },
        RunsAndEpisodes {
            runs: 2,
            episodes: experiment.quick_scale().episodes,
        },
    )
}

/// The plan of the reuse study on `experiment` (Table 1 or Table 4).
pub fn reuse_plan(experiment: Experiment, scale: &Scale) -> Result<ExperimentPlan> {
    let (method, name) = match experiment {
        Experiment::Table1 => (Method::OffNac, "reuse-table1"),
        Experiment::Table4 => (Method::Hierarchical, "reuse-table4"),
        Experiment::Table2 => anyhow::bail!("the reuse study runs on Tables 1 and 4"),
    };
    let base = MethodSettings::with_profile(method, Profile::Tuned);
    let (own_k, own_m) = store_of(&base).context("off-NAC's settings")?;
    let mut cells: Vec<(usize, usize)> = STORE_SIZES.iter().map(|&k| (k, own_m)).collect();
    cells.extend(
        ITERATIONS
            .iter()
            .filter(|&&m| m != own_m)
            .map(|&m| (own_k, m)),
    );
    let mut methods = Vec::new();
    for (k, m) in cells {
        methods.push(cell_plan(
            Some(cell(k, m)),
            format!("K = {k}, M = {m}"),
            with_reuse(base.clone(), k, m)?,
        ));
    }
    if experiment == Experiment::Table1 {
        // On-NAC with beta = 0 under off-NAC's constants: only the algorithm differs.
        let mut on = MethodSettings::with_profile(Method::OnNacUnbiased, Profile::Tuned);
        if let (LearnerSettings::OnNac(c), LearnerSettings::OffNac(off)) =
            (&mut on.learner, &base.learner)
        {
            c.constants = off.constants.clone();
        }
        methods.push(cell_plan(
            Some("off-nac-constants".to_string()),
            "on-NAC, beta = 0, off-NAC's constants".into(),
            on,
        ));
    }
    study_plan(
        name,
        experiment,
        "off-NAC's store size K and iterations M",
        REUSE_SEED_STREAM,
        methods,
        scale,
        40,
    )
}

/// The plan of the mechanism study's dose-response: the flat 32-parameter policy with the
/// plain step at each of [`FLAT_ALPHAS`], every other constant the `tuned` profile's.
pub fn mechanism_plan(scale: &Scale) -> Result<ExperimentPlan> {
    let base = MethodSettings::with_profile(Method::Flat32, Profile::Tuned);
    let methods = FLAT_ALPHAS
        .iter()
        .map(|&alpha| {
            let variant = format!("plain_alpha{alpha}");
            let mut settings = base.clone();
            if let LearnerSettings::OffNac(c) = &mut settings.learner {
                c.constants.step_size = StepSize::Plain { alpha };
            }
            cell_plan(
                Some(variant),
                format!("flat, plain step, alpha = {alpha}"),
                settings,
            )
        })
        .collect();
    study_plan(
        "mechanism-flat",
        Experiment::Table4,
        "the flat policy's plain step on Table 4's task",
        MECHANISM_SEED_STREAM,
        methods,
        scale,
        20,
    )
}

/// One cell of a study: its rows' numbers.
#[derive(Debug, Clone, Serialize)]
pub struct CellResult {
    /// The method directory (method and variant).
    pub name: String,
    /// Its label.
    pub label: String,
    /// Runs.
    pub runs: usize,
    /// Successes (the test) with Wilson's 95 % interval.
    pub successes: usize,
    /// Wilson's interval of the success rate.
    pub success_rate: Option<Interval>,
    /// Environment steps to the first pass, with bootstrap intervals.
    pub steps_to_first_pass: StepsSummary,
    /// The mean first pass in episodes over the runs with one.
    pub mean_first_pass: Option<f64>,
    /// The largest |Theta| over the runs.
    pub max_abs_theta: f64,
    /// Runs whose leaf coefficients stayed within the bound.
    pub bounded_runs: usize,
}

fn cell_result(name: &str, label: &str, rows: &[&RunRow], seed: u64) -> Result<CellResult> {
    let bootstrap = Bootstrap::new(crate::claims::RESAMPLES, 0.95)?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let summary = table::summary(rows);
    Ok(CellResult {
        name: name.to_string(),
        label: label.to_string(),
        runs: rows.len(),
        successes: summary.successes,
        success_rate: (!rows.is_empty())
            .then(|| wilson(summary.successes, rows.len()))
            .transpose()?,
        steps_to_first_pass: StepsSummary::of(rows, &bootstrap, &mut rng)?,
        mean_first_pass: summary.mean_first_pass,
        max_abs_theta: rows.iter().map(|r| r.max_abs_theta).fold(0.0, f64::max),
        bounded_runs: rows.iter().filter(|r| r.bounded).count(),
    })
}

/// The steps scores of rows.
fn steps_scores(rows: &[&RunRow]) -> Vec<f64> {
    rows.iter().map(|r| r.steps_score(Reading::Test)).collect()
}

/// One task of the reuse study.
#[derive(Debug, Clone, Serialize)]
pub struct ReuseTask {
    /// The task's experiment.
    pub experiment: Experiment,
    /// Every cell.
    pub cells: Vec<CellResult>,
    /// P(K = 10 better than K = 1), judged in the family of both tasks.
    pub k10_against_k1: Option<Judgement>,
    /// Per store-size cell, the mean of its P against each other store-size cell.
    pub mean_p_against_other_k: Vec<(usize, f64)>,
    /// The best K: the largest mean P (among equal ones the smallest K).
    pub best_k: Option<usize>,
    /// On Table 1: P(K = 1 better than on-NAC with beta = 0 under off-NAC's constants), with
    /// its own verdict.
    pub k1_against_on_nac: Option<Judgement>,
}

/// `reuse/verdicts.json`.
#[derive(Debug, Clone, Serialize)]
pub struct ReuseVerdicts {
    /// The verdict rule.
    pub rule: VerdictRule,
    /// Both tasks.
    pub tasks: Vec<ReuseTask>,
}

/// The reuse study's verdicts from the rows of both tasks' per-run tables.
pub fn reuse_from_rows(
    plans: &[ExperimentPlan],
    rows: &[Vec<RunRow>],
    seed: u64,
) -> Result<ReuseVerdicts> {
    fn of<'a>(rows: &'a [RunRow], name: &str) -> Vec<&'a RunRow> {
        crate::summary::rows_named(rows, name)
    }
    let rule = VerdictRule::default();
    // The family: K = 10 against K = 1 on each task.
    let mut family_scores = Vec::new();
    for (plan, rows) in plans.iter().zip(rows) {
        let by_k = |k: usize| {
            plan.methods
                .iter()
                .find(|m| {
                    store_of(&m.settings).is_some_and(|(kk, mm)| kk == k && Some(mm) == own_m(plan))
                })
                .map(|m| of(rows, &m.name))
        };
        family_scores.push(match (by_k(10), by_k(1)) {
            (Some(a), Some(b)) if !a.is_empty() && !b.is_empty() => {
                Some((steps_scores(&a), steps_scores(&b), table::pairing(&a, &b)))
            }
            _ => None,
        });
    }
    let comparisons: Vec<Option<Comparison>> = family_scores
        .iter()
        .map(|s| {
            s.as_ref().map(|(x, y, pairing)| Comparison {
                x,
                y,
                pairing: *pairing,
            })
        })
        .collect();
    let judged = verdict::judge(&comparisons, &rule)?;
    let mut tasks = Vec::new();
    for (i, ((plan, rows), k10)) in plans.iter().zip(rows).zip(judged).enumerate() {
        let mut cells = Vec::new();
        for (j, m) in plan.methods.iter().enumerate() {
            cells.push(cell_result(
                &m.name,
                &m.label,
                &of(rows, &m.name),
                seed.wrapping_add((i * 100 + j) as u64),
            )?);
        }
        // The store-size cells at the task's own M.
        let k_cells: Vec<(usize, Vec<&RunRow>)> = plan
            .methods
            .iter()
            .filter_map(|m| {
                let (k, mm) = store_of(&m.settings)?;
                (Some(mm) == own_m(plan)).then(|| (k, of(rows, &m.name)))
            })
            .filter(|(_, r)| !r.is_empty())
            .collect();
        let mut mean_p = Vec::new();
        for (k, r) in &k_cells {
            let mut ps = Vec::new();
            for (other, o) in &k_cells {
                if other != k {
                    ps.push(
                        probability_of_improvement_interval(
                            &steps_scores(r),
                            &steps_scores(o),
                            table::pairing(r, o),
                            0.95,
                        )?
                        .estimate,
                    );
                }
            }
            if !ps.is_empty() {
                mean_p.push((*k, ps.iter().sum::<f64>() / ps.len() as f64));
            }
        }
        // The largest mean P; among equal ones the smallest K (the least memory).
        let best_k = mean_p
            .iter()
            .fold(None, |best: Option<(usize, f64)>, &(k, p)| match best {
                Some((_, q)) if q >= p => best,
                _ => Some((k, p)),
            })
            .map(|(k, _)| k);
        let on = plan
            .methods
            .iter()
            .find(|m| m.settings.method == Method::OnNacUnbiased)
            .map(|m| of(rows, &m.name));
        let k1 = plan
            .methods
            .iter()
            .find(|m| {
                store_of(&m.settings).is_some_and(|(k, mm)| k == 1 && Some(mm) == own_m(plan))
            })
            .map(|m| of(rows, &m.name));
        let k1_against_on_nac = match (k1, on) {
            (Some(a), Some(b)) if !a.is_empty() && !b.is_empty() => {
                let (x, y) = (steps_scores(&a), steps_scores(&b));
                verdict::judge(
                    &[Some(Comparison {
                        x: &x,
                        y: &y,
                        pairing: table::pairing(&a, &b),
                    })],
                    &rule,
                )?
                .swap_remove(0)
            }
            _ => None,
        };
        tasks.push(ReuseTask {
            experiment: plan.experiment,
            cells,
            k10_against_k1: k10,
            mean_p_against_other_k: mean_p,
            best_k,
            k1_against_on_nac,
        });
    }
    Ok(ReuseVerdicts { rule, tasks })
}

/// The iterations M of the plan's own setting: that of its K = 10 (Table 1) or K = 50
/// (Table 4) cell, the first store-size cell's M.
fn own_m(plan: &ExperimentPlan) -> Option<usize> {
    plan.methods
        .first()
        .and_then(|m| store_of(&m.settings))
        .map(|(_, m)| m)
}

fn judgement_text(j: &Option<Judgement>) -> String {
    match j {
        None => "no data".into(),
        Some(j) => format!(
            "{} (simultaneous {}; Holm p {:.4}); {}{}",
            interval_text(&Some(j.interval), 2),
            interval_text(&Some(j.simultaneous), 2),
            j.p_difference_holm,
            j.verdict.name(),
            j.runs_needed.map_or(String::new(), |n| format!(
                ", about {n} runs per cell would decide"
            ))
        ),
    }
}

/// The cells' table in Markdown.
fn cells_markdown(cells: &[CellResult]) -> String {
    let mut s = String::from(
        "| cell | runs | successes [Wilson 95 %] | mean first pass (episodes) | steps to the first pass, mean [95 %] | IQM [95 %] | max \\|Theta\\| | bounded runs |\n| --- | --- | --- | --- | --- | --- | --- | --- |\n",
    );
    for c in cells {
        s += &format!(
            "| {} | {} | {} {} | {} | {} | {} | {:.3e} | {} |\n",
            c.label,
            c.runs,
            c.successes,
            c.success_rate
                .map_or("-".into(), |r| format!("[{:.2}, {:.2}]", r.low, r.high)),
            c.mean_first_pass.map_or("-".into(), |f| format!("{f:.1}")),
            steps_text(&c.steps_to_first_pass.mean),
            steps_text(&c.steps_to_first_pass.iqm),
            c.max_abs_theta,
            c.bounded_runs,
        );
    }
    s
}

/// `reuse/verdicts.md`.
pub fn reuse_markdown(v: &ReuseVerdicts, master_seed: u64, provenance: &str) -> String {
    let mut s = format!(
        "# The reuse study\n\nMaster seed {master_seed}, the reuse study's seed stream; {provenance}. One row per run in `reuse-table1/runs.csv` and `reuse-table4/runs.csv`, from which every number here is computed. The per-run order: success (the test) first, then fewer environment steps to the first pass. P with the rank-based score interval, paired by seed. The family of the two K = 10 against K = 1 comparisons with Holm's correction at {}; equivalence margin [{}, {}].\n",
        v.rule.alpha, v.rule.margin_low, v.rule.margin_high
    );
    for t in &v.tasks {
        s += &format!(
            "\n## {}\n\n{}\nP(K = 10 better than K = 1): {}.\n\nMean P of each K against the other K: {}; the best K: {}.\n",
            t.experiment.name(),
            cells_markdown(&t.cells),
            judgement_text(&t.k10_against_k1),
            t.mean_p_against_other_k
                .iter()
                .map(|(k, p)| format!("K = {k}: {p:.2}"))
                .collect::<Vec<_>>()
                .join(", "),
            t.best_k.map_or("-".into(), |k| k.to_string()),
        );
        if t.experiment == Experiment::Table1 {
            s += &format!(
                "\nP(K = 1 better than on-NAC with beta = 0 under off-NAC's constants), on its own: {}.\n",
                judgement_text(&t.k1_against_on_nac)
            );
        }
    }
    s
}

/// Where a study's numbers come from: the revisions named in its run files and, when the
/// summary is written by another revision (runs read with `--any-revision`), that one too.
pub fn provenance(runs: &std::collections::BTreeSet<String>, summary: &str) -> String {
    let names = runs
        .iter()
        .map(|r| format!("`{r}`"))
        .collect::<Vec<_>>()
        .join(", ");
    if runs.len() == 1 && runs.contains(summary) {
        format!("runs computed by {names}")
    } else {
        format!("runs computed by {names}; this summary written by `{summary}` from their files")
    }
}

/// The mechanism study's summary.
pub fn mechanism_markdown(cells: &[CellResult], master_seed: u64, provenance: &str) -> String {
    format!(
        "# Table 4's mechanism: the flat policy's step\n\nMaster seed {master_seed}, the mechanism study's seed stream; {provenance}. One row per run in `mechanism-flat/runs.csv`.\n\n{}",
        cells_markdown(cells)
    )
}

/// P(a run of the tree better than a run of the flat policy at each alpha), on the per-run
/// order in episodes, the tree's runs those of `tree` (Table 4's own, another seed stream:
/// independent samples).
fn tree_against_flat_markdown(
    plan: &ExperimentPlan,
    rows: &[RunRow],
    tree: &[&RunRow],
) -> Result<String> {
    if tree.is_empty() {
        return Ok(String::new());
    }
    let mut md = format!(
        "\nP(a run of the tree better than a run of the flat policy) on the per-run order (success, then the earlier first pass in episodes), the tree's {} runs of `table4/runs.csv` against each alpha's runs (independent samples, 95 % score interval; descriptive):\n\n| flat alpha | P(tree better) |\n| --- | --- |\n",
        tree.len()
    );
    for m in &plan.methods {
        let flat = crate::summary::rows_named(rows, &m.name);
        if flat.is_empty() {
            continue;
        }
        let (x, y) = table::scores(tree, &flat, Reading::Test);
        let p = probability_of_improvement_interval(
            &x,
            &y,
            bench_tasks::statistics::Pairing::Independent,
            0.95,
        )?;
        md += &format!(
            "| {} | {} |\n",
            m.label.trim_start_matches("flat, plain step, alpha = "),
            interval_text(&Some(p), 2)
        );
    }
    Ok(md)
}

/// Runs a study (or a share of it) and, without a share, writes its tables.
pub fn run(ctx: &RunContext, which: Which, scale: &Scale) -> Result<()> {
    let plans = match which {
        Which::Reuse => vec![
            reuse_plan(Experiment::Table1, scale)?,
            reuse_plan(Experiment::Table4, scale)?,
        ],
        Which::Mechanism => vec![mechanism_plan(scale)?],
    };
    let diagnosed = match which {
        Which::Reuse => None,
        Which::Mechanism => Some(diagnosed_plan(scale)?),
    };
    for p in &plans {
        println!(
            "study {}: {} cells x {} runs x {} episodes{}",
            p.name,
            p.methods.len(),
            p.runs,
            p.episodes,
            if scale.quick { " [quick]" } else { "" }
        );
    }
    crate::run_plans(ctx, &plans)?;
    if let Some(plan) = &diagnosed {
        run_diagnosed_plan(ctx, plan)?;
    }
    if ctx.shard != crate::store::Shard::ALL {
        println!(
            "share {}/{} done; run the study without a share to write its tables",
            ctx.shard.index, ctx.shard.count
        );
        return Ok(());
    }
    let out = ctx.out.as_path();
    let mut tables = Vec::new();
    // The revisions named in the run files (several only under --any-revision).
    let mut revisions = std::collections::BTreeSet::new();
    for p in &plans {
        let mut rows = Vec::new();
        for m in &p.methods {
            let runs = load_runs(out, p.name, &m.name)?;
            revisions.extend(
                runs.iter()
                    .filter(|r| r.id.run < p.runs)
                    .map(|r| r.id.revision.clone()),
            );
            rows.extend(runs.iter().filter(|r| r.id.run < p.runs).map(RunRow::of));
        }
        tables.push(write_and_read_table(
            &out.join(p.name).join(RUNS_CSV),
            &rows,
        )?);
    }
    match which {
        Which::Reuse => {
            let v = reuse_from_rows(&plans, &tables, ctx.master_seed)?;
            let md = reuse_markdown(&v, ctx.master_seed, &provenance(&revisions, &ctx.revision));
            let dir = out.join("reuse");
            write_atomic(&dir.join("verdicts.json"), &serde_json::to_vec_pretty(&v)?)?;
            write_atomic(&dir.join("verdicts.md"), md.as_bytes())?;
            println!("{md}");
        }
        Which::Mechanism => {
            let p = &plans[0];
            let cells = p
                .methods
                .iter()
                .enumerate()
                .map(|(j, m)| {
                    cell_result(
                        &m.name,
                        &m.label,
                        &crate::summary::rows_named(&tables[0], &m.name),
                        ctx.master_seed.wrapping_add(j as u64),
                    )
                })
                .collect::<Result<Vec<_>>>()?;
            // The summary's parts after its table, so that its header can name the revisions
            // of every run it reads, the diagnosed ones too.
            let mut md = String::new();
            // Against the tree's runs of Table 4 in the same directory, where there are some.
            let claims_table = out.join("table4").join(RUNS_CSV);
            if claims_table.is_file() {
                let rows = table::read_csv(&std::fs::read(&claims_table)?)
                    .map_err(|e| anyhow::anyhow!("{}: {e}", claims_table.display()))?;
                let tree: Vec<&RunRow> = rows
                    .iter()
                    .filter(|r| r.method == Method::Hierarchical)
                    .collect();
                md += &tree_against_flat_markdown(p, &tables[0], &tree)?;
            }
            if let Some(plan) = &diagnosed {
                let mut records = Vec::new();
                let mut episode_rows = Vec::new();
                for m in &plan.methods {
                    for run in 0..plan.runs {
                        let expected = crate::experiments::expected(
                            plan,
                            m,
                            run,
                            ctx.master_seed,
                            &ctx.revision,
                        )?;
                        let (record, file) = load_diagnosed(out, &expected, ctx.any_revision)?
                            .with_context(|| {
                                format!("{} run {run} of {} is missing", m.name, plan.name)
                            })?;
                        revisions.insert(record.id.revision.clone());
                        let row = RunRow::of(&record);
                        episode_rows.extend(file.episodes.iter().map(|d| EpisodeRow {
                            method: record.id.method,
                            run,
                            seed: record.id.seed,
                            runaway: !row.bounded,
                            episode: d.episode,
                            split_half_cosine: d.split_half_cosine,
                            mean_kl: d.mean_kl,
                            changed_actions: d.changed_actions,
                            max_abs_theta: d.max_abs_theta,
                        }));
                        records.push(row);
                    }
                }
                let dir = out.join(plan.name);
                write_and_read_table(&dir.join(RUNS_CSV), &records)?;
                let episode_rows =
                    write_and_read_episodes(&dir.join("episodes.csv"), &episode_rows)?;
                let summary = diagnostic_summary(&episode_rows, plan.episodes)?;
                write_atomic(
                    &dir.join("summary.json"),
                    &serde_json::to_vec_pretty(&summary)?,
                )?;
                md += &diagnostic_markdown(&summary);
            }
            let md = mechanism_markdown(
                &cells,
                ctx.master_seed,
                &provenance(&revisions, &ctx.revision),
            ) + &md;
            let dir = out.join("mechanism");
            write_atomic(
                &dir.join("summary.json"),
                &serde_json::to_vec_pretty(&cells)?,
            )?;
            write_atomic(&dir.join("summary.md"), md.as_bytes())?;
            println!("{md}");
        }
    }
    Ok(())
}

/// The plan of the mechanism study's diagnosed runs: the flat 32-parameter policy and the tree
/// at the `tuned` profile, on the mechanism study's seeds.
pub fn diagnosed_plan(scale: &Scale) -> Result<ExperimentPlan> {
    let methods = [Method::Flat32, Method::Hierarchical]
        .into_iter()
        .map(|method| {
            cell_plan(
                None,
                method.entry().label.to_string(),
                MethodSettings::with_profile(method, Profile::Tuned),
            )
        })
        .collect();
    study_plan(
        "mechanism-diagnosed",
        Experiment::Table4,
        "the flat policy and the tree, with the split-half agreement of eta and the KL of each update",
        MECHANISM_SEED_STREAM,
        methods,
        scale,
        20,
    )
}

/// The diagnostics file of a diagnosed run: `run-III.diagnostics.json` beside its run file.
fn diagnostics_path(out: &Path, id: &RunId) -> PathBuf {
    crate::store::record_path(out, id).with_extension("diagnostics.json")
}

/// A diagnosed run's file.
#[derive(Debug, Clone, Serialize, serde::Deserialize)]
pub struct DiagnosticsFile {
    /// The run's seed.
    pub seed: u64,
    /// The code revision.
    pub revision: String,
    /// The digest of the run file it belongs to.
    pub run_digest: String,
    /// One entry per learning episode.
    pub episodes: Vec<EpisodeDiagnostic>,
}

/// Runs (or resumes) the diagnosed runs of the share: a run whose run file and diagnostics
/// file both exist and match the plan is kept; any other is computed.
fn run_diagnosed_plan(ctx: &RunContext, plan: &ExperimentPlan) -> Result<()> {
    let out = ctx.out.as_path();
    let mut todo = Vec::new();
    for m in &plan.methods {
        for run in (0..plan.runs).filter(|&r| ctx.shard.contains(r)) {
            let expected =
                crate::experiments::expected(plan, m, run, ctx.master_seed, &ctx.revision)?;
            let done = load_diagnosed(out, &expected, ctx.any_revision)?.is_some();
            if !done {
                todo.push((m, expected));
            }
        }
    }
    println!(
        "{}: {} diagnosed runs to compute with {} jobs",
        plan.name,
        todo.len(),
        ctx.jobs
    );
    let next = AtomicUsize::new(0);
    let failure: Mutex<Option<anyhow::Error>> = Mutex::new(None);
    std::thread::scope(|scope| {
        for _ in 0..ctx.jobs.min(todo.len().max(1)) {
            scope.spawn(|| {
                loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    let Some((m, expected)) = todo.get(i) else {
                        break;
                    };
                    let result = (|| -> Result<()> {
                        let started = std::time::Instant::now();
                        let (outcome, episodes) =
                            run_diagnosed(&m.settings, expected.seed, plan.episodes)?;
                        let record = RunRecord::seal(expected.clone(), outcome)?;
                        let timing = crate::store::Timing {
                            seconds: started.elapsed().as_secs_f64(),
                            jobs: ctx.jobs,
                        };
                        crate::store::save_run(out, &record, &timing)?;
                        let file = DiagnosticsFile {
                            seed: expected.seed,
                            revision: expected.revision.clone(),
                            run_digest: record.digest.clone(),
                            episodes,
                        };
                        write_atomic(
                            &diagnostics_path(out, &record.id),
                            &serde_json::to_vec(&file)?,
                        )?;
                        println!(
                            "{} run {} done in {:.1} s",
                            m.name, expected.run, timing.seconds
                        );
                        Ok(())
                    })();
                    if let Err(e) = result {
                        failure
                            .lock()
                            .unwrap_or_else(|p| p.into_inner())
                            .get_or_insert(e);
                        break;
                    }
                }
            });
        }
    });
    match failure.into_inner().unwrap_or_else(|p| p.into_inner()) {
        Some(e) => Err(e),
        None => Ok(()),
    }
}

/// The run record and diagnostics of a diagnosed run, if both are there and are the plan's
/// (`None` if either file is missing); an error if they are there but differ from the plan.
fn load_diagnosed(
    out: &Path,
    expected: &RunId,
    any_revision: bool,
) -> Result<Option<(RunRecord, DiagnosticsFile)>> {
    let run_file = crate::store::record_path(out, expected);
    let diag_file = diagnostics_path(out, expected);
    if !(run_file.exists() && diag_file.exists()) {
        return Ok(None);
    }
    let record = crate::store::read_run(
        &run_file,
        &expected.study_dir(),
        &expected.method_dir(),
        expected.run,
    )?;
    let differences = crate::resume::differences(&record, expected, any_revision);
    if !differences.is_empty() {
        anyhow::bail!(
            "{}: not a run of the plan ({}); remove it to recompute",
            run_file.display(),
            differences.join("; ")
        );
    }
    let file: DiagnosticsFile = serde_json::from_slice(&std::fs::read(&diag_file)?)
        .with_context(|| format!("{}: not a diagnostics file", diag_file.display()))?;
    if file.run_digest != record.digest || file.episodes.len() != record.outcome.episodes.len() {
        anyhow::bail!(
            "{}: the diagnostics do not belong to {} (another run's digest or episode count); remove both to recompute",
            diag_file.display(),
            run_file.display()
        );
    }
    Ok(Some((record, file)))
}

/// One row of the per-episode table of the diagnosed runs (`episodes.csv`).
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
pub struct EpisodeRow {
    /// The method.
    pub method: Method,
    /// Run index.
    pub run: usize,
    /// The run's seed.
    pub seed: u64,
    /// Whether the run's |Theta| ever exceeded the bound.
    pub runaway: bool,
    /// The episode's diagnostics.
    pub episode: usize,
    /// The split-half cosine of eta (empty where there is none).
    pub split_half_cosine: Option<f64>,
    /// The mean KL of the episode's update over its states.
    pub mean_kl: f64,
    /// The share of those states whose greedy action the update changed.
    pub changed_actions: f64,
    /// max |Theta| after the episode.
    pub max_abs_theta: f64,
}

/// The mechanism study's diagnostic summary, from the per-episode rows.
#[derive(Debug, Clone, Serialize)]
pub struct DiagnosticSummary {
    /// Per method and episode decile: (method, first episode, last episode, values, median,
    /// lower quartile, upper quartile) of the split-half cosine.
    pub cosine_by_decile: Vec<(Method, usize, usize, usize, f64, f64, f64)>,
    /// P(a tree run's median cosine is higher than a flat run's), paired by seed.
    pub tree_cosine_higher: Option<Interval>,
    /// The tree's episodes with an update, per group (runaway or bounded run) and decade of
    /// max |Theta|: (runaway, decade, episodes, mean KL, mean share of changed greedy
    /// actions).
    pub saturation: Vec<(bool, i32, usize, f64, f64)>,
}

fn quantile(sorted: &[f64], q: f64) -> f64 {
    // Linear interpolation between order statistics (type 7).
    let h = (sorted.len() - 1) as f64 * q;
    let (lo, hi) = (h.floor() as usize, h.ceil() as usize);
    sorted[lo] + (h - lo as f64) * (sorted[hi] - sorted[lo])
}

/// The summary of the per-episode rows of the diagnosed runs of `episodes` episodes.
pub fn diagnostic_summary(rows: &[EpisodeRow], episodes: usize) -> Result<DiagnosticSummary> {
    let mut cosine_by_decile = Vec::new();
    let width = episodes.div_ceil(10).max(1);
    for method in [Method::Flat32, Method::Hierarchical] {
        for start in (0..episodes).step_by(width) {
            let end = (start + width).min(episodes) - 1;
            let mut v: Vec<f64> = rows
                .iter()
                .filter(|r| r.method == method && (start..=end).contains(&r.episode))
                .filter_map(|r| r.split_half_cosine)
                .collect();
            if v.is_empty() {
                continue;
            }
            v.sort_by(f64::total_cmp);
            cosine_by_decile.push((
                method,
                start,
                end,
                v.len(),
                quantile(&v, 0.5),
                quantile(&v, 0.25),
                quantile(&v, 0.75),
            ));
        }
    }
    let per_run = |method: Method| -> Vec<(u64, f64)> {
        let mut runs: Vec<usize> = rows
            .iter()
            .filter(|r| r.method == method)
            .map(|r| r.run)
            .collect();
        runs.sort_unstable();
        runs.dedup();
        runs.into_iter()
            .filter_map(|run| {
                let mut v: Vec<f64> = rows
                    .iter()
                    .filter(|r| r.method == method && r.run == run)
                    .filter_map(|r| r.split_half_cosine)
                    .collect();
                let seed = rows
                    .iter()
                    .find(|r| r.method == method && r.run == run)?
                    .seed;
                (!v.is_empty()).then(|| {
                    v.sort_by(f64::total_cmp);
                    (seed, quantile(&v, 0.5))
                })
            })
            .collect()
    };
    let (tree, flat) = (per_run(Method::Hierarchical), per_run(Method::Flat32));
    let tree_cosine_higher = if tree.is_empty() || flat.is_empty() {
        None
    } else {
        let paired = tree.len() == flat.len() && tree.iter().zip(&flat).all(|(a, b)| a.0 == b.0);
        let x: Vec<f64> = tree.iter().map(|t| t.1).collect();
        let y: Vec<f64> = flat.iter().map(|t| t.1).collect();
        Some(probability_of_improvement_interval(
            &x,
            &y,
            if paired {
                bench_tasks::statistics::Pairing::Paired
            } else {
                bench_tasks::statistics::Pairing::Independent
            },
            0.95,
        )?)
    };
    let mut saturation = Vec::new();
    for runaway in [false, true] {
        let tree_rows: Vec<&EpisodeRow> = rows
            .iter()
            .filter(|r| r.method == Method::Hierarchical && r.runaway == runaway)
            .filter(|r| r.split_half_cosine.is_some() || r.mean_kl > 0.0)
            .collect();
        let mut decades: Vec<i32> = tree_rows
            .iter()
            .map(|r| r.max_abs_theta.max(1.0).log10().floor() as i32)
            .collect();
        decades.sort_unstable();
        decades.dedup();
        for d in decades {
            let in_d: Vec<&&EpisodeRow> = tree_rows
                .iter()
                .filter(|r| r.max_abs_theta.max(1.0).log10().floor() as i32 == d)
                .collect();
            let n = in_d.len() as f64;
            saturation.push((
                runaway,
                d,
                in_d.len(),
                in_d.iter().map(|r| r.mean_kl).sum::<f64>() / n,
                in_d.iter().map(|r| r.changed_actions).sum::<f64>() / n,
            ));
        }
    }
    Ok(DiagnosticSummary {
        cosine_by_decile,
        tree_cosine_higher,
        saturation,
    })
}

/// Writes the per-episode rows as CSV and returns them as read back.
fn write_and_read_episodes(path: &Path, rows: &[EpisodeRow]) -> Result<Vec<EpisodeRow>> {
    let write = |rows: &[EpisodeRow]| -> Result<Vec<u8>> {
        let mut w = csv::Writer::from_writer(Vec::new());
        for r in rows {
            w.serialize(r)?;
        }
        w.into_inner().map_err(|e| anyhow::anyhow!("{e}"))
    };
    let read = |bytes: &[u8]| -> Result<Vec<EpisodeRow>> {
        Ok(csv::Reader::from_reader(bytes)
            .deserialize()
            .collect::<Result<Vec<EpisodeRow>, _>>()?)
    };
    crate::store::write_and_read(path, rows, write, read)
}

/// The diagnostic summary in Markdown.
pub fn diagnostic_markdown(s: &DiagnosticSummary) -> String {
    let mut md = String::from(
        "\n## The split-half agreement of eta\n\nThe cosine similarity of eta estimated from two random halves of the store (the block of each episode's last iteration), per tenth of the episodes: median [lower quartile, upper quartile] over every run's episodes. Per-episode values in `mechanism-diagnosed/episodes.csv`.\n\n| method | episodes | values | median | quartiles |\n| --- | --- | --- | --- | --- |\n",
    );
    for (m, a, b, n, med, lo, hi) in &s.cosine_by_decile {
        md += &format!(
            "| {} | {a}-{b} | {n} | {med:.3} | [{lo:.3}, {hi:.3}] |\n",
            m.name()
        );
    }
    md += &format!(
        "\nP(a tree run's median cosine is higher than a flat run's): {}.\n\n## Saturation of the tree\n\nThe tree's episodes with an update, by run (runaway: |Theta| above 1e3 in some episode) and decade of max |Theta| after the episode: the mean KL of the episode's update over its states and the mean share of states whose greedy action it changed.\n\n| runs | max \\|Theta\\| | episodes | mean KL | changed greedy actions |\n| --- | --- | --- | --- | --- |\n",
        interval_text(&s.tree_cosine_higher, 2)
    );
    for (runaway, d, n, kl, changed) in &s.saturation {
        md += &format!(
            "| {} | 1e{d} to 1e{} | {n} | {kl:.3e} | {changed:.3} |\n",
            if *runaway { "runaway" } else { "bounded" },
            d + 1
        );
    }
    md
}

#[cfg(test)]
mod tests {
    use super::*;
    use bench_tasks::statistics::Pairing;

    /// The K0 of Table 4's tree at which its release schedule was set (the paper's K0 = 9).
    const TREE_K0: usize = 9;

    fn scale() -> Scale {
        Scale {
            quick: false,
            runs: None,
            episodes: None,
            profile: Profile::Tuned,
            overrides: crate::experiments::Overrides::default(),
        }
    }

    #[test]
    fn the_reuse_cells_differ_from_the_tuned_settings_in_the_store_only() {
        let plan = reuse_plan(Experiment::Table1, &scale()).unwrap();
        // Six store sizes at M = 1, then M = 2 and 5 at K = 10, then on-NAC.
        let names: Vec<&str> = plan.methods.iter().map(|m| m.name.as_str()).collect();
        assert_eq!(
            names,
            [
                "off-nac_k1_m1",
                "off-nac_k2_m1",
                "off-nac_k5_m1",
                "off-nac_k10_m1",
                "off-nac_k20_m1",
                "off-nac_k50_m1",
                "off-nac_k10_m2",
                "off-nac_k10_m5",
                "on-nac-beta0_off-nac-constants"
            ]
        );
        assert_eq!((plan.runs, plan.episodes), (40, 500));
        let tuned = MethodSettings::with_profile(Method::OffNac, Profile::Tuned);
        // The K = 10, M = 1 cell is the tuned profile itself.
        assert_eq!(plan.methods[3].settings, tuned);
        for m in &plan.methods[..8] {
            let mut s = m.settings.clone();
            let LearnerSettings::OffNac(c) = &mut s.learner else {
                panic!()
            };
            c.capacity = 10;
            c.iterations = 1;
            assert_eq!(s, tuned, "{}", m.name);
        }
        // On-NAC with beta = 0 has off-NAC's learning constants.
        let (LearnerSettings::OnNac(on), LearnerSettings::OffNac(off)) =
            (&plan.methods[8].settings.learner, &tuned.learner)
        else {
            panic!()
        };
        assert_eq!(
            (on.constants.clone(), on.forgetting),
            (off.constants.clone(), 0.0)
        );
    }

    #[test]
    fn the_tree_keeps_its_release_episodes_when_k0_shrinks() {
        let plan = reuse_plan(Experiment::Table4, &scale()).unwrap();
        let tuned = MethodSettings::with_profile(Method::Hierarchical, Profile::Tuned);
        let (mu, _) = tuned.release.clone().unwrap();
        for m in &plan.methods {
            let LearnerSettings::OffNac(c) = &m.settings.learner else {
                panic!()
            };
            assert_eq!(
                c.initial_trajectories,
                c.capacity.min(TREE_K0),
                "{}",
                m.name
            );
            let (shifted, _) = m.settings.release.clone().unwrap();
            for (a, b) in shifted.iter().zip(&mu) {
                // l - K0 - mu_n is the same for every episode l.
                assert_eq!(c.initial_trajectories as f64 + a, TREE_K0 as f64 + b);
            }
        }
        // K in six sizes at M = 5, then M = 1 and 2 at K = 50.
        assert_eq!(plan.methods.len(), 8);
        assert_eq!(plan.methods[5].settings, tuned);
    }

    #[test]
    fn the_mechanism_plan_changes_the_flat_step_only() {
        let plan = mechanism_plan(&scale()).unwrap();
        assert_eq!(plan.methods.len(), FLAT_ALPHAS.len());
        assert_eq!((plan.runs, plan.episodes), (20, 100));
        for (m, alpha) in plan.methods.iter().zip(FLAT_ALPHAS) {
            assert_eq!(m.settings.constants().step_size, StepSize::Plain { alpha });
        }
    }

    /// Rows of one cell: `successes` runs passing after 1000 (i + 1) + `offset` steps, then
    /// failures.
    fn cell_rows(
        method: Method,
        variant: &str,
        successes: usize,
        runs: usize,
        offset: u64,
    ) -> Vec<RunRow> {
        (0..runs)
            .map(|i| {
                let pass = i < successes;
                RunRow {
                    experiment: method.experiment(),
                    method,
                    variant: variant.into(),
                    study: "reuse".into(),
                    run: i,
                    seed: i as u64,
                    episodes: 100,
                    success: pass,
                    first_pass: pass.then_some(i),
                    steps_to_first_pass: pass.then(|| 1000 * (i as u64 + 1) + offset),
                    learning_steps: 10_000_000,
                    test_steps: 100,
                    max_abs_theta: 1.0,
                    bounded: true,
                    held_iterations: 0,
                    final_reward_per_step: None,
                }
            })
            .collect()
    }

    #[test]
    fn a_summary_names_the_revisions_of_its_runs_and_its_own_when_it_differs() {
        let one: std::collections::BTreeSet<String> = ["aaa".to_string()].into();
        assert_eq!(provenance(&one, "aaa"), "runs computed by `aaa`");
        assert_eq!(
            provenance(&one, "bbb"),
            "runs computed by `aaa`; this summary written by `bbb` from their files"
        );
        let two: std::collections::BTreeSet<String> = ["aaa".to_string(), "bbb".to_string()].into();
        assert!(provenance(&two, "bbb").starts_with("runs computed by `aaa`, `bbb`; this summary"));
    }

    #[test]
    fn the_reuse_verdicts_judge_k10_against_k1_on_both_tasks() {
        let plans = [
            reuse_plan(Experiment::Table1, &scale()).unwrap(),
            reuse_plan(Experiment::Table4, &scale()).unwrap(),
        ];
        // Table 1: K = 10 succeeds always and fast, K = 1 rarely; the other cells in between.
        let mut t1 = Vec::new();
        for m in &plans[0].methods {
            let v = m.variant.as_deref().unwrap();
            let (successes, offset) = match v {
                "k10_m1" => (40, 0),
                "k1_m1" => (5, 50_000),
                _ => (20, 10_000),
            };
            t1.extend(cell_rows(m.settings.method, v, successes, 40, offset));
        }
        // Table 4: every cell the same, K = 10 and K = 1 too.
        let mut t4 = Vec::new();
        for m in &plans[1].methods {
            t4.extend(cell_rows(
                m.settings.method,
                m.variant.as_deref().unwrap(),
                20,
                40,
                0,
            ));
        }
        let v = reuse_from_rows(&plans, &[t1, t4], 1).unwrap();
        let j1 = v.tasks[0].k10_against_k1.unwrap();
        assert_eq!(
            j1.verdict,
            bench_tasks::experiments::verdict::Verdict::Better
        );
        assert_eq!(j1.family, 2);
        assert_eq!(j1.pairing, Pairing::Paired);
        assert_eq!(v.tasks[0].best_k, Some(10));
        let j4 = v.tasks[1].k10_against_k1.unwrap();
        assert_eq!(j4.interval.estimate, 0.5);
        // K = 1 against on-NAC: judged on its own (a family of one).
        assert_eq!(v.tasks[0].k1_against_on_nac.unwrap().family, 1);
        assert!(v.tasks[1].k1_against_on_nac.is_none());
        let md = reuse_markdown(&v, 2028, "runs computed by `rev`");
        assert!(md.contains("the best K: 10"), "{md}");
    }

    #[test]
    fn the_diagnostic_summary_reads_the_episode_rows() {
        let row =
            |method, run: usize, runaway, episode, cosine: Option<f64>, kl, theta| EpisodeRow {
                method,
                run,
                seed: run as u64,
                runaway,
                episode,
                split_half_cosine: cosine,
                mean_kl: kl,
                changed_actions: kl / 10.0,
                max_abs_theta: theta,
            };
        let mut rows = Vec::new();
        // Flat runs: cosines 0.1, 0.2, 0.3, 0.4 in episodes 0-9; tree runs: 0.9 throughout.
        for run in 0..2 {
            for (e, c) in [0.1, 0.2, 0.3, 0.4].into_iter().enumerate() {
                rows.push(row(Method::Flat32, run, false, e, Some(c), 0.0, 10.0));
                rows.push(row(
                    Method::Hierarchical,
                    run,
                    run == 1,
                    e,
                    Some(0.9),
                    1.0,
                    10f64.powi(e as i32 + 1),
                ));
            }
        }
        let s = diagnostic_summary(&rows, 100).unwrap();
        // One decile per method: flat's eight values have median 0.25 and quartiles
        // 0.175, 0.325 (type 7: 0.2 + 0.75 * 0.1 at h = 1.75).
        let flat = s
            .cosine_by_decile
            .iter()
            .find(|d| d.0 == Method::Flat32)
            .unwrap();
        assert_eq!((flat.1, flat.2, flat.3), (0, 9, 8));
        assert!(
            (flat.4 - 0.25).abs() < 1e-12
                && (flat.5 - 0.175).abs() < 1e-12
                && (flat.6 - 0.325).abs() < 1e-12
        );
        // Every tree run's median is above every flat run's.
        assert_eq!(s.tree_cosine_higher.unwrap().estimate, 1.0);
        // Saturation: four decades for each group of tree runs, one episode each.
        assert_eq!(s.saturation.len(), 8);
        assert!(
            s.saturation
                .iter()
                .all(|&(_, _, n, kl, changed)| n == 1 && kl == 1.0 && changed == 0.1)
        );
        assert_eq!(
            s.saturation
                .iter()
                .filter(|x| x.0)
                .map(|x| x.1)
                .collect::<Vec<_>>(),
            [1, 2, 3, 4]
        );
    }
}
