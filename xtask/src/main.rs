//! `cargo xtask`: the project's command line. It is glue: argument parsing, seeds, parallel
//! runs, files, progress bars, tables and figures; the learning lives in the library crates.
//! Only this crate touches files and the terminal.

mod claims;
mod experiments;
mod figures;
mod pictures;
mod plots;
mod replay;
mod store;
mod summary;
mod sweep;
mod tune;

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::{Parser, Subcommand, ValueEnum};
use indicatif::{MultiProgress, ProgressBar, ProgressStyle};
use rayon::prelude::*;

use bench_tasks::experiments::{Experiment, PAPER_RUNS};
use experiments::{ExperimentPlan, Scale};
use store::Shard;

/// Command line of the off-policy NAC reproduction.
#[derive(Parser)]
#[command(
    name = "xtask",
    about = "Reproduce the experiments of \"Off-Policy Natural Actor-Critic\""
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum Which {
    /// Off-NAC against on-NAC (Table 1, figure 5).
    Table1,
    /// Off-NAC0 against off-NAC2 (Table 2, figure 6).
    Table2,
    /// Hierarchical against flat 32-parameter off-NAC (Table 4, figure 7).
    Table4,
    /// Figures 3 and 4 of the best learned policy (needs table1 runs; runs them if missing).
    Figures,
    /// Everything.
    All,
}

#[derive(clap::Args, Clone, Debug)]
struct RunArgs {
    /// Runs per method (default: the paper's 10; quick: 3).
    #[arg(long)]
    runs: Option<usize>,
    /// Learning episodes per run (default: the paper's; quick: far fewer).
    #[arg(long)]
    episodes: Option<usize>,
    /// Master seed: run i of an experiment draws its seed from it and i.
    #[arg(long, default_value_t = 2026)]
    seed: u64,
    /// Threads for the runs (results do not depend on it).
    #[arg(long)]
    jobs: Option<usize>,
    /// Output directory.
    #[arg(long, default_value = "results")]
    out: PathBuf,
    /// The quick form: fewer runs and episodes, labelled as quick everywhere.
    #[arg(long)]
    quick: bool,
    /// Run only share I of N of the runs (for a cluster job array), e.g. 2/4.
    #[arg(long)]
    shard: Option<Shard>,
    /// Replace every method's step size alpha (use a separate --out).
    #[arg(long)]
    alpha: Option<f64>,
    /// Replace every method's discount gamma (use a separate --out).
    #[arg(long)]
    gamma: Option<f64>,
    /// Replace every method's regulariser delta (use a separate --out).
    #[arg(long)]
    delta: Option<f64>,
}

#[derive(Subcommand)]
enum Command {
    /// Run the paper's experiments and write tables and figures.
    Reproduce {
        /// Which experiment.
        #[arg(value_enum, default_value_t = Which::All)]
        which: Which,
        #[command(flatten)]
        args: RunArgs,
    },
    /// Merge whatever runs are in DIR into the summaries and figures.
    Report {
        /// The output directory of earlier `reproduce` calls.
        dir: PathBuf,
        /// The master seed to record (as given to reproduce).
        #[arg(long, default_value_t = 2026)]
        seed: u64,
    },
    /// Sweep alpha and gamma for off-NAC and on-NAC on Table 1's task.
    Sweep {
        #[command(flatten)]
        args: RunArgs,
    },
    /// Figures 3 and 4 for the paper's theta_before and theta_after (the simulator's
    /// calibration pictures).
    Pictures {
        /// Output directory.
        #[arg(long, default_value = "docs/figures/simulator")]
        out: PathBuf,
        /// Seed of the start state and the policy's random numbers.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Control steps to simulate.
        #[arg(long, default_value_t = 16_000)]
        steps: usize,
    },
    /// An interactive replay of a rollout, or of a learning run, as one HTML file.
    Replay(replay::ReplayArgs),
    /// Choose each method's constants by successive halving on training seeds, with the same
    /// budget for every method, and run the choice on held-out seeds.
    Tune(tune::TuneArgs),
    /// The claims table (the paper's three comparisons, with intervals and verdicts) from the
    /// run files in DIR.
    Claims(claims::ClaimsArgs),
}

fn main() -> Result<()> {
    let cli = Cli::parse();
    match cli.command {
        Command::Reproduce { which, args } => reproduce(which, &args),
        Command::Report { dir, seed } => report(&dir, seed),
        Command::Sweep { args } => {
            sweep::sweep(&args.out, &scale_of(&args), args.seed, jobs_of(&args))
        }
        Command::Pictures { out, seed, steps } => pictures::paper_pictures(&out, seed, steps),
        Command::Replay(args) => replay::run(&args),
        Command::Tune(args) => tune::run(&args),
        Command::Claims(args) => claims::run(&args),
    }
}

fn scale_of(args: &RunArgs) -> Scale {
    Scale {
        quick: args.quick,
        runs: args.runs,
        episodes: args.episodes,
        overrides: experiments::Overrides {
            alpha: args.alpha,
            gamma: args.gamma,
            delta: args.delta,
        },
    }
}

fn jobs_of(args: &RunArgs) -> usize {
    args.jobs
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
        .max(1)
}

fn reproduce(which: Which, args: &RunArgs) -> Result<()> {
    let started = Instant::now();
    let scale = scale_of(args);
    let shard = args.shard.unwrap_or(Shard::ALL);
    let experiments: &[Experiment] = match which {
        Which::Table1 | Which::Figures => &[Experiment::Table1],
        Which::Table2 => &[Experiment::Table2],
        Which::Table4 => &[Experiment::Table4],
        Which::All => &Experiment::ALL,
    };
    let label = if scale.quick { "quick" } else { "full" };
    println!(
        "off-nac reproduction ({label}): {} into {} with {} jobs{}",
        experiments
            .iter()
            .map(|e| e.name())
            .collect::<Vec<_>>()
            .join(", "),
        args.out.display(),
        jobs_of(args),
        if shard == Shard::ALL {
            String::new()
        } else {
            format!(", shard {}/{}", shard.index, shard.count)
        }
    );
    let plans: Vec<ExperimentPlan> = experiments
        .iter()
        .map(|&e| experiments::plan(e, &scale))
        .collect::<Result<_>>()?;
    run_plans(&args.out, &plans, args.seed, jobs_of(args), shard)?;
    for plan in &plans {
        let s = summary::write_summary(&args.out, plan, scale.quick, args.seed)?;
        figures::learning_curves(&args.out, plan)?;
        print_summary(&s);
    }
    if matches!(which, Which::Figures | Which::All) && shard == Shard::ALL {
        pictures::best_policy_pictures(&args.out, &plans[0])?;
    }
    println!(
        "done in {:.1} s; results in {}",
        started.elapsed().as_secs_f64(),
        args.out.display()
    );
    Ok(())
}

fn print_summary(s: &summary::ExperimentSummary) {
    println!(
        "\n{} ({}){}",
        s.experiment,
        s.title,
        if s.quick { " [quick]" } else { "" }
    );
    for m in &s.methods {
        println!(
            "  {:<14} success {}/{}  first pass {}   (paper: {} , {})",
            m.method,
            m.successes,
            m.runs,
            m.mean_first_pass.map_or("-".into(), |x| format!("{x:.1}")),
            m.paper
                .successes
                .map_or("-".into(), |x| format!("{x}/{PAPER_RUNS}")),
            m.paper
                .mean_first_pass
                .map_or("-".into(), |x| format!("{x:.1}")),
        );
    }
}

/// Runs every unfinished run of every plan in the shard, in parallel, saving each at once.
pub(crate) fn run_plans(
    out: &Path,
    plans: &[ExperimentPlan],
    master_seed: u64,
    jobs: usize,
    shard: Shard,
) -> Result<()> {
    let multi = MultiProgress::new();
    let style = ProgressStyle::with_template(
        "{prefix:>8} [{bar:40}] {pos}/{len} episodes {msg} ({elapsed}, eta {eta})",
    )
    .context("progress bar template")?
    .progress_chars("=> ");
    let mut work = Vec::new();
    let mut bars = Vec::new();
    for (p, plan) in plans.iter().enumerate() {
        let mut todo = 0u64;
        let mut skipped = 0usize;
        for m in &plan.methods {
            for run in 0..plan.runs {
                if !shard.contains(run) {
                    continue;
                }
                if store::is_finished(out, plan.name, &m.name, run) {
                    skipped += 1;
                    continue;
                }
                todo += plan.episodes as u64;
                work.push((p, m, run));
            }
        }
        let bar = multi.add(ProgressBar::new(todo));
        bar.set_style(style.clone());
        bar.set_prefix(plan.name);
        if skipped > 0 {
            bar.set_message(format!("({skipped} runs already done)"));
        }
        bars.push(bar);
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs)
        .build()
        .context("building the thread pool")?;
    let results: Vec<Result<()>> = pool.install(|| {
        work.par_iter()
            .map(|&(p, method, run)| {
                let plan = &plans[p];
                let seed = plan.run_seed(master_seed, run);
                let bar = &bars[p];
                let record = experiments::run_one(plan, &method.name, run, seed, &|| bar.inc(1))
                    .with_context(|| format!("{} {} run {run}", plan.name, method.name))?;
                store::save_run(out, &record, method.settings.policy)?;
                Ok(())
            })
            .collect()
    });
    for bar in &bars {
        bar.finish();
    }
    let failures: Vec<String> = results
        .into_iter()
        .filter_map(|r| r.err())
        .map(|e| format!("{e:#}"))
        .collect();
    if !failures.is_empty() {
        bail!("{} runs failed:\n{}", failures.len(), failures.join("\n"));
    }
    Ok(())
}

fn report(dir: &Path, seed: u64) -> Result<()> {
    if !dir.is_dir() {
        bail!("{} is not a directory of results", dir.display());
    }
    let mut any = false;
    for experiment in Experiment::ALL {
        if !dir.join(experiment.name()).is_dir() {
            continue;
        }
        any = true;
        let quick = experiments::recorded_quick(dir, experiment)?;
        let plan = experiments::plan(
            experiment,
            &Scale {
                quick,
                runs: None,
                episodes: None,
                overrides: experiments::Overrides::default(),
            },
        )?;
        let s = summary::write_summary(dir, &plan, quick, seed)?;
        figures::learning_curves(dir, &plan)?;
        print_summary(&s);
    }
    if !any {
        bail!(
            "no experiment directories (table1, table2, table4) in {}",
            dir.display()
        );
    }
    Ok(())
}
