//! `cargo xtask sweep`: how Table 1's conclusion depends on alpha and gamma. Both methods get
//! the same grid, so the tuning budget of the baseline equals ours.

use anyhow::Result;
use bench_tasks::experiments::{
    Experiment, FigureRun, Method, MethodSettings, PaperResult, SWEEP_SEED_STREAM,
    Scale as RunsAndEpisodes, record,
};

use crate::RunContext;
use crate::experiments::{ExperimentPlan, MethodPlan, Scale, custom_plan};
use crate::store::write_atomic;
use crate::summary::{rows_named, summarise};
use bench_tasks::experiments::table::{RUNS_CSV, RunRow};

/// The grid.
pub const ALPHAS: [f64; 4] = [2.0, 4.0, 8.0, 16.0];
/// The grid.
pub const GAMMAS: [f64; 3] = [0.99, 0.999, 0.9999];

/// The sweep as one plan: a method per (learner, alpha, gamma).
pub fn sweep_plan(scale: &Scale) -> Result<ExperimentPlan> {
    let mut methods = Vec::new();
    for method in [Method::OffNac, Method::OnNac] {
        for alpha in ALPHAS {
            for gamma in GAMMAS {
                let variant = format!("alpha{alpha}_gamma{gamma}");
                methods.push(MethodPlan {
                    name: record::method_dir(method, Some(&variant)),
                    variant: Some(variant),
                    label: format!("{} alpha {alpha} gamma {gamma}", method.name()),
                    settings: MethodSettings::paper(method)
                        .with_alpha(alpha)
                        .with_gamma(gamma),
                    paper: PaperResult {
                        successes: None,
                        mean_first_pass: None,
                    },
                    figure_run: FigureRun::Typical,
                });
            }
        }
    }
    custom_plan(
        "sweep",
        Experiment::Table1,
        "Table 1's methods over alpha and gamma",
        SWEEP_SEED_STREAM,
        methods,
        scale,
        RunsAndEpisodes {
            runs: 4,
            episodes: 150,
        },
        RunsAndEpisodes {
            runs: 2,
            episodes: 40,
        },
    )
}

/// Runs the sweep and writes `sweep/runs.csv` and, from its rows, `sweep/summary.md` (a share of the runs only runs them).
pub fn sweep(ctx: &RunContext, scale: &Scale) -> Result<()> {
    let (out, seed) = (ctx.out.as_path(), ctx.master_seed);
    let plan = sweep_plan(scale)?;
    println!(
        "sweep: {} settings x {} runs x {} episodes{}",
        plan.methods.len(),
        plan.runs,
        plan.episodes,
        if scale.quick { " [quick]" } else { "" }
    );
    crate::run_plans(ctx, std::slice::from_ref(&plan))?;
    if ctx.shard != crate::store::Shard::ALL {
        // A share sees only its own runs; the same command without a share, once every share
        // is done, reuses them all and writes the summary.
        println!(
            "share {}/{} done; run the sweep without a share to write sweep/summary.md",
            ctx.shard.index, ctx.shard.count
        );
        return Ok(());
    }
    let mut md = format!(
        "# Sweep of alpha and gamma (Table 1's task){}\n\n{} runs per setting, {} episodes, master seed {seed}. Normalised steps of length alpha for both methods; delta and beta at their defaults.\n\n| method | alpha | gamma | successful runs | runs with a pass | mean first pass |\n| --- | --- | --- | --- | --- | --- |\n",
        if scale.quick { " [quick]" } else { "" },
        plan.runs,
        plan.episodes
    );
    let mut records = Vec::new();
    for m in &plan.methods {
        records.push(crate::store::load_runs(out, plan.name, &m.name)?);
    }
    let rows: Vec<RunRow> = records.iter().flatten().map(RunRow::of).collect();
    let rows = crate::store::write_and_read_table(&out.join("sweep").join(RUNS_CSV), &rows)?;
    for (m, runs) in plan.methods.iter().zip(&records) {
        let seconds = runs.iter().map(|r| crate::store::run_seconds(out, r)).sum();
        let s = summarise(&m.name, &rows_named(&rows, &m.name), m.paper, seconds).summary;
        let (method, rest) = m.name.split_once("_alpha").unwrap_or((&m.name, ""));
        let (alpha, gamma) = rest.split_once("_gamma").unwrap_or((rest, ""));
        md.push_str(&format!(
            "| {method} | {alpha} | {gamma} | {}/{} | {}/{} | {} |\n",
            s.successes,
            s.runs,
            s.runs_with_a_pass,
            s.runs,
            s.mean_first_pass.map_or("-".into(), |x| format!("{x:.1}"))
        ));
    }
    write_atomic(&out.join("sweep").join("summary.md"), md.as_bytes())?;
    println!("{md}");
    Ok(())
}
