//! `cargo xtask tune`: choose each method's learning constants with the same budget, on
//! training seeds, by successive halving over a declared grid; then run the chosen constants
//! on held-out seeds.
//!
//! The protocol's rules are the library's (`bench_tasks::experiments::scoring`): the grid's
//! values and order (`GridAxes`; alpha of the Fisher-normalised step times its damping eps
//! times delta per sample, on top of the `faithful` profile; `--alphas`, `--dampings` and
//! `--deltas` choose sub-grids), the schedule (`Halving`: round r runs every surviving
//! candidate on the training runs 0..R_0 2^r, reusing the runs of earlier rounds, then keeps
//! the better half), the score and the ranking (`TrainingScore`, `rank`: successes, the
//! paper's test and the one definition, then the mean episode of the first pass with a run
//! without a pass counted as the episode budget, then the final reward, then the place in the
//! grid). Runs whose leaf coefficients Theta (or the flat policy's theta) exceeded
//! `THETA_BOUND` are reported (runaway), not ranked on. The grid and the schedule are the
//! same for every method, so every method spends exactly the same number of learning
//! episodes. `--protocol` takes the pre-registered grid, in which the step rule is an axis
//! (`protocol_axes`), and budget of `docs/protocol.md`.
//! This file holds the command line, the step rule of the candidates, the run files and the
//! records.
//!
//! Training runs draw their seeds from `TUNE_SEED_STREAM`, the held-out runs from the
//! experiment's own stream (the seeds `reproduce` uses), so the choice never sees them. Runs
//! are the ordinary run files, under `OUT/tune/EXPERIMENT/`; `--shard I/N` runs share I of
//! each round's missing runs, and a round whose runs are not all there yet (other shards
//! still running) stops the command until it is called again. `tune.json` and `tune.md`
//! record the grid, every round's scores, the choice and the held-out results.

use std::path::Path;

use anyhow::{Context, Result, bail};
use bench_tasks::experiments::scoring::{
    self, GRID_CAPS, GridAxes, Halving, IntervalSummary, Runaway, THETA_BOUND, TUNING_PROFILE,
    TrainingScore,
};
use bench_tasks::experiments::{
    Experiment, FigureRun, Method, MethodSettings, PolicyForm, Profile, TUNE_SEED_STREAM, record,
};
use bench_tasks::statistics::{Bootstrap, Interval};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use crate::experiments::{ExperimentPlan, MethodPlan, StepRule};
use crate::store::{RunRecord, load_runs, write_atomic};
use crate::summary::git_revision;

/// Arguments of `cargo xtask tune`.
#[derive(clap::Args, Clone, Debug)]
pub struct TuneArgs {
    /// The experiment whose methods are tuned: table1, table2 or table4.
    #[arg(value_parser = parse_experiment)]
    experiment: Experiment,
    /// Training runs per candidate in the first round (doubled every round).
    #[arg(long, default_value_t = 2)]
    runs: usize,
    /// Rounds of successive halving.
    #[arg(long, default_value_t = 3)]
    rounds: usize,
    /// Learning episodes per training run (default: the experiment's).
    #[arg(long)]
    episodes: Option<usize>,
    /// Learning episodes per held-out run (default: the experiment's, or the quick count):
    /// training may use shorter runs, the chosen constants are judged at the full length.
    #[arg(long)]
    held_out_episodes: Option<usize>,
    /// Held-out runs per method with the chosen constants (default 10, quick 3; 0: none).
    #[arg(long)]
    held_out: Option<usize>,
    /// The quick form: one first-round run, two rounds, the quick episode count, 3 held-out
    /// runs (unless given).
    #[arg(long)]
    quick: bool,
    /// The master seed, the threads, the output directory (the runs go to
    /// OUT/tune/EXPERIMENT/) and the share of each round's runs.
    #[command(flatten)]
    output: crate::OutputArgs,
    /// The grid's alphas (comma-separated; default: `GRID_ALPHAS`).
    #[arg(long, value_delimiter = ',', num_args = 1..)]
    alphas: Vec<f64>,
    /// The step rule of every candidate: the Fisher-normalised step (default), the plain step
    /// capped in Fisher length, or the plain or Euclidean-normalised one, which have no
    /// damping (then --dampings must not be given).
    #[arg(long, value_enum, default_value = "fisher")]
    step: StepRule,
    /// The grid's dampings eps (comma-separated; default: `GRID_DAMPINGS`).
    #[arg(long, visible_alias = "damping", value_delimiter = ',', num_args = 1..)]
    dampings: Vec<f64>,
    /// The grid's Fisher length caps of the capped step (comma-separated; default:
    /// `GRID_CAPS`; only with --step capped).
    #[arg(long, visible_alias = "cap", value_delimiter = ',', num_args = 1..)]
    caps: Vec<f64>,
    /// The grid's deltas per sample (comma-separated; default: `GRID_DELTAS`).
    #[arg(long, value_delimiter = ',', num_args = 1..)]
    deltas: Vec<f64>,
    /// The pre-registered protocol's tuning (`docs/protocol.md`): its grid, whose step rule
    /// is an axis (`protocol_axes`), and its budget (`PROTOCOL_FIRST_RUNS` first-round runs,
    /// `PROTOCOL_ROUNDS` rounds, the experiment's training episodes, no held-out runs:
    /// the sealed seeds judge the choice). Refused beside the grid and budget flags.
    #[arg(long, conflicts_with_all = ["runs", "rounds", "episodes", "held_out", "held_out_episodes", "quick", "alphas", "step", "dampings", "caps", "deltas"])]
    protocol: bool,
}

/// The protocol's training runs per candidate in round 0.
pub const PROTOCOL_FIRST_RUNS: usize = 4;
/// The protocol's rounds of halving.
pub const PROTOCOL_ROUNDS: usize = 3;

/// The protocol's training episodes per run of `experiment` (those of the earlier tunings:
/// Table 1 150, Table 2 300, Table 4 100).
pub fn protocol_episodes(experiment: Experiment) -> usize {
    match experiment {
        Experiment::Table1 => 150,
        Experiment::Table2 => 300,
        Experiment::Table4 => 100,
    }
}

/// The protocol's grid of `experiment`, one sub-grid per step rule (the rule is an axis, so
/// each method chooses its own): for Tables 1 and 2 the Fisher-normalised step over alpha
/// {0.3, 1, 3} x eps {1e-4, 1e-2} x delta {0.01, 0.1} and the plain step over alpha {1e4,
/// 3e4, 1e5} at delta 0.01 (15 candidates); for Table 4 the Fisher-normalised step over alpha
/// {0.1, 0.3} x eps {1e-2, 1e-1} at delta 0.01 and the plain step over alpha {3e3, 1e4, 3e4,
/// 1e5} at delta 0.01 (8 candidates). `docs/protocol.md` lists the same grids.
pub fn protocol_axes(experiment: Experiment) -> Vec<Axes> {
    let axes = |step, alphas: &[f64], dampings: &[f64], deltas: &[f64]| Axes {
        step,
        values: GridAxes {
            alphas: alphas.to_vec(),
            dampings: dampings.to_vec(),
            caps: vec![0.0],
            deltas: deltas.to_vec(),
        },
    };
    match experiment {
        Experiment::Table1 | Experiment::Table2 => vec![
            axes(
                StepRule::Fisher,
                &[0.3, 1.0, 3.0],
                &[1e-4, 1e-2],
                &[0.01, 0.1],
            ),
            axes(StepRule::Plain, &[1e4, 3e4, 1e5], &[0.0], &[0.01]),
        ],
        Experiment::Table4 => vec![
            axes(StepRule::Fisher, &[0.1, 0.3], &[1e-2, 1e-1], &[0.01]),
            axes(StepRule::Plain, &[3e3, 1e4, 3e4, 1e5], &[0.0], &[0.01]),
        ],
    }
}

/// The line of `tune.md` (and of `docs/protocol.md`) that states a grid.
pub fn grid_line(axes: &[Axes]) -> String {
    axes.iter()
        .map(|a| {
            let mut parts = vec![format!("alpha in {:?}", a.values.alphas)];
            if a.step == StepRule::Capped {
                parts.push(format!("Fisher length cap in {:?}", a.values.caps));
            }
            if a.step.has_damping() {
                parts.push(format!("damping eps in {:?}", a.values.dampings));
            }
            parts.push(format!("delta per sample in {:?}", a.values.deltas));
            format!("{} step: {}", a.step.name(), parts.join(" x "))
        })
        .collect::<Vec<_>>()
        .join("; ")
}

/// The axes of a grid: the step rule of every candidate, and the library's values
/// ([`GridAxes`]: every alpha with every cap with every damping with every delta).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Axes {
    /// The step rule of every candidate.
    pub step: StepRule,
    /// The values; a rule without a damping or a cap has the placeholder 0 on that axis.
    #[serde(flatten)]
    pub values: GridAxes,
}

impl Axes {
    /// The declared grid: the Fisher-normalised step over [`GridAxes::declared`].
    pub fn declared() -> Axes {
        Axes {
            step: StepRule::Fisher,
            values: GridAxes::declared(),
        }
    }

    /// The command line's axes, each defaulting to the declared one; every value must be
    /// finite and positive (alpha, delta) or non-negative (eps), and appear once.
    fn from_args(args: &TuneArgs) -> Result<Axes> {
        let declared = Axes::declared();
        let pick = |given: &[f64], default: Vec<f64>, what: &str, zero_ok: bool| {
            let values = if given.is_empty() {
                default
            } else {
                given.to_vec()
            };
            for (i, &v) in values.iter().enumerate() {
                let ok = v.is_finite() && (v > 0.0 || (zero_ok && v == 0.0));
                if !ok {
                    bail!(
                        "--{what}: {v} is not a finite {} number",
                        if zero_ok { "non-negative" } else { "positive" }
                    );
                }
                if values[..i].contains(&v) {
                    bail!("--{what}: {v} is given twice");
                }
            }
            Ok(values)
        };
        // An axis only some rules have: its values where the rule has it, otherwise one
        // placeholder 0, and refused when given for a rule without it.
        let axis_of_some_rules = |applies: bool,
                                  given: &[f64],
                                  default: Vec<f64>,
                                  what: &str,
                                  zero_ok: bool,
                                  rules: &str| {
            if applies {
                pick(given, default, what, zero_ok)
            } else if given.is_empty() {
                Ok(vec![0.0])
            } else {
                bail!(
                    "--{what} applies to {rules} only, not to --step {}",
                    args.step.name()
                )
            }
        };
        let dampings = axis_of_some_rules(
            args.step.has_damping(),
            &args.dampings,
            declared.values.dampings,
            "dampings",
            true,
            "the Fisher-normalised and capped steps",
        )?;
        let caps = axis_of_some_rules(
            args.step == StepRule::Capped,
            &args.caps,
            GRID_CAPS.to_vec(),
            "caps",
            false,
            "the capped step",
        )?;
        Ok(Axes {
            step: args.step,
            values: GridAxes {
                alphas: pick(&args.alphas, declared.values.alphas, "alphas", false)?,
                dampings,
                caps,
                deltas: pick(&args.deltas, declared.values.deltas, "deltas", false)?,
            },
        })
    }
}

fn parse_experiment(name: &str) -> Result<Experiment> {
    Experiment::from_name(name)
        .ok_or_else(|| anyhow::anyhow!("unknown experiment {name}: table1, table2 or table4"))
}

/// One point of the grid.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, serde::Deserialize)]
pub struct Candidate {
    /// The step rule (the Fisher-normalised step in records that predate the choice).
    #[serde(default)]
    pub step: StepRule,
    /// alpha of the Fisher-normalised step.
    pub alpha: f64,
    /// delta per sample.
    pub delta: f64,
    /// eps, the damping of the Fisher-normalised or capped step (0 and unused for the other
    /// rules).
    pub damping: f64,
    /// The Fisher length cap of the capped step (0 and unused for the other rules, and in
    /// records that predate the rule).
    #[serde(default)]
    pub cap: f64,
}

impl Candidate {
    /// The grid of `axes`, in the library's declared order (the last tie-breaker): alpha
    /// outermost, then the cap, then eps, then delta ([`GridAxes::points`]).
    pub fn grid(axes: &Axes) -> Vec<Candidate> {
        axes.values
            .points()
            .into_iter()
            .map(|p| Candidate {
                step: axes.step,
                alpha: p.alpha,
                delta: p.delta,
                damping: p.damping,
                cap: p.cap,
            })
            .collect()
    }

    /// The run directory's name of `method` at this point: the method's name and the
    /// [`variant`](Candidate::variant) label.
    pub fn name(&self, method: Method) -> String {
        record::method_dir(method, Some(&self.variant()))
    }

    /// The variant label of this point (the Fisher step's labels carry no rule, the others'
    /// do).
    pub fn variant(&self) -> String {
        match self.step {
            StepRule::Fisher => format!(
                "alpha{}_delta{}_eps{}",
                self.alpha, self.delta, self.damping
            ),
            StepRule::Capped => format!(
                "capped_alpha{}_cap{}_delta{}_eps{}",
                self.alpha, self.cap, self.delta, self.damping
            ),
            rule => format!("{}_alpha{}_delta{}", rule.name(), self.alpha, self.delta),
        }
    }

    /// alpha as the tables show it (with the cap of the capped step).
    fn alpha_label(&self) -> String {
        match self.step {
            StepRule::Capped => format!("{} (cap {})", self.alpha, self.cap),
            _ => self.alpha.to_string(),
        }
    }

    /// eps as the tables show it ("-" for a rule without damping).
    fn damping_label(&self) -> String {
        if self.step.has_damping() {
            self.damping.to_string()
        } else {
            "-".to_string()
        }
    }

    /// The settings of `method` at this point ([`scoring::tuning_settings`]).
    pub fn settings(&self, method: Method) -> MethodSettings {
        scoring::tuning_settings(
            method,
            self.step.step_size(self.alpha, self.damping, self.cap),
            self.delta,
        )
    }
}

/// A candidate's training runs in one round.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Score {
    /// The candidate.
    pub candidate: Candidate,
    /// The library's score of its runs (successes counted as stable successes).
    #[serde(flatten)]
    pub score: TrainingScore,
    /// Whether it goes on to the next round (or, in the last round, is the choice).
    pub kept: bool,
}

/// One round of one method.
#[derive(Debug, Clone, Serialize)]
pub struct Round {
    /// Round r, from 0.
    pub round: usize,
    /// Training runs per candidate.
    pub runs: usize,
    /// Every candidate still in, ranked best first.
    pub scores: Vec<Score>,
}

/// The chosen constants of a method on the held-out runs.
#[derive(Debug, Clone, Serialize)]
pub struct HeldOut {
    /// Successes (as tested: the runaway guard is the training's only), the success rate's
    /// Wilson interval and the first pass's bootstrap intervals.
    #[serde(flatten)]
    pub results: IntervalSummary,
    /// Runs whose coefficients exceeded [`THETA_BOUND`] (their test counts as it came out).
    pub runaway: usize,
    /// The largest |Theta| over every run and episode (`None`: the 4-parameter policy).
    pub max_theta: Option<f64>,
}

/// The record of a tuning of one method.
#[derive(Debug, Clone, Serialize)]
pub struct MethodTuning {
    /// The method.
    pub method: Method,
    /// The rounds so far.
    pub rounds: Vec<Round>,
    /// The choice, once the last round is complete.
    pub choice: Option<Candidate>,
    /// The choice on held-out seeds, once run.
    pub held_out: Option<HeldOut>,
}

/// `tune.json`.
#[derive(Debug, Clone, Serialize)]
pub struct TuneRecord {
    /// The experiment.
    pub experiment: Experiment,
    /// The profile the grid modifies.
    pub profile: Profile,
    /// The grid's axes: one sub-grid per step rule.
    pub axes: Vec<Axes>,
    /// Whether the grid and budget are the pre-registered protocol's.
    pub protocol: bool,
    /// The declared grid.
    pub grid: Vec<Candidate>,
    /// Training runs per candidate in round 0.
    pub first_round_runs: usize,
    /// Rounds.
    pub rounds: usize,
    /// Learning episodes per training run.
    pub episodes: usize,
    /// Learning episodes per held-out run.
    pub held_out_episodes: usize,
    /// Learning episodes every method spends on training runs (the same for all).
    pub budget_episodes: usize,
    /// Master seed.
    pub master_seed: u64,
    /// The git revision.
    pub git_revision: String,
    /// The simulator's parameters every run of the tuning used (the same for every method
    /// and candidate). Records written before it was recorded lack it; their physics only
    /// their revision tells.
    pub physics: cpg_snake::SnakeParams,
    /// Each method's rounds, choice and held-out result.
    pub methods: Vec<MethodTuning>,
}

/// Runs (or resumes) the tuning.
pub fn run(args: &TuneArgs) -> Result<()> {
    if args.output.sealed {
        bail!(
            "the tuning runs on training seeds only; the sealed seed set judges its choice afterwards (docs/protocol.md)"
        );
    }
    let experiment = args.experiment;
    let episodes = if args.protocol {
        protocol_episodes(experiment)
    } else {
        args.episodes.unwrap_or(if args.quick {
            experiment.quick_scale().episodes
        } else {
            experiment.full_scale().episodes
        })
    };
    let (first_runs, rounds) = if args.protocol {
        (PROTOCOL_FIRST_RUNS, PROTOCOL_ROUNDS)
    } else if args.quick {
        (1, 2)
    } else {
        (args.runs, args.rounds)
    };
    let held_out = if args.protocol {
        0
    } else {
        args.held_out.unwrap_or(if args.quick { 3 } else { 10 })
    };
    let held_out_episodes = args.held_out_episodes.unwrap_or(if args.quick {
        experiment.quick_scale().episodes
    } else {
        experiment.full_scale().episodes
    });
    if first_runs == 0 || rounds == 0 || episodes == 0 || held_out_episodes == 0 {
        bail!("--runs, --rounds, --episodes and --held-out-episodes must be at least 1");
    }
    let axes = if args.protocol {
        protocol_axes(experiment)
    } else {
        vec![Axes::from_args(args)?]
    };
    let ctx = crate::context(
        &crate::OutputArgs {
            out: args.output.out.join("tune"),
            ..args.output.clone()
        },
        false,
        false,
    )?;
    let out = ctx.out.clone();
    let grid: Vec<Candidate> = axes.iter().flat_map(Candidate::grid).collect();
    let methods: Vec<Method> = experiment.entries().iter().map(|e| e.method).collect();
    let physics = grid
        .first()
        .zip(methods.first())
        .map(|(c, &m)| c.settings(m).task.snake)
        .context("an empty grid or an experiment without methods")?;
    debug_assert!(
        methods
            .iter()
            .all(|&m| grid.iter().all(|c| c.settings(m).task.snake == physics)),
        "every run of a tuning has the same physics"
    );
    let mut tunings: Vec<MethodTuning> = methods
        .iter()
        .map(|&method| MethodTuning {
            method,
            rounds: Vec::new(),
            choice: None,
            held_out: None,
        })
        .collect();
    let training_name = leak(format!("{}-training", experiment.name()));
    let halving = Halving {
        first_runs,
        rounds,
        candidates: grid.len(),
    };
    let mut survivors: Vec<Vec<Candidate>> = vec![grid.clone(); methods.len()];
    let mut complete = true;
    for round in 0..rounds {
        let runs = halving.runs(round);
        let plan = ExperimentPlan {
            name: training_name,
            experiment,
            study: Some(training_name),
            title: "tuning: training runs",
            figure: (training_name, "tuning"),
            success_rule: experiment.success_rule(),
            seed_stream: TUNE_SEED_STREAM,
            methods: methods
                .iter()
                .zip(&survivors)
                .flat_map(|(&method, candidates)| {
                    candidates.iter().map(move |c| method_plan(method, c))
                })
                .collect(),
            runs,
            episodes,
            quick: args.quick,
        };
        println!(
            "tune {}: round {round}, {} candidates x {runs} runs of {episodes} episodes",
            experiment.name(),
            plan.methods.len()
        );
        crate::run_plans(&ctx, std::slice::from_ref(&plan))?;
        let mut next = Vec::new();
        for ((tuning, candidates), &method) in tunings.iter_mut().zip(&survivors).zip(&methods) {
            let Some(mut scores) =
                score_round(&out, training_name, method, candidates, runs, episodes)?
            else {
                complete = false;
                next.push(Vec::new());
                continue;
            };
            for s in scores
                .iter_mut()
                .take(halving.kept(round, candidates.len()))
            {
                s.kept = true;
            }
            next.push(
                scores
                    .iter()
                    .filter(|s| s.kept)
                    .map(|s| s.candidate)
                    .collect(),
            );
            tuning.rounds.push(Round {
                round,
                runs,
                scores,
            });
        }
        if !complete {
            println!(
                "round {round} is missing runs of other shards; call tune again when they are done"
            );
            break;
        }
        survivors = next;
    }
    if complete {
        for (tuning, chosen) in tunings.iter_mut().zip(&survivors) {
            tuning.choice = chosen.first().copied();
        }
        if held_out > 0 {
            let name = leak(held_out_plan_name(experiment));
            let plan = ExperimentPlan {
                name,
                experiment,
                study: Some(name),
                title: "tuning: the chosen constants on held-out seeds",
                figure: (name, "held-out"),
                success_rule: experiment.success_rule(),
                // The experiment's own seeds, which training never used.
                seed_stream: experiment.seed_stream(),
                methods: tunings
                    .iter()
                    .filter_map(|t| t.choice.map(|c| method_plan(t.method, &c)))
                    .collect(),
                runs: held_out,
                episodes: held_out_episodes,
                quick: args.quick,
            };
            crate::run_plans(&ctx, std::slice::from_ref(&plan))?;
            for tuning in &mut tunings {
                if let Some(c) = tuning.choice {
                    let runs = load_runs(&out, name, &c.name(tuning.method))?;
                    let policy = c.settings(tuning.method).policy;
                    tuning.held_out = held_out_summary(&runs, policy, args.output.seed)?;
                }
            }
        }
    }
    let record = TuneRecord {
        experiment,
        profile: TUNING_PROFILE,
        axes,
        protocol: args.protocol,
        grid,
        first_round_runs: first_runs,
        rounds,
        episodes,
        held_out_episodes,
        budget_episodes: halving.training_runs() * episodes,
        master_seed: args.output.seed,
        git_revision: git_revision(),
        physics,
        methods: tunings,
    };
    let dir = out.join(experiment.name());
    write_atomic(&dir.join("tune.json"), &serde_json::to_vec_pretty(&record)?)?;
    write_atomic(&dir.join("tune.md"), markdown(&record).as_bytes())?;
    println!("{}", markdown(&record));
    Ok(())
}

fn method_plan(method: Method, candidate: &Candidate) -> MethodPlan {
    MethodPlan {
        name: candidate.name(method),
        variant: Some(candidate.variant()),
        label: candidate.name(method),
        settings: candidate.settings(method),
        paper: method.entry().paper,
        figure_run: FigureRun::Typical,
    }
}

/// The ranked scores of `candidates` over runs 0..runs, or `None` while a run is missing.
fn score_round(
    out: &Path,
    plan_name: &str,
    method: Method,
    candidates: &[Candidate],
    runs: usize,
    episodes: usize,
) -> Result<Option<Vec<Score>>> {
    let mut scores = Vec::with_capacity(candidates.len());
    for candidate in candidates {
        let records: Vec<RunRecord> = load_runs(out, plan_name, &candidate.name(method))?
            .into_iter()
            .filter(|r| r.id.run < runs)
            .collect();
        if records.len() < runs {
            return Ok(None);
        }
        scores.push(score(*candidate, method, &records, episodes));
    }
    rank(&mut scores);
    Ok(Some(scores))
}

/// A candidate's score over its training runs of `method` ([`TrainingScore::of`] with the
/// candidate's policy form), not yet kept.
pub fn score(candidate: Candidate, method: Method, runs: &[RunRecord], episodes: usize) -> Score {
    Score {
        candidate,
        score: TrainingScore::of(candidate.settings(method).policy, runs, episodes),
        kept: false,
    }
}

/// Best first by the library's ranking ([`scoring::rank`]); ties keep the grid's order.
pub fn rank(scores: &mut [Score]) {
    scoring::rank(scores, |s| &s.score);
}

/// The directory name of the held-out runs of `experiment`'s tuning.
pub fn held_out_plan_name(experiment: Experiment) -> String {
    format!("{}-held-out", experiment.name())
}

/// The choice of `method` recorded in `OUT/tune/EXPERIMENT/tune.json`, if the tuning has
/// made one.
pub fn recorded_choice(out: &Path, method: Method) -> Result<Option<Candidate>> {
    let file = out
        .join("tune")
        .join(method.experiment().name())
        .join("tune.json");
    choice_in_record(&file, method)
}

/// The choice of `method` recorded in the tuning record `file`, if the file exists and the
/// tuning has made one.
pub fn choice_in_record(file: &Path, method: Method) -> Result<Option<Candidate>> {
    let bytes = match std::fs::read(file) {
        Ok(bytes) => bytes,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(anyhow::Error::new(e).context(format!("reading {}", file.display()))),
    };
    let record: serde_json::Value = serde_json::from_slice(&bytes)
        .map_err(|e| anyhow::anyhow!("{}: not a tuning record: {e}", file.display()))?;
    let Some(entry) = record["methods"]
        .as_array()
        .and_then(|ms| ms.iter().find(|m| m["method"] == method.name()))
    else {
        return Ok(None);
    };
    if entry["choice"].is_null() {
        return Ok(None);
    }
    let choice = serde_json::from_value(entry["choice"].clone())
        .map_err(|e| anyhow::anyhow!("{}: the choice of {}: {e}", file.display(), method.name()))?;
    Ok(Some(choice))
}

fn held_out_summary(runs: &[RunRecord], policy: PolicyForm, seed: u64) -> Result<Option<HeldOut>> {
    if runs.is_empty() {
        return Ok(None);
    }
    let bootstrap = Bootstrap::new(2000, 0.95)?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (results, _) = scoring::run_results(runs);
    let runaway = Runaway::of(policy, runs);
    Ok(Some(HeldOut {
        results: IntervalSummary::of(&results, &bootstrap, &mut rng)?,
        runaway: runaway.runs,
        max_theta: runaway.max_theta,
    }))
}

fn markdown(record: &TuneRecord) -> String {
    let mut s = format!(
        "# Tuning {} (profile {}{})\n\nGrid: {}; {} training runs per candidate in round 0, doubled each round, {} rounds of halving, {} episodes per training run: {} learning episodes per method; {}. Candidates are ranked on the paper's success (the test after learning), then the mean first pass; a run whose max |Theta| exceeds {} is reported as runaway, not ranked on. Master seed {}, git revision `{}`.\n",
        record.experiment.name(),
        record.profile.name(),
        if record.protocol {
            ", the pre-registered protocol"
        } else {
            ""
        },
        grid_line(&record.axes),
        record.first_round_runs,
        record.rounds,
        record.episodes,
        record.budget_episodes,
        if record.methods.iter().any(|m| m.held_out.is_some()) {
            format!("held-out runs of {} episodes", record.held_out_episodes)
        } else {
            "no held-out runs".to_string()
        },
        THETA_BOUND,
        record.master_seed,
        record.git_revision,
    );
    for m in &record.methods {
        s += &format!(
            "\n## {}\n\n| round | alpha | eps | delta | runs | successes | runaway | max \\|Theta\\| | mean first pass | mean steps to the first pass | final reward per step | kept |\n| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n",
            m.method.name()
        );
        for round in &m.rounds {
            for sc in &round.scores {
                s += &format!(
                    "| {} | {} | {} | {} | {} | {} | {} | {} | {:.1} | {} | {:.2e} | {} |\n",
                    round.round,
                    sc.candidate.alpha_label(),
                    sc.candidate.damping_label(),
                    sc.candidate.delta,
                    sc.score.runs,
                    sc.score.successes,
                    sc.score.runaway,
                    sc.score
                        .max_theta
                        .map_or("-".to_string(), |m| format!("{m:.3e}")),
                    sc.score.mean_first_pass,
                    sc.score
                        .mean_steps_to_first_pass
                        .map_or("-".to_string(), |m| format!("{m:.0}")),
                    sc.score.final_reward,
                    if sc.kept { "yes" } else { "" }
                );
            }
        }
        match (&m.choice, &m.held_out) {
            // A held-out summary is made of runs, so its success rate has an interval.
            (
                Some(c),
                Some(
                    h @ HeldOut {
                        results:
                            IntervalSummary {
                                success_rate: Some(rate),
                                ..
                            },
                        ..
                    },
                ),
            ) => {
                let fmt = |i: &Option<Interval>| {
                    i.map_or("-".to_string(), |i| {
                        format!("{:.1} [{:.1}, {:.1}]", i.estimate, i.low, i.high)
                    })
                };
                s += &format!(
                    "\nChosen: alpha = {}, eps = {}, delta = {}. Held out: {}/{} successful (Wilson 95 % [{:.2}, {:.2}]), {} with a pass; first pass mean {}, IQM {} (bootstrap 95 %); {} runaway runs, max |Theta| {}.\n",
                    c.alpha_label(),
                    c.damping_label(),
                    c.delta,
                    h.results.successes,
                    h.results.runs,
                    rate.low,
                    rate.high,
                    h.results.runs_with_a_pass,
                    fmt(&h.results.mean_first_pass),
                    fmt(&h.results.iqm_first_pass),
                    h.runaway,
                    h.max_theta.map_or("-".to_string(), |m| format!("{m:.3e}")),
                );
            }
            (Some(c), _) => {
                s += &format!(
                    "\nChosen: alpha = {}, eps = {}, delta = {}.\n",
                    c.alpha_label(),
                    c.damping_label(),
                    c.delta
                );
            }
            (None, _) => s += "\nNo choice yet: a round is incomplete.\n",
        }
    }
    s
}

/// A plan's name lives as long as the command: the plans hold `&'static str` names.
fn leak(name: String) -> &'static str {
    Box::leak(name.into_boxed_str())
}

#[cfg(test)]
mod tests {
    use super::*;
    use bench_tasks::experiments::TunedConstants;
    use bench_tasks::experiments::scoring::{GRID_ALPHAS, GRID_DELTAS};
    use nac::StepSize;

    #[test]
    fn the_axes_default_to_the_declared_grid_and_refuse_bad_values() {
        use clap::Parser;
        #[derive(clap::Parser)]
        struct Cli {
            #[command(flatten)]
            tune: TuneArgs,
        }
        let parse = |args: &[&str]| {
            let mut all = vec!["tune", "table4"];
            all.extend_from_slice(args);
            Axes::from_args(&Cli::try_parse_from(all).unwrap().tune)
        };
        assert_eq!(parse(&[]).unwrap(), Axes::declared());
        let axes = parse(&["--alphas", "0.1,0.3", "--damping", "0.01"]).unwrap();
        assert_eq!(axes.values.alphas, vec![0.1, 0.3]);
        assert_eq!(axes.values.dampings, vec![0.01]);
        assert_eq!(axes.values.deltas, GRID_DELTAS.to_vec());
        assert_eq!(Candidate::grid(&axes).len(), 2 * GRID_DELTAS.len());
        assert!(parse(&["--dampings", "0"]).is_ok());
        // The plain step has no damping: one placeholder, and a given one is refused.
        let plain = parse(&["--step", "plain", "--alphas", "30,100"]).unwrap();
        assert_eq!(
            (plain.step, plain.values.dampings.len()),
            (StepRule::Plain, 1)
        );
        let c = Candidate::grid(&plain)[1];
        assert_eq!(
            c.settings(Method::Hierarchical).constants().step_size,
            StepSize::Plain { alpha: 30.0 }
        );
        assert_eq!(
            c.name(Method::Hierarchical),
            "hierarchical_plain_alpha30_delta0.01"
        );
        assert!(parse(&["--step", "plain", "--dampings", "0.1"]).is_err());
        // The capped step has a damping and a cap; the cap is refused for any other rule.
        let capped = parse(&[
            "--step",
            "capped",
            "--alphas",
            "1000",
            "--caps",
            "0.1,0.3",
            "--dampings",
            "1e-4",
            "--deltas",
            "0.01",
        ])
        .unwrap();
        let grid = Candidate::grid(&capped);
        assert_eq!(grid.len(), 2);
        assert_eq!(
            grid[1].settings(Method::Flat32).constants().step_size,
            StepSize::Capped {
                alpha: 1000.0,
                cap: 0.3,
                damping: 1e-4
            }
        );
        assert_eq!(
            grid[1].name(Method::Flat32),
            "flat32_capped_alpha1000_cap0.3_delta0.01_eps0.0001"
        );
        assert_eq!(
            parse(&["--step", "capped"]).unwrap().values.caps,
            GRID_CAPS.to_vec()
        );
        assert!(parse(&["--caps", "0.3"]).is_err());
        assert!(parse(&["--step", "plain", "--caps", "0.3"]).is_err());
        assert!(parse(&["--step", "capped", "--caps", "0"]).is_err());
        for bad in [
            &["--alphas", "0"][..],
            &["--deltas=-1e-2"],
            &["--dampings=-1"],
            &["--alphas", "inf"],
            &["--alphas", "0.1,0.1"],
        ] {
            assert!(parse(bad).is_err(), "{bad:?} was accepted");
        }
    }

    #[test]
    fn the_protocol_document_states_the_grids_and_budget_the_command_runs() {
        let doc = std::fs::read_to_string(
            Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/protocol.md"),
        )
        .unwrap();
        for (experiment, candidates) in [
            (Experiment::Table1, 15),
            (Experiment::Table2, 15),
            (Experiment::Table4, 8),
        ] {
            let axes = protocol_axes(experiment);
            let line = grid_line(&axes);
            assert!(doc.contains(&line), "docs/protocol.md lacks {line:?}");
            let grid: Vec<Candidate> = axes.iter().flat_map(Candidate::grid).collect();
            assert_eq!(grid.len(), candidates, "{}", experiment.name());
            // Every point is a distinct run directory, and each rule's points carry it.
            let mut names: Vec<String> = grid.iter().map(|c| c.variant()).collect();
            names.sort();
            names.dedup();
            assert_eq!(names.len(), candidates);
            assert!(grid.iter().any(|c| c.step == StepRule::Plain));
            assert!(grid.iter().any(|c| c.step == StepRule::Fisher));
        }
        assert!(doc.contains(&format!(
            "**{PROTOCOL_FIRST_RUNS} training runs per candidate in round 0**"
        )));
        assert!(doc.contains(&format!("**{PROTOCOL_ROUNDS} rounds**")));
        for (e, episodes) in [
            (Experiment::Table1, 150),
            (Experiment::Table2, 300),
            (Experiment::Table4, 100),
        ] {
            assert_eq!(protocol_episodes(e), episodes);
        }
        // The protocol's flag refuses the grid and budget flags beside it.
        use clap::Parser;
        #[derive(clap::Parser)]
        struct Cli {
            #[command(flatten)]
            tune: TuneArgs,
        }
        assert!(Cli::try_parse_from(["tune", "table1", "--protocol"]).is_ok());
        for flag in [
            &["--runs", "2"][..],
            &["--alphas", "1"],
            &["--step", "plain"],
            &["--quick"],
        ] {
            let mut args = vec!["tune", "table1", "--protocol"];
            args.extend_from_slice(flag);
            assert!(
                Cli::try_parse_from(args).is_err(),
                "{flag:?} beside --protocol"
            );
        }
    }

    #[test]
    fn the_grid_is_declared_and_every_method_gets_the_same_settings_but_its_own() {
        let axes = Axes {
            step: StepRule::Fisher,
            values: GridAxes {
                dampings: vec![1e-2],
                ..GridAxes::declared()
            },
        };
        let grid = Candidate::grid(&axes);
        assert_eq!(grid.len(), GRID_ALPHAS.len() * GRID_DELTAS.len());
        assert_eq!(Candidate::grid(&Axes::declared()).len(), 27);
        let c = grid[4];
        for method in Method::ALL {
            let settings = c.settings(method);
            assert_eq!(settings.constants().step_size.alpha(), c.alpha);
            assert_eq!(settings.constants().delta, c.delta);
            assert_eq!(
                settings.constants().step_size,
                StepSize::FisherNormalised {
                    alpha: c.alpha,
                    damping: 1e-2
                }
            );
            assert_eq!(settings.method, method);
        }
        assert_ne!(c.name(Method::OffNac), c.name(Method::OnNac));
    }

    #[test]
    fn the_tuned_profile_holds_the_choices_of_the_committed_tuning_records() {
        let docs = Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/figures/results/tuning");
        for (profile, method) in [
            Profile::Tuned,
            Profile::TunedSolver1,
            Profile::TunedFourIterations,
        ]
        .into_iter()
        .flat_map(|p| Method::ALL.into_iter().map(move |m| (p, m)))
        {
            let tuned = TunedConstants::of_profile(method, profile).unwrap();
            let file = docs.join(tuned.record).join("tune.json");
            let choice = choice_in_record(&file, method)
                .unwrap()
                .unwrap_or_else(|| panic!("{}: no choice of {}", file.display(), method.name()));
            assert_eq!(
                choice
                    .step
                    .step_size(choice.alpha, choice.damping, choice.cap),
                tuned.step_size,
                "{}",
                method.name()
            );
            assert_eq!(choice.delta, tuned.delta, "{}", method.name());
            // The profile runs exactly that candidate, under the record's physics.
            let profile = MethodSettings::with_profile(method, profile);
            let mut candidate = choice.settings(method);
            candidate.task.snake = profile.task.snake.clone();
            assert_eq!(candidate, profile);
            // And under the record's physics, as the record names it (every committed record
            // carries the field).
            let record: serde_json::Value =
                serde_json::from_slice(&std::fs::read(&file).unwrap()).unwrap();
            let physics = record.get("physics").unwrap_or_else(|| {
                panic!("{}: the record does not name its physics", file.display())
            });
            let physics: cpg_snake::SnakeParams = serde_json::from_value(physics.clone()).unwrap();
            assert_eq!(
                physics,
                profile.task.snake,
                "{}: the record's physics",
                method.name()
            );
        }
    }

    #[test]
    fn the_recorded_choice_is_read_back_also_from_records_without_a_step_rule() {
        let dir = tempfile::tempdir().unwrap();
        assert_eq!(recorded_choice(dir.path(), Method::OffNac).unwrap(), None);
        let file = dir.path().join("tune/table1/tune.json");
        std::fs::create_dir_all(file.parent().unwrap()).unwrap();
        // A record written before the step rule was an axis: the Fisher step.
        std::fs::write(
            &file,
            r#"{"methods": [
                {"method": "off-nac", "choice": {"alpha": 1.0, "delta": 0.1, "damping": 0.0001}},
                {"method": "on-nac", "choice": null}
            ]}"#,
        )
        .unwrap();
        let off = recorded_choice(dir.path(), Method::OffNac)
            .unwrap()
            .unwrap();
        assert_eq!(
            off,
            Candidate {
                step: StepRule::Fisher,
                alpha: 1.0,
                delta: 0.1,
                damping: 1e-4,
                cap: 0.0,
            }
        );
        assert_eq!(
            off.name(Method::OffNac),
            "off-nac_alpha1_delta0.1_eps0.0001"
        );
        assert_eq!(recorded_choice(dir.path(), Method::OnNac).unwrap(), None);
        assert_eq!(
            recorded_choice(dir.path(), Method::OnNacUnbiased).unwrap(),
            None
        );
        std::fs::write(&file, "not json").unwrap();
        let e = recorded_choice(dir.path(), Method::OffNac).unwrap_err();
        assert!(e.to_string().contains("not a tuning record"), "{e}");
    }
}
