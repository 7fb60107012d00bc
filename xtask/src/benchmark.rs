//! `cargo xtask benchmark`: off-NAC against the methods a user would use instead, on
//! Gymnasium's standard tasks and the crank course, counted in environment steps.
//!
//! The runs are Python's (`python/bench/benchmark.py`, in the project's Python environment,
//! which `scripts/python-env.sh` makes): the learners are the project's agents (the Rust
//! learners behind `offnac.agents`), CMA-ES and, in their own environment, the peers. This
//! module sets the environment up, runs the script (resumable and shardable), and computes
//! every summary from the per-run tables it wrote (`OUT/<task>-runs.csv`, one row per run,
//! read and scored by `bench_tasks::experiments::benchmark`): the share of runs that reach the
//! task's threshold (Wilson), the mean and IQM of the steps to it (stratified bootstrap; a run
//! that does not reach it counts the whole budget), the final return, the wall seconds, and
//! P(off-NAC better than each method) with the rank-based score interval, paired by seed.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use anyhow::{Context, Result, bail};
use bench_tasks::experiments::benchmark::{
    BENCHMARK_SEALED_MASTER_SEED, MethodSummary, TaskVerdict, family_verdicts, read_csv, summarise,
};
use bench_tasks::experiments::verdict::VerdictRule;

use crate::claims::{interval_text, steps_text};

/// The arguments of `cargo xtask benchmark`.
#[derive(clap::Args, Debug)]
pub struct BenchmarkArgs {
    /// Output directory.
    #[arg(long, default_value = "target/benchmark")]
    out: PathBuf,
    /// A smoke run: CartPole-v1 only, off-NAC and REINFORCE, two seeds, 0.5 % of the budget (500 steps)
    /// (the test suite's check of the command).
    #[arg(long)]
    smoke: bool,
    /// Tune every method first (successive halving on training seeds) and run the choices.
    #[arg(long)]
    tune: bool,
    /// Runs per method and task.
    #[arg(long, default_value_t = 20)]
    runs: usize,
    /// The master seed of the runs' seeds.
    #[arg(long, default_value_t = 2026)]
    master_seed: u64,
    /// Parallel runs.
    #[arg(long, default_value_t = 2)]
    jobs: usize,
    /// Tasks (default: all).
    #[arg(long, num_args = 1..)]
    tasks: Vec<String>,
    /// Methods (default: all; the peers need `scripts/bench-peers-env.sh`).
    #[arg(long, num_args = 1..)]
    methods: Vec<String>,
    /// The tuning's choices (default: OUT/tune/choices.json where it exists; otherwise each
    /// method's first candidate).
    #[arg(long)]
    choices: Option<PathBuf>,
    /// Run on the sealed master seed of docs/benchmark-protocol.md
    /// (`BENCHMARK_SEALED_MASTER_SEED`, 2029), which gives the verdicts once; only from a clean
    /// committed revision, and never with --tune.
    #[arg(long)]
    sealed: bool,
    /// Run only share I of N (I/N, 0-based), for job arrays; the summaries are left to a
    /// call without a share.
    #[arg(long)]
    shard: Option<String>,
    /// A fraction of each task's budget (the protocol's is 1).
    #[arg(long, default_value_t = 1.0)]
    steps_scale: f64,
}

/// A task's summary as a markdown table.
pub fn markdown(task: &str, summaries: &[MethodSummary]) -> String {
    let mut md = format!(
        "## {task}\n\n| method | runs | reached [Wilson 95 %] | steps to the threshold, mean [95 %] | IQM [95 %] | final return | seconds per run | P(off-NAC better), 95 % |\n| --- | --- | --- | --- | --- | --- | --- | --- |\n"
    );
    for s in summaries {
        md += &format!(
            "| {} | {} | {} [{:.2}, {:.2}] | {} | {} | {:.1} | {:.1} | {} |\n",
            s.method,
            s.runs,
            s.reached,
            s.reached_share.low,
            s.reached_share.high,
            steps_text(&Some(s.mean_steps)),
            steps_text(&Some(s.iqm_steps)),
            s.final_return,
            s.seconds,
            interval_text(&s.p_off_nac_better, 2)
        );
    }
    md
}

/// The family's table: off-NAC against each standard task's best baseline, Holm-corrected.
pub fn family_markdown(verdicts: &[TaskVerdict]) -> String {
    let mut md = format!(
        "## P(off-NAC better than the best baseline)\n\nThe best baseline of a task: the method other than off-NAC with the lowest estimate of P. The family of {} standard tasks, Holm's correction at 0.05, equivalence margin [0.40, 0.60] (docs/benchmark-protocol.md).\n\n| task | best baseline | P, 95 % | simultaneous | Holm p | verdict | ahead of every on-policy gradient baseline |\n| --- | --- | --- | --- | --- | --- | --- |\n",
        verdicts.len()
    );
    let ahead = verdicts
        .iter()
        .filter(|v| v.ahead_of_every_on_policy_baseline)
        .count();
    for v in verdicts {
        let j = &v.judgement;
        let verdict = match j.runs_needed {
            Some(n) => format!("{} (about {n} runs would decide)", j.verdict.name()),
            None => j.verdict.name().to_string(),
        };
        md += &format!(
            "| {} | {} | {} | [{:.2}, {:.2}] | {:.4} | {} | {} |\n",
            v.task,
            v.best_baseline,
            interval_text(&Some(j.interval), 2),
            j.simultaneous.low,
            j.simultaneous.high,
            j.p_difference_holm,
            verdict,
            if v.ahead_of_every_on_policy_baseline {
                "yes".to_string()
            } else {
                format!("no: {}", v.not_ahead_of.join(", "))
            }
        );
    }
    md += &format!(
        "\nThe goal (off-NAC ahead of every on-policy gradient baseline on at least three of the five standard tasks): {} ({} of {} tasks).\n",
        if ahead >= 3 { "met" } else { "not met" },
        ahead,
        verdicts.len()
    );
    md
}

/// Runs the benchmark (or its share) and, without a share, writes its summaries.
pub fn run(args: &BenchmarkArgs) -> Result<()> {
    crate::check_sealed_seed(
        BENCHMARK_SEALED_MASTER_SEED,
        "docs/benchmark-protocol.md",
        args.master_seed,
        args.sealed,
        &crate::summary::git_revision(),
    )?;
    if args.sealed && args.tune {
        bail!("--tune chooses on training seeds: tune first, then run --sealed on its choices");
    }
    let root = Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .context("xtask lives in the repository root")?;
    // The Python stage of the test suite has just made the environment and says so.
    if std::env::var_os("OFFNAC_PYTHON_ENV_READY").is_none() {
        let status = Command::new("bash")
            .arg(root.join("scripts").join("python-env.sh"))
            .status()
            .context("scripts/python-env.sh")?;
        if !status.success() {
            bail!("scripts/python-env.sh failed: the project's Python environment is not ready");
        }
    }
    let python = root
        .join("target")
        .join("python-venv")
        .join("bin")
        .join("python");
    let script = root.join("python").join("bench").join("benchmark.py");
    let (tasks, methods, runs, scale) = if args.smoke {
        (
            vec!["CartPole-v1".to_string()],
            vec!["off-nac".to_string(), "reinforce".to_string()],
            2,
            0.005,
        )
    } else {
        (
            args.tasks.clone(),
            args.methods.clone(),
            args.runs,
            args.steps_scale,
        )
    };
    let common = |c: &mut Command| {
        c.arg("--out").arg(&args.out);
        c.args([
            "--jobs",
            &args.jobs.to_string(),
            "--steps-scale",
            &scale.to_string(),
        ]);
        if !tasks.is_empty() {
            c.arg("--tasks").args(&tasks);
        }
        if !methods.is_empty() {
            c.arg("--methods").args(&methods);
        }
    };
    if args.tune {
        let mut c = Command::new(&python);
        c.arg(&script).arg("tune");
        common(&mut c);
        check(c.status(), "benchmark.py tune")?;
    }
    let mut c = Command::new(&python);
    c.arg(&script).arg("run");
    common(&mut c);
    c.args([
        "--runs",
        &runs.to_string(),
        "--master-seed",
        &args.master_seed.to_string(),
    ]);
    let choices = match &args.choices {
        Some(path) if !path.is_file() => bail!("--choices {}: no such file", path.display()),
        Some(path) => Some(path.clone()),
        None => Some(args.out.join("tune").join("choices.json")).filter(|p| p.is_file()),
    };
    if let Some(choices) = &choices {
        c.arg("--choices").arg(choices);
    }
    if let Some(shard) = &args.shard {
        c.args(["--shard", shard]);
    }
    check(c.status(), "benchmark.py run")?;
    if args.shard.is_some() {
        println!("share done; run the benchmark without a share to write its summaries");
        return Ok(());
    }
    write_summaries(&args.out, args.master_seed)
}

fn check(status: std::io::Result<std::process::ExitStatus>, what: &str) -> Result<()> {
    let status = status.with_context(|| what.to_string())?;
    if !status.success() {
        bail!("{what} failed ({status})");
    }
    Ok(())
}

/// One evaluation of one run (a row of `OUT/<task>-curves.csv`).
#[derive(Debug, Clone, serde::Deserialize)]
struct CurvePoint {
    task: String,
    method: String,
    seed: u64,
    env_steps: u64,
    value: f64,
}

/// `OUT/<task>-curves.{svg,png}`: the mean evaluation return of each method against learning
/// steps, with its 95 % bootstrap band over the runs, where every run of a method has the same
/// evaluation points (the standard tasks; the crank course's points are its episodes' ends,
/// which differ from run to run, and its figures are `reproduce`'s).
fn write_curves(path: &Path, task: &str, out: &Path, seed: u64) -> Result<bool> {
    let mut reader = csv::Reader::from_path(path).with_context(|| format!("{}", path.display()))?;
    let mut by_method: BTreeMap<String, BTreeMap<u64, Vec<(u64, f64)>>> = BTreeMap::new();
    for point in reader.deserialize::<CurvePoint>() {
        let p = point.with_context(|| format!("{}", path.display()))?;
        if p.task != task || !p.value.is_finite() {
            bail!(
                "{}: a row of another task or a non-finite value",
                path.display()
            );
        }
        by_method
            .entry(p.method)
            .or_default()
            .entry(p.env_steps)
            .or_default()
            .push((p.seed, p.value));
    }
    let bootstrap = bench_tasks::statistics::Bootstrap::new(2000, 0.95)?;
    let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(seed);
    let mut series = Vec::new();
    let mut bands = Vec::new();
    for (k, (method, points)) in by_method.iter().enumerate() {
        let runs = points.values().map(Vec::len).max().unwrap_or(0);
        if points.values().any(|v| v.len() != runs) {
            // Runs stopped or evaluated at different points: no common curve.
            return Ok(false);
        }
        let color = crate::plots::PALETTE[k % crate::plots::PALETTE.len()];
        let mut line = Vec::new();
        let mut band = Vec::new();
        for (&steps, values) in points {
            let v: Vec<f64> = values.iter().map(|(_, v)| *v).collect();
            let i = bootstrap.interval(&[&v], bench_tasks::statistics::mean, &mut rng)?;
            line.push((steps as f64, i.estimate));
            band.push((steps as f64, i.low, i.high));
        }
        series.push(crate::plots::Series {
            label: format!("{method} ({runs} runs)"),
            points: line,
            color,
            markers: Vec::new(),
            thin: false,
        });
        bands.push(crate::plots::Band {
            points: band,
            color,
        });
    }
    crate::plots::draw_panels(
        &out.join(format!("{task}-curves")),
        &format!("{task}: mean evaluation return, 95 % bootstrap bands"),
        "learning steps",
        &[crate::plots::Panel {
            title: task.to_string(),
            y_label: "mean return of 10 evaluation episodes".into(),
            series,
            bands,
        }],
    )?;
    Ok(true)
}

/// `OUT/summary.md` and `OUT/summary.json` from every `OUT/<task>-runs.csv`, and the learning
/// curves from every `OUT/<task>-curves.csv`.
pub fn write_summaries(out: &Path, seed: u64) -> Result<()> {
    let mut tables = Vec::new();
    for entry in std::fs::read_dir(out).with_context(|| format!("{}", out.display()))? {
        let path = entry?.path();
        let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("");
        if let Some(task) = name.strip_suffix("-runs.csv") {
            tables.push((task.to_string(), path.clone()));
        }
    }
    tables.sort();
    if tables.is_empty() {
        bail!("{}: no per-run table (<task>-runs.csv)", out.display());
    }
    let mut md = "# Benchmark\n\nComputed from the per-run tables in this directory (one row per run). Steps to the threshold count learning steps; a run that does not reach it counts its whole budget in the mean and IQM. P(off-NAC better): the per-run order (reaching the threshold first, then fewer steps, then the final return), rank-based score interval, paired by seed.\n\n"
        .to_string();
    let mut json = BTreeMap::new();
    let all: Vec<(
        String,
        Vec<bench_tasks::experiments::benchmark::BenchmarkRow>,
    )> = tables
        .iter()
        .map(|(task, path)| {
            read_csv(&std::fs::read(path)?)
                .map(|rows| (task.clone(), rows))
                .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))
        })
        .collect::<Result<_>>()?;
    for (task, rows) in &all {
        let summaries = summarise(rows, seed)?;
        md += &markdown(task, &summaries);
        let curves = out.join(format!("{task}-curves.csv"));
        if curves.is_file() && write_curves(&curves, task, out, seed)? {
            md += &format!("\n![{task}]({task}-curves.png)\n");
        }
        md += "\n";
        json.insert(task.clone(), summaries);
    }

    let verdicts = family_verdicts(&all, &VerdictRule::default())?;
    if !verdicts.is_empty() {
        md += &family_markdown(&verdicts);
    }
    crate::store::write_atomic(
        &out.join("verdicts.json"),
        &serde_json::to_vec_pretty(&verdicts)?,
    )?;
    crate::store::write_atomic(&out.join("summary.md"), md.as_bytes())?;
    crate::store::write_atomic(
        &out.join("summary.json"),
        &serde_json::to_vec_pretty(&json)?,
    )?;
    println!("{md}");
    Ok(())
}
