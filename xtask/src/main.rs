//! `cargo xtask`: the project's command line. It is glue: argument parsing, seeds, parallel
//! runs, files, progress bars, tables and figures; the learning lives in the library crates.
//! Only this crate touches files and the terminal.

mod benchmark;
mod claims;
mod cluster;
mod experiments;
mod figures;
mod lock;
mod pictures;
mod plots;
mod replay;
mod resume;
mod store;
mod study;
mod summary;
mod sweep;
mod test_suite;
mod tune;

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::{Parser, Subcommand, ValueEnum};
use indicatif::{MultiProgress, ProgressBar, ProgressStyle};
use rayon::prelude::*;

use bench_tasks::experiments::{Experiment, PAPER_RUNS, Profile, SEALED_MASTER_SEED};
use experiments::{ExperimentPlan, Scale};
use resume::Found;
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

/// Where runs go and how they are computed: shared by every command that computes runs
/// (`reproduce`, `sweep`, `tune`).
#[derive(clap::Args, Clone, Debug)]
pub(crate) struct OutputArgs {
    /// Master seed: run i of an experiment draws its seed from it and i.
    #[arg(long, default_value_t = 2026)]
    pub seed: u64,
    /// Threads for the runs (results do not depend on it; default: SLURM_CPUS_PER_TASK in a
    /// Slurm job that sets it, otherwise every core; at most the CPUs this process may use).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Output directory.
    #[arg(long, default_value = "results")]
    pub out: PathBuf,
    /// Run only share I of N of the runs (for a cluster job array), e.g. 2/4 (default: in a
    /// Slurm array task, the task's share of the array; otherwise every run).
    #[arg(long)]
    pub shard: Option<Shard>,
    /// Run on the sealed master seed of docs/protocol.md (`SEALED_MASTER_SEED`, 2028), which
    /// is refused without this flag; only from a clean working tree.
    #[arg(long)]
    pub sealed: bool,
}

/// The settings every method starts from: a profile and the overrides on top of it. Shared
/// by `reproduce`, `sweep`, and by `report` and `claims`, which check the run files against
/// the plan these give.
#[derive(clap::Args, Clone, Debug)]
pub(crate) struct SettingsArgs {
    /// Replace every method's step size alpha (use a separate --out).
    #[arg(long)]
    alpha: Option<f64>,
    /// Replace every method's discount gamma (use a separate --out).
    #[arg(long)]
    gamma: Option<f64>,
    /// Replace every method's regulariser delta (use a separate --out).
    #[arg(long)]
    delta: Option<f64>,
    /// The protocol every method starts from: tuned (the faithful protocol with each method's
    /// tuned step rule, alpha, eps and delta), faithful (Fisher-normalised steps of alpha =
    /// 0.3, delta per sample, Table 4 made fair) or first-reproduction (Euclidean-normalised
    /// steps of length 8, absolute delta = 1000); the overrides below apply on top of it.
    #[arg(long, default_value = "tuned", value_parser = parse_profile)]
    profile: Profile,
    /// Replace every method's step rule, keeping its alpha (an ablation; separate --out).
    #[arg(long, value_enum)]
    step: Option<experiments::StepRule>,
    /// Replace the damping eps of the Fisher-normalised or capped step (separate --out).
    #[arg(long)]
    damping: Option<f64>,
    /// Replace the Fisher length cap of the capped step (default where `--step capped`
    /// switches to it: 1; separate --out).
    #[arg(long)]
    cap: Option<f64>,
    /// Replace how delta scales with the samples in A (an ablation; separate --out).
    #[arg(long, value_enum)]
    delta_scale: Option<experiments::DeltaRule>,
    /// off-NAC's critic with rho = 1 for every stored step: off-NAC without its importance
    /// weights (an ablation; separate --out).
    #[arg(long)]
    unit_weights: bool,
    /// Replace the physics solver's iterations per step (default 1; 4, the earlier default,
    /// is about 1.8 times as slow, see docs/simulator.md; separate --out).
    #[arg(long)]
    solver_iterations: Option<usize>,
}

impl SettingsArgs {
    /// The overrides given.
    pub(crate) fn overrides(&self) -> experiments::Overrides {
        experiments::Overrides {
            alpha: self.alpha,
            gamma: self.gamma,
            delta: self.delta,
            step: self.step,
            damping: self.damping,
            cap: self.cap,
            delta_scale: self.delta_scale,
            unit_weights: self.unit_weights,
            solver_iterations: self.solver_iterations,
        }
    }

    /// The profile.
    pub(crate) fn profile(&self) -> Profile {
        self.profile
    }
}

#[derive(clap::Args, Clone, Debug)]
struct RunArgs {
    /// Runs per method (default: the catalogue's; quick: 3).
    #[arg(long)]
    runs: Option<usize>,
    /// Learning episodes per run (default: the paper's; quick: far fewer).
    #[arg(long)]
    episodes: Option<usize>,
    #[command(flatten)]
    output: OutputArgs,
    /// The quick form: fewer runs and episodes, labelled as quick everywhere.
    #[arg(long)]
    quick: bool,
    #[command(flatten)]
    settings: SettingsArgs,
    /// Recompute the runs whose files differ from the plan (other settings, seeds or code
    /// revision) instead of stopping.
    #[arg(long)]
    recompute: bool,
    /// Reuse run files that differ from the plan only in their code revision (when the change
    /// since is known not to alter results).
    #[arg(long)]
    any_revision: bool,
}

#[derive(Subcommand)]
enum Command {
    /// Run every test of the project: Rust, the downstream crates, Python, the browser and
    /// Slurm, in that order (or only the stages named). This is the README's test command;
    /// `.ci/run` runs it.
    Test {
        /// Stages to run (default: all, in order).
        #[arg(value_enum)]
        stages: Vec<test_suite::Stage>,
    },
    /// Run the paper's experiments and write tables and figures.
    Reproduce {
        /// Which experiment.
        #[arg(value_enum, default_value_t = Which::All)]
        which: Which,
        #[command(flatten)]
        args: RunArgs,
    },
    /// Merge whatever runs are in DIR into the summaries and figures.
    /// The run files must be those of the plan the settings flags give (the same check as
    /// `reproduce`'s): give the flags the runs were made with.
    Report {
        /// The output directory of earlier `reproduce` calls.
        dir: PathBuf,
        /// The master seed the runs must have (default: the one recorded in the run files,
        /// which must agree).
        #[arg(long)]
        seed: Option<u64>,
        #[command(flatten)]
        settings: SettingsArgs,
        /// Merge runs computed by different code revisions (when the changes between them
        /// are known not to alter results).
        #[arg(long)]
        any_revision: bool,
    },
    /// The studies of docs/protocol.md: off-NAC's store size K and iterations M (reuse), or
    /// the flat policy's step on Table 4's task (mechanism).
    Study {
        /// Which study.
        #[arg(value_enum)]
        which: study::Which,
        #[command(flatten)]
        args: RunArgs,
    },
    /// Write the per-run table (`runs.csv`, one row per run) of every study directory under
    /// DIR (for example a tuning's `OUT/tune/table1-training`), from its checked run files.
    Table {
        /// A directory of `reproduce`, `tune`, `sweep` or `study` output.
        dir: PathBuf,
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
    /// Off-NAC against the methods a user would use instead (on-NAC, REINFORCE, GPOMDP, eNAC,
    /// CMA-ES, MushroomRL's and Stable-Baselines3's) on Gymnasium's standard tasks and the
    /// crank course, in environment steps (docs/benchmarks.md).
    Benchmark(benchmark::BenchmarkArgs),
}

fn main() -> Result<()> {
    let cli = Cli::parse();
    match cli.command {
        Command::Test { stages } => test_suite::run(&stages),
        Command::Reproduce { which, args } => reproduce(which, &args),
        Command::Report {
            dir,
            seed,
            settings,
            any_revision,
        } => report(&dir, seed, &settings, any_revision),
        Command::Sweep { args } => sweep::sweep(&context_of(&args)?, &scale_of(&args)?),
        Command::Table { dir } => store::write_tables(&dir),
        Command::Study { which, args } => study::run(&context_of(&args)?, which, &scale_of(&args)?),
        Command::Pictures { out, seed, steps } => pictures::paper_pictures(&out, seed, steps),
        Command::Replay(args) => replay::run(&args),
        Command::Tune(args) => tune::run(&args),
        Command::Claims(args) => claims::run(&args),
        Command::Benchmark(args) => benchmark::run(&args),
    }
}

fn parse_profile(name: &str) -> Result<Profile> {
    Profile::from_name(name).ok_or_else(|| {
        let names: Vec<&str> = Profile::ALL.iter().map(|p| p.name()).collect();
        anyhow::anyhow!("unknown profile {name}: {}", names.join(" or "))
    })
}

fn scale_of(args: &RunArgs) -> Result<Scale> {
    let scale = Scale {
        quick: args.quick,
        runs: args.runs,
        episodes: args.episodes,
        profile: args.settings.profile,
        overrides: args.settings.overrides(),
    };
    Ok(scale)
}

/// Where and how runs are computed: the command line's checks, done before any work.
pub(crate) struct RunContext {
    /// The output directory (exists and is writable).
    pub out: PathBuf,
    /// The master seed.
    pub master_seed: u64,
    /// Worker threads (at least 1).
    pub jobs: usize,
    /// The share of the runs.
    pub shard: Shard,
    /// The code revision, read once at the start.
    pub revision: String,
    /// Recompute runs whose files differ from the plan.
    pub recompute: bool,
    /// Reuse files that differ only in their revision.
    pub any_revision: bool,
}

/// The command line's checks, before any work. Inside a Slurm array task, the share comes
/// from the task's variables when `--shard` is absent and the threads from
/// `SLURM_CPUS_PER_TASK` when `--jobs` is (`cluster`); what was taken from Slurm is printed
/// as the first line of output.
fn context_of(args: &RunArgs) -> Result<RunContext> {
    context(&args.output, args.recompute, args.any_revision)
}

/// The checks of a command that computes runs (`reproduce`, `sweep`, `tune`): at least one
/// job, the share (from `--shard` or a Slurm array task), a writable output directory, the
/// code revision.
pub(crate) fn context(
    output: &OutputArgs,
    recompute: bool,
    any_revision: bool,
) -> Result<RunContext> {
    let OutputArgs {
        seed: master_seed,
        jobs,
        ref out,
        shard,
        sealed,
    } = *output;
    check_sealed(master_seed, sealed, &summary::git_revision())?;
    let env = cluster::process_environment;
    let mut from_slurm = Vec::new();
    let cpus = std::thread::available_parallelism().map_or(1, |n| n.get());
    let jobs = match jobs {
        Some(0) => bail!("--jobs 0: at least one job is needed"),
        Some(n) if n > cpus => {
            println!(
                "--jobs {n} is more than the {cpus} CPUs this process may use: running {cpus} jobs (the results do not depend on it)"
            );
            cpus
        }
        Some(n) => n,
        None => match cluster::cpus_per_task(env)? {
            Some(n) => {
                from_slurm.push(format!("{n} jobs from SLURM_CPUS_PER_TASK"));
                n
            }
            None => cpus,
        },
    };
    let shard = match shard {
        Some(shard) => shard,
        None => match cluster::array_share(env)? {
            Some(share) => {
                from_slurm.insert(0, share.to_string());
                share.shard
            }
            None => Shard::ALL,
        },
    };
    check_writable(out)?;
    if !from_slurm.is_empty() {
        println!("{}", from_slurm.join("; "));
    }
    Ok(RunContext {
        out: out.clone(),
        master_seed,
        jobs,
        shard,
        revision: summary::git_revision(),
        recompute,
        any_revision,
    })
}

/// The guard of the sealed seed set: master seed `SEALED_MASTER_SEED` only with `--sealed`,
/// `--sealed` only with that seed, and only by a clean committed revision (`revision` without
/// `-dirty`), so that no sealed run is computed by accident or by code that is not on record.
fn check_sealed(master_seed: u64, sealed: bool, revision: &str) -> Result<()> {
    check_sealed_seed(
        SEALED_MASTER_SEED,
        "docs/protocol.md",
        master_seed,
        sealed,
        revision,
    )
}

/// The guard of a sealed seed set `sealed_seed` (of the protocol `protocol`), as
/// [`check_sealed`] describes.
pub(crate) fn check_sealed_seed(
    sealed_seed: u64,
    protocol: &str,
    master_seed: u64,
    sealed: bool,
    revision: &str,
) -> Result<()> {
    match (master_seed == sealed_seed, sealed) {
        (true, false) => bail!(
            "master seed {sealed_seed} is the sealed seed set of {protocol}, used once for the verdicts: give --sealed to run on it"
        ),
        (false, true) => {
            bail!("--sealed runs on the sealed master seed {sealed_seed} only, not {master_seed}")
        }
        (true, true) if revision.ends_with("-dirty") || revision == "unknown" => bail!(
            "the sealed runs must be computed by a clean committed revision; the working tree is {revision}: commit first"
        ),
        _ => Ok(()),
    }
}

/// Creates `out` and writes and removes a probe file in it, so that an unwritable output
/// directory stops the command before any run is computed.
fn check_writable(out: &Path) -> Result<()> {
    // Named by process, so that shards starting at once in one folder do not remove each
    // other's probe.
    let probe = out.join(format!(
        ".write-probe-{}-{}",
        store::host_name(),
        std::process::id()
    ));
    store::write_atomic(&probe, b"probe")
        .with_context(|| format!("the output directory {} is not writable", out.display()))?;
    std::fs::remove_file(&probe).with_context(|| format!("removing {}", probe.display()))?;
    Ok(())
}

fn reproduce(which: Which, args: &RunArgs) -> Result<()> {
    let started = Instant::now();
    let scale = scale_of(args)?;
    let ctx = context_of(args)?;
    let shard = ctx.shard;
    let out = &ctx.out;
    let seed = ctx.master_seed;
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
        out.display(),
        ctx.jobs,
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
    run_plans(&ctx, &plans)?;
    for plan in &plans {
        let s = summary::write_summary(out, plan, seed)?;
        // The shares of an array finish at about the same time and would draw the same
        // figures at once; `report` draws them when every share is done.
        if shard == Shard::ALL {
            figures::learning_curves(out, plan)?;
            figures::comparison_curves(out, plan, seed)?;
        }
        print_summary(&s);
    }
    if shard != Shard::ALL {
        println!(
            "share {}/{} done; `report {}` draws the figures once every share is done",
            shard.index,
            shard.count,
            out.display()
        );
    }
    if matches!(which, Which::Figures | Which::All) && shard == Shard::ALL {
        pictures::best_policy_pictures(out, &plans[0])?;
    }
    println!(
        "done in {:.1} s; results in {}",
        started.elapsed().as_secs_f64(),
        out.display()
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
            m.summary.successes,
            m.summary.runs,
            m.summary
                .mean_first_pass
                .map_or("-".into(), |x| format!("{x:.1}")),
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
/// First it inspects what the output folder holds: files that match the plan are reused,
/// unreadable ones moved aside and recomputed, stale temporary files removed, and files of
/// another plan stop the command (or, with `--recompute`, are recomputed).
pub(crate) fn run_plans(ctx: &RunContext, plans: &[ExperimentPlan]) -> Result<()> {
    let out = &ctx.out;
    let _lock = lock::acquire(out, &plan_digest(ctx, plans)?, ctx.shard)?;
    for plan in plans {
        if (0..plan.runs).all(|run| !ctx.shard.contains(run)) {
            println!(
                "{}: share {}/{} holds no run: the plan has {} runs per method, and share I of N takes the runs i with i mod N = I - 1",
                plan.name, ctx.shard.index, ctx.shard.count, plan.runs
            );
        }
    }
    let stale = resume::remove_stale_temporaries(out)?;
    if stale > 0 {
        println!("removed {stale} temporary files of earlier processes that stopped");
    }
    let multi = MultiProgress::new();
    let style = ProgressStyle::with_template(
        "{prefix:>8} [{bar:40}] {pos}/{len} episodes {msg} ({elapsed}, eta {eta})",
    )
    .context("progress bar template")?
    .progress_chars("=> ");
    let mut work = Vec::new();
    let mut bars = Vec::new();
    let mut differing = Vec::new();
    for (p, plan) in plans.iter().enumerate() {
        let mut todo = 0u64;
        let mut skipped = 0usize;
        for m in &plan.methods {
            for run in 0..plan.runs {
                if !ctx.shard.contains(run) {
                    continue;
                }
                let expected = experiments::expected(plan, m, run, ctx.master_seed, &ctx.revision)?;
                let path = store::run_path(out, plan.name, &m.name, run);
                match resume::inspect(&path, &expected, ctx.any_revision) {
                    Found::Reuse(record) => {
                        // The CSV is derived from the JSON: written again where it is
                        // missing or differs.
                        match store::ensure_csv(&path, &record)? {
                            store::CsvState::Matches => {}
                            store::CsvState::Written => println!(
                                "{}: the CSV was missing; written from the run file",
                                path.display()
                            ),
                            store::CsvState::Rewritten => println!(
                                "{}: the CSV differed from the run file (damaged or edited); rewritten from it",
                                path.display()
                            ),
                        }
                        skipped += 1;
                        continue;
                    }
                    Found::Missing => {}
                    Found::Unreadable(why) => {
                        let aside = resume::move_aside(&path)?;
                        println!(
                            "{}: unreadable ({why}); moved aside to {} and recomputed",
                            path.display(),
                            aside.display()
                        );
                    }
                    Found::Differs(d) if !ctx.recompute => {
                        differing.push(format!("{}: {}", path.display(), d.join("; ")));
                        continue;
                    }
                    Found::Differs(_) => {}
                }
                todo += plan.episodes as u64;
                work.push((p, m, expected));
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
    if !differing.is_empty() {
        for bar in &bars {
            bar.finish_and_clear();
        }
        bail!(
            "{} run files in {} were computed by another plan:\n{}\nUse another --out, --recompute to recompute them, or --any-revision if only the code revision differs and the change is known not to alter results",
            differing.len(),
            out.display(),
            differing.join("\n")
        );
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(ctx.jobs)
        .build()
        .context("building the thread pool")?;
    let results: Vec<Result<()>> = pool.install(|| {
        work.par_iter()
            .map(|(p, method, expected)| {
                let plan = &plans[*p];
                let bar = &bars[*p];
                let (name, run) = (method.name.as_str(), expected.run);
                let clock = Instant::now();
                let record =
                    experiments::run_one(method, plan.episodes, expected.clone(), &|| bar.inc(1))
                        .with_context(|| format!("{} {name} run {run}", plan.name))?;
                let timing = store::Timing {
                    seconds: clock.elapsed().as_secs_f64(),
                    jobs: ctx.jobs,
                };
                store::save_run(out, &record, &timing)?;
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

/// The digest of what `plans` compute at `ctx`: every method's name and settings, the scale,
/// the master seed and the code revision (not the share: the shares of one plan agree).
fn plan_digest(ctx: &RunContext, plans: &[ExperimentPlan]) -> Result<String> {
    use sha2::{Digest, Sha256};
    let mut hasher = Sha256::new();
    hasher.update(ctx.master_seed.to_le_bytes());
    hasher.update(ctx.revision.as_bytes());
    for plan in plans {
        hasher.update(plan.name.as_bytes());
        hasher.update(plan.runs.to_le_bytes());
        hasher.update(plan.episodes.to_le_bytes());
        hasher.update([u8::from(plan.quick)]);
        for m in &plan.methods {
            hasher.update(m.name.as_bytes());
            hasher.update(serde_json::to_vec(&m.settings)?);
        }
    }
    Ok(hasher
        .finalize()
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect())
}

fn report(
    dir: &Path,
    seed: Option<u64>,
    settings: &SettingsArgs,
    any_revision: bool,
) -> Result<()> {
    if !dir.is_dir() {
        bail!("{} is not a directory of results", dir.display());
    }
    let mut any = false;
    for experiment in Experiment::ALL {
        if !dir.join(experiment.name()).is_dir() {
            continue;
        }
        any = true;
        let (plan, master_seed) = experiments::plan_from_files(
            dir,
            experiment,
            seed,
            settings.profile(),
            settings.overrides(),
            any_revision,
        )?;
        let s = summary::write_summary(dir, &plan, master_seed)?;
        figures::learning_curves(dir, &plan)?;
        figures::comparison_curves(dir, &plan, master_seed)?;
        print_summary(&s);
    }
    if !any {
        bail!(
            "no experiment directories ({}) in {}",
            Experiment::ALL.map(Experiment::name).join(", "),
            dir.display()
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_sealed_seed_needs_the_flag_and_a_clean_tree() {
        let e = check_sealed(SEALED_MASTER_SEED, false, "abc").unwrap_err();
        assert!(e.to_string().contains("give --sealed"), "{e}");
        let e = check_sealed(2026, true, "abc").unwrap_err();
        assert!(
            e.to_string().contains("sealed master seed 2028 only"),
            "{e}"
        );
        for revision in ["abc-dirty", "unknown"] {
            let e = check_sealed(SEALED_MASTER_SEED, true, revision).unwrap_err();
            assert!(e.to_string().contains("clean committed revision"), "{e}");
        }
        check_sealed(SEALED_MASTER_SEED, true, "abc").unwrap();
        check_sealed(2026, false, "abc-dirty").unwrap();
        check_sealed(2027, false, "abc").unwrap();
    }
}
