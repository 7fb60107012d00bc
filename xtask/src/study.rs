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
//!   {1e3, ..., 1e6} (the dose-response of its step).
//!
//! Runs are the ordinary run files under `OUT/reuse-table1/`, `OUT/reuse-table4/` and
//! `OUT/mechanism-flat/`, resumable and shardable like `reproduce`'s; each directory gets its
//! per-run table `runs.csv`, and `OUT/reuse/verdicts.{json,md}` (or
//! `OUT/mechanism/summary.md`) is computed from the rows read back from those tables.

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

use crate::RunContext;
use crate::experiments::{ExperimentPlan, MethodPlan, Scale, custom_plan};
use crate::store::{load_runs, write_and_read_table, write_atomic};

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
        let variant = cell(k, m);
        methods.push(MethodPlan {
            name: record::method_dir(method, Some(&variant)),
            variant: Some(variant),
            label: format!("K = {k}, M = {m}"),
            settings: with_reuse(base.clone(), k, m)?,
            paper: PaperResult {
                successes: None,
                mean_first_pass: None,
            },
            figure_run: FigureRun::Typical,
        });
    }
    if experiment == Experiment::Table1 {
        // On-NAC with beta = 0 under off-NAC's constants: only the algorithm differs.
        let mut on = MethodSettings::with_profile(Method::OnNacUnbiased, Profile::Tuned);
        if let (LearnerSettings::OnNac(c), LearnerSettings::OffNac(off)) =
            (&mut on.learner, &base.learner)
        {
            c.constants = off.constants.clone();
        }
        let variant = "off-nac-constants".to_string();
        methods.push(MethodPlan {
            name: record::method_dir(Method::OnNacUnbiased, Some(&variant)),
            variant: Some(variant),
            label: "on-NAC, beta = 0, off-NAC's constants".into(),
            settings: on,
            paper: PaperResult {
                successes: None,
                mean_first_pass: None,
            },
            figure_run: FigureRun::Typical,
        });
    }
    let full = experiment.full_scale();
    custom_plan(
        name,
        experiment,
        "off-NAC's store size K and iterations M",
        REUSE_SEED_STREAM,
        methods,
        scale,
        RunsAndEpisodes {
            runs: 40,
            episodes: full.episodes,
        },
        RunsAndEpisodes {
            runs: 2,
            episodes: experiment.quick_scale().episodes,
        },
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
            MethodPlan {
                name: record::method_dir(Method::Flat32, Some(&variant)),
                variant: Some(variant),
                label: format!("flat, plain step, alpha = {alpha}"),
                settings,
                paper: PaperResult {
                    successes: None,
                    mean_first_pass: None,
                },
                figure_run: FigureRun::Typical,
            }
        })
        .collect();
    custom_plan(
        "mechanism-flat",
        Experiment::Table4,
        "the flat policy's plain step on Table 4's task",
        MECHANISM_SEED_STREAM,
        methods,
        scale,
        RunsAndEpisodes {
            runs: 20,
            episodes: Experiment::Table4.full_scale().episodes,
        },
        RunsAndEpisodes {
            runs: 2,
            episodes: Experiment::Table4.quick_scale().episodes,
        },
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
fn scores(rows: &[&RunRow]) -> Vec<f64> {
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
                Some((scores(&a), scores(&b), table::pairing(&a, &b)))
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
                            &scores(r),
                            &scores(o),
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
                let (x, y) = (scores(&a), scores(&b));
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

fn interval_text(i: &Option<Interval>, digits: usize) -> String {
    i.map_or("-".to_string(), |i| {
        format!(
            "{:.digits$} [{:.digits$}, {:.digits$}]",
            i.estimate, i.low, i.high
        )
    })
}

fn steps_text(i: &Option<Interval>) -> String {
    i.map_or("-".to_string(), |i| {
        format!(
            "{:.1}k [{:.1}k, {:.1}k]",
            i.estimate / 1e3,
            i.low / 1e3,
            i.high / 1e3
        )
    })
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
pub fn reuse_markdown(v: &ReuseVerdicts, master_seed: u64, revision: &str) -> String {
    let mut s = format!(
        "# The reuse study\n\nMaster seed {master_seed}, the reuse study's seed stream; runs computed by `{revision}`. One row per run in `reuse-table1/runs.csv` and `reuse-table4/runs.csv`, from which every number here is computed. The per-run order: success (the test) first, then fewer environment steps to the first pass. P with the rank-based score interval, paired by seed. The family of the two K = 10 against K = 1 comparisons with Holm's correction at {}; equivalence margin [{}, {}].\n",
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

/// The mechanism study's summary.
pub fn mechanism_markdown(cells: &[CellResult], master_seed: u64, revision: &str) -> String {
    format!(
        "# Table 4's mechanism: the flat policy's step\n\nMaster seed {master_seed}, the mechanism study's seed stream; runs computed by `{revision}`. One row per run in `mechanism-flat/runs.csv`.\n\n{}",
        cells_markdown(cells)
    )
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
    if ctx.shard != crate::store::Shard::ALL {
        println!(
            "share {}/{} done; run the study without a share to write its tables",
            ctx.shard.index, ctx.shard.count
        );
        return Ok(());
    }
    let out = ctx.out.as_path();
    let mut tables = Vec::new();
    for p in &plans {
        let mut rows = Vec::new();
        for m in &p.methods {
            let runs = load_runs(out, p.name, &m.name)?;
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
            let md = reuse_markdown(&v, ctx.master_seed, &ctx.revision);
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
            let md = mechanism_markdown(&cells, ctx.master_seed, &ctx.revision);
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
        let md = reuse_markdown(&v, 2028, "rev");
        assert!(md.contains("the best K: 10"), "{md}");
    }
}
