//! The summary of an experiment: successes and episodes to the first pass per method, beside
//! the paper's numbers, as `summary.json` and `summary.md`.

use std::path::Path;

use anyhow::{Result, bail};
use serde::Serialize;

use bench_tasks::experiments::scoring::Summary;
use bench_tasks::experiments::table::{self, RUNS_CSV, RunRow};
use bench_tasks::experiments::{PAPER_RUNS, PaperResult, record};

use crate::experiments::ExperimentPlan;
use crate::store::{self, RunRecord, load_runs, write_atomic};

/// What one method achieved over its finished runs, as `summary.json` holds it: the
/// library's [`Summary`] of its rows in the per-run table, with the method's name, the
/// paper's numbers and the computation's seconds.
#[derive(Debug, Clone, Serialize)]
pub struct MethodSummary {
    /// Method name (with its variant).
    pub method: String,
    /// The numbers.
    #[serde(flatten)]
    pub summary: Summary,
    /// The paper's successful runs (out of 10) and mean episodes to the first pass.
    pub paper: PaperResult,
    /// Seconds of computation over all runs.
    pub seconds: f64,
}

/// Summarises one method's rows of the per-run table.
pub fn summarise(
    method: &str,
    rows: &[&RunRow],
    paper: PaperResult,
    seconds: f64,
) -> MethodSummary {
    MethodSummary {
        method: method.to_string(),
        summary: table::summary(rows),
        paper,
        seconds,
    }
}

/// The rows of `rows` whose method directory (method and variant) is `name`, by run index.
pub fn rows_named<'a>(rows: &'a [RunRow], name: &str) -> Vec<&'a RunRow> {
    let mut of: Vec<&RunRow> = rows
        .iter()
        .filter(|r| {
            record::method_dir(r.method, (!r.variant.is_empty()).then_some(&r.variant)) == name
        })
        .collect();
    of.sort_by_key(|r| r.run);
    of
}

/// The whole summary file of an experiment.
#[derive(Debug, Clone, Serialize)]
pub struct ExperimentSummary {
    /// Experiment name.
    pub experiment: String,
    /// What it compares.
    pub title: String,
    /// Whether these are the quick settings.
    pub quick: bool,
    /// Master seed.
    pub master_seed: u64,
    /// The code revisions the runs were computed by (from their files; `-dirty` marks a tree
    /// with uncommitted changes).
    pub git_revision: String,
    /// Whether runs of the plan are missing (a partial summary).
    pub partial: bool,
    /// The missing runs: method and run index.
    pub missing: Vec<(String, usize)>,
    /// Settings per method (from the first finished run).
    pub settings: Vec<(String, serde_json::Value)>,
    /// Seeds per method and run.
    pub seeds: Vec<(String, usize, u64)>,
    /// Results per method.
    pub methods: Vec<MethodSummary>,
}

/// Reads the finished runs of `plan` under `out`, writes their per-run table `runs.csv` and,
/// from the rows read back from it, `summary.json` and `summary.md`. Only the plan's runs count (run files beyond its number of runs are left out); each must
/// have the plan's seeds, and the runs of a method must share their settings. Runs still
/// missing make the summary partial, and it names them.
pub fn write_summary(
    out: &Path,
    plan: &ExperimentPlan,
    master_seed: u64,
) -> Result<ExperimentSummary> {
    let mut methods = Vec::new();
    let mut settings = Vec::new();
    let mut seeds = Vec::new();
    let mut missing = Vec::new();
    let mut revisions = std::collections::BTreeSet::new();
    let mut rows = Vec::new();
    let mut seconds = Vec::new();
    for m in &plan.methods {
        let runs: Vec<RunRecord> = load_runs(out, plan.name, &m.name)?
            .into_iter()
            .filter(|r| r.id.run < plan.runs)
            .collect();
        for r in &runs {
            let seed = plan.run_seed(master_seed, r.id.run);
            if (r.id.master_seed, r.id.seed) != (master_seed, seed) {
                bail!(
                    "{}: master seed {} and run seed {}, but the plan's run {} has {master_seed} and {seed}",
                    store::run_path(out, plan.name, &m.name, r.id.run).display(),
                    r.id.master_seed,
                    r.id.seed,
                    r.id.run
                );
            }
            if r.id.settings != runs[0].id.settings {
                bail!(
                    "{}/{}: runs {} and {} were computed with different settings",
                    plan.name,
                    m.name,
                    runs[0].id.run,
                    r.id.run
                );
            }
            revisions.insert(r.id.revision.clone());
        }
        if let Some(first) = runs.first() {
            settings.push((m.name.clone(), serde_json::to_value(&first.id.settings)?));
        }
        missing.extend(
            (0..plan.runs)
                .filter(|i| !runs.iter().any(|r| r.id.run == *i))
                .map(|i| (m.name.clone(), i)),
        );
        seeds.extend(runs.iter().map(|r| (m.name.clone(), r.id.run, r.id.seed)));
        seconds.push(runs.iter().map(|r| store::run_seconds(out, r)).sum::<f64>());
        rows.extend(runs.iter().map(RunRow::of));
    }
    let dir = out.join(plan.name);
    let rows = store::write_and_read_table(&dir.join(RUNS_CSV), &rows)?;
    for (m, seconds) in plan.methods.iter().zip(seconds) {
        methods.push(summarise(
            &m.name,
            &rows_named(&rows, &m.name),
            m.paper,
            seconds,
        ));
    }
    let summary = ExperimentSummary {
        experiment: plan.name.to_string(),
        title: plan.title.to_string(),
        quick: plan.quick,
        master_seed,
        git_revision: revisions.into_iter().collect::<Vec<_>>().join(", "),
        partial: !missing.is_empty(),
        missing,
        settings,
        seeds,
        methods,
    };
    write_atomic(
        &dir.join("summary.json"),
        &serde_json::to_vec_pretty(&summary)?,
    )?;
    write_atomic(&dir.join("summary.md"), markdown(&summary, plan).as_bytes())?;
    Ok(summary)
}

fn fmt_opt(v: Option<f64>, digits: usize) -> String {
    v.map_or("-".to_string(), |x| format!("{x:.digits$}"))
}

/// The summary as a Markdown table, the paper's numbers beside ours.
pub fn markdown(s: &ExperimentSummary, plan: &ExperimentPlan) -> String {
    let mut md = String::new();
    md.push_str(&format!("# {}: {}\n\n", s.experiment, s.title));
    if s.partial {
        let names: Vec<String> = s
            .missing
            .iter()
            .map(|(m, r)| format!("{m} run {r}"))
            .collect();
        md.push_str(&format!(
            "**Partial summary**: {} of the plan's runs are missing ({}).\n\n",
            names.len(),
            names.join(", ")
        ));
    }
    if s.quick {
        md.push_str("**Quick reproduction**: fewer runs and episodes than the paper; the numbers are indicative only.\n\n");
    }
    md.push_str(&format!("Success: {}.\n\n", plan.success_rule));
    md.push_str("| method | paper: successful runs | paper: mean episodes to first pass | ours: successful runs | ours: runs with a pass | ours: mean episodes to first pass (sd; min-max) | ours: mean environment steps to first pass | ours: mean environment steps of learning | ours: final average reward |\n");
    md.push_str("| --- | --- | --- | --- | --- | --- | --- | --- | --- |\n");
    for m in &s.methods {
        let paper_runs = m
            .paper
            .successes
            .map_or("-".to_string(), |x| format!("{x}/{PAPER_RUNS}"));
        let n = &m.summary;
        let ours_first = match (n.mean_first_pass, n.sd_first_pass, n.range_first_pass) {
            (Some(mean), Some(sd), Some((lo, hi))) => format!("{mean:.1} ({sd:.1}; {lo}-{hi})"),
            _ => "-".to_string(),
        };
        md.push_str(&format!(
            "| {} | {} | {} | {}/{} | {}/{} | {} | {} | {} | {} |\n",
            m.method,
            paper_runs,
            fmt_opt(m.paper.mean_first_pass, 1),
            n.successes,
            n.runs,
            n.runs_with_a_pass,
            n.runs,
            ours_first,
            fmt_opt(n.mean_steps_to_first_pass, 0),
            fmt_opt(n.mean_learning_steps, 0),
            fmt_opt(n.final_average_reward, 5),
        ));
    }
    md.push_str(&format!(
        "\nMaster seed {}, git revision of the runs `{}`. Settings per method are in `summary.json`; one row per run in `runs.csv`, from which these numbers are computed. Environment steps to the first pass count every learning episode up to and including the episode of the first pass.\n",
        s.master_seed, s.git_revision
    ));
    md
}

/// The git revision of the working tree, with `-dirty` when it has changes.
pub fn git_revision() -> String {
    let run = |args: &[&str]| {
        std::process::Command::new("git")
            .args(args)
            .output()
            .ok()
            .filter(|o| o.status.success())
            .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
    };
    match run(&["rev-parse", "--short=12", "HEAD"]) {
        Some(rev) => {
            let dirty = run(&["status", "--porcelain", "--untracked-files=no"])
                .is_some_and(|s| !s.is_empty());
            if dirty { format!("{rev}-dirty") } else { rev }
        }
        None => "unknown".to_string(),
    }
}
