//! `cargo xtask tune`: choose each method's learning constants with the same budget, on
//! training seeds, by successive halving over a declared grid; then run the chosen constants
//! on held-out seeds.
//!
//! The grid is the same for every method (alpha of the Fisher-normalised step times delta per
//! sample, on top of the `faithful` profile, with one damping eps given by `--damping`), and
//! so is the schedule: round r runs every
//! surviving candidate on the training runs 0..R_0 2^r (the runs of earlier rounds are reused),
//! then keeps the better half. A candidate's rank is its number of successful runs, then its
//! mean episode of the first pass (a run without a pass counts as the episode budget), then its
//! place in the grid. Every method therefore spends exactly the same number of learning
//! episodes.
//!
//! Training runs draw their seeds from `TUNE_SEED_STREAM`, the held-out runs from the
//! experiment's own stream (the seeds `reproduce` uses), so the choice never sees them. Runs
//! are the ordinary run files, under `OUT/tune/EXPERIMENT/`; `--shard I/N` runs share I of
//! each round's missing runs, and a round whose runs are not all there yet (other shards
//! still running) stops the command until it is called again. `tune.json` and `tune.md`
//! record the grid, every round's scores, the choice and the held-out results.

use std::path::{Path, PathBuf};

use anyhow::{Result, bail};
use bench_tasks::experiments::{
    Experiment, FAITHFUL_DAMPING, FigureRun, Method, MethodSettings, Profile, TUNE_SEED_STREAM,
};
use bench_tasks::statistics::{Bootstrap, Interval, interquartile_mean, mean, wilson};
use nac::StepSize;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use crate::experiments::{ExperimentPlan, MethodPlan};
use crate::store::{RunRecord, Shard, load_runs, write_atomic};
use crate::summary::git_revision;

/// The Fisher lengths alpha of the grid. A first quick tuning of Table 1 (30 episodes, one
/// then two training runs per candidate, over 0.03, 0.1 and 0.3) chose 0.3, the top of that
/// grid, for all three methods, and 0.03 passed last or never; the grid is centred one step
/// higher.
pub const GRID_ALPHAS: [f64; 3] = [0.1, 0.3, 1.0];
/// The per-sample regularisers delta of the grid.
pub const GRID_DELTAS: [f64; 3] = [1e-3, 1e-2, 1e-1];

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
    /// Learning episodes per run (default: the experiment's).
    #[arg(long)]
    episodes: Option<usize>,
    /// Held-out runs per method with the chosen constants (default 10, quick 3; 0: none).
    #[arg(long)]
    held_out: Option<usize>,
    /// The quick form: one first-round run, two rounds, the quick episode count, 3 held-out
    /// runs (unless given).
    #[arg(long)]
    quick: bool,
    /// Master seed.
    #[arg(long, default_value_t = 2026)]
    seed: u64,
    /// Threads for the runs.
    #[arg(long)]
    jobs: Option<usize>,
    /// Output directory (the runs go to OUT/tune/EXPERIMENT/).
    #[arg(long, default_value = "results")]
    out: PathBuf,
    /// Run only share I of N of each round's runs.
    #[arg(long)]
    shard: Option<Shard>,
    /// The damping eps of the Fisher-normalised step, the same for the whole grid (default:
    /// the faithful profile's).
    #[arg(long, default_value_t = FAITHFUL_DAMPING)]
    damping: f64,
}

fn parse_experiment(name: &str) -> Result<Experiment> {
    Experiment::from_name(name)
        .ok_or_else(|| anyhow::anyhow!("unknown experiment {name}: table1, table2 or table4"))
}

/// One point of the grid.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Candidate {
    /// alpha of the Fisher-normalised step.
    pub alpha: f64,
    /// delta per sample.
    pub delta: f64,
    /// eps, the damping of the step (fixed over the grid).
    pub damping: f64,
}

impl Candidate {
    /// The grid with damping `damping`, in its declared order (the last tie-breaker).
    pub fn grid(damping: f64) -> Vec<Candidate> {
        GRID_ALPHAS
            .iter()
            .flat_map(|&alpha| {
                GRID_DELTAS.iter().map(move |&delta| Candidate {
                    alpha,
                    delta,
                    damping,
                })
            })
            .collect()
    }

    /// The run directory's name of `method` at this point.
    pub fn name(&self, method: Method) -> String {
        format!(
            "{}_alpha{}_delta{}_eps{}",
            method.name(),
            self.alpha,
            self.delta,
            self.damping
        )
    }

    /// The settings of `method` at this point.
    pub fn settings(&self, method: Method) -> MethodSettings {
        let mut settings = MethodSettings::with_profile(method, Profile::Faithful)
            .with_alpha(self.alpha)
            .with_delta(self.delta);
        settings.constants_mut().step_size = StepSize::FisherNormalised {
            alpha: self.alpha,
            damping: self.damping,
        };
        settings
    }
}

/// A candidate's training runs in one round.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Score {
    /// The candidate.
    pub candidate: Candidate,
    /// Training runs.
    pub runs: usize,
    /// Successful runs.
    pub successes: usize,
    /// Mean first-pass episode, a run without a pass counted as the episode budget.
    pub mean_first_pass: f64,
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
    /// Held-out runs finished.
    pub runs: usize,
    /// Successful runs.
    pub successes: usize,
    /// Wilson 95 % interval of the success rate.
    pub success_rate: Interval,
    /// Runs with a pass during learning.
    pub runs_with_a_pass: usize,
    /// Bootstrap 95 % interval of the mean first-pass episode over the runs with a pass.
    pub mean_first_pass: Option<Interval>,
    /// The same for the interquartile mean.
    pub iqm_first_pass: Option<Interval>,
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
    /// The declared grid.
    pub grid: Vec<Candidate>,
    /// Training runs per candidate in round 0.
    pub first_round_runs: usize,
    /// Rounds.
    pub rounds: usize,
    /// Learning episodes per run.
    pub episodes: usize,
    /// Learning episodes every method spends on training runs (the same for all).
    pub budget_episodes: usize,
    /// Master seed.
    pub master_seed: u64,
    /// The git revision.
    pub git_revision: String,
    /// Each method's rounds, choice and held-out result.
    pub methods: Vec<MethodTuning>,
}

/// Runs (or resumes) the tuning.
pub fn run(args: &TuneArgs) -> Result<()> {
    let experiment = args.experiment;
    let episodes = args.episodes.unwrap_or(if args.quick {
        experiment.quick_scale().episodes
    } else {
        experiment.full_scale().episodes
    });
    let (first_runs, rounds) = if args.quick {
        (1, 2)
    } else {
        (args.runs, args.rounds)
    };
    let held_out = args.held_out.unwrap_or(if args.quick { 3 } else { 10 });
    if first_runs == 0 || rounds == 0 || episodes == 0 {
        bail!("--runs, --rounds and --episodes must be at least 1");
    }
    if !(args.damping.is_finite() && args.damping >= 0.0) {
        bail!("--damping must be finite and >= 0");
    }
    let ctx = crate::context(
        &args.out.join("tune"),
        args.seed,
        args.jobs,
        args.shard,
        false,
        false,
    )?;
    let out = ctx.out.clone();
    let grid = Candidate::grid(args.damping);
    let methods: Vec<Method> = experiment.entries().iter().map(|e| e.method).collect();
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
    let mut survivors: Vec<Vec<Candidate>> = vec![grid.clone(); methods.len()];
    let mut complete = true;
    for round in 0..rounds {
        let runs = first_runs << round;
        let plan = ExperimentPlan {
            name: training_name,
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
            let keep = if round + 1 == rounds {
                1
            } else {
                candidates.len().div_ceil(2)
            };
            for s in scores.iter_mut().take(keep) {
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
            let name = leak(format!("{}-held-out", experiment.name()));
            let plan = ExperimentPlan {
                name,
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
                episodes,
                quick: args.quick,
            };
            crate::run_plans(&ctx, std::slice::from_ref(&plan))?;
            for tuning in &mut tunings {
                if let Some(c) = tuning.choice {
                    let runs = load_runs(&out, name, &c.name(tuning.method))?;
                    tuning.held_out = held_out_summary(&runs, args.seed)?;
                }
            }
        }
    }
    let per_method: usize = (0..rounds)
        .map(|r| {
            grid.len().div_ceil(1 << r).max(1) * (first_runs << r)
                - previous(r, first_runs, grid.len())
        })
        .sum::<usize>()
        * episodes;
    let record = TuneRecord {
        experiment,
        profile: Profile::Faithful,
        grid,
        first_round_runs: first_runs,
        rounds,
        episodes,
        budget_episodes: per_method,
        master_seed: args.seed,
        git_revision: git_revision(),
        methods: tunings,
    };
    let dir = out.join(experiment.name());
    write_atomic(&dir.join("tune.json"), &serde_json::to_vec_pretty(&record)?)?;
    write_atomic(&dir.join("tune.md"), markdown(&record).as_bytes())?;
    println!("{}", markdown(&record));
    Ok(())
}

/// The runs of round r - 1 that round r reuses for its candidates: each survivor already has
/// the previous round's runs.
fn previous(round: usize, first_runs: usize, grid: usize) -> usize {
    if round == 0 {
        0
    } else {
        grid.div_ceil(1 << round).max(1) * (first_runs << (round - 1))
    }
}

fn method_plan(method: Method, candidate: &Candidate) -> MethodPlan {
    MethodPlan {
        name: candidate.name(method),
        label: candidate.name(method),
        settings: candidate.settings(method),
        paper: method
            .experiment()
            .entries()
            .iter()
            .find(|e| e.method == method)
            .map(|e| e.paper)
            .unwrap_or(bench_tasks::experiments::PaperResult {
                successes: None,
                mean_first_pass: None,
            }),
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
            .filter(|r| r.run < runs)
            .collect();
        if records.len() < runs {
            return Ok(None);
        }
        scores.push(score(*candidate, &records, episodes));
    }
    rank(&mut scores);
    Ok(Some(scores))
}

/// A candidate's score over its runs.
pub fn score(candidate: Candidate, runs: &[RunRecord], episodes: usize) -> Score {
    let first: Vec<f64> = runs
        .iter()
        .map(|r| r.outcome.first_pass.unwrap_or(episodes) as f64)
        .collect();
    Score {
        candidate,
        runs: runs.len(),
        successes: runs.iter().filter(|r| r.outcome.success).count(),
        mean_first_pass: mean(&first),
        kept: false,
    }
}

/// Best first: more successes, then an earlier mean first pass; the sort is stable, so ties
/// keep the grid's order.
pub fn rank(scores: &mut [Score]) {
    scores.sort_by(|a, b| {
        b.successes
            .cmp(&a.successes)
            .then(a.mean_first_pass.total_cmp(&b.mean_first_pass))
    });
}

fn held_out_summary(runs: &[RunRecord], seed: u64) -> Result<Option<HeldOut>> {
    if runs.is_empty() {
        return Ok(None);
    }
    let successes = runs.iter().filter(|r| r.outcome.success).count();
    let first: Vec<f64> = runs
        .iter()
        .filter_map(|r| r.outcome.first_pass.map(|f| f as f64))
        .collect();
    let bootstrap = Bootstrap::new(2000, 0.95)?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (mean_first_pass, iqm_first_pass) = if first.is_empty() {
        (None, None)
    } else {
        (
            Some(bootstrap.interval(&[&first], mean, &mut rng)?),
            Some(bootstrap.interval(&[&first], interquartile_mean, &mut rng)?),
        )
    };
    Ok(Some(HeldOut {
        runs: runs.len(),
        successes,
        success_rate: wilson(successes, runs.len())?,
        runs_with_a_pass: first.len(),
        mean_first_pass,
        iqm_first_pass,
    }))
}

fn markdown(record: &TuneRecord) -> String {
    let mut s = format!(
        "# Tuning {} (profile {})\n\nGrid: alpha in {:?} (Fisher-normalised step, damping eps = {}) x delta per sample in {:?}; {} training runs per candidate in round 0, doubled each round, {} rounds of halving, {} episodes per run: {} learning episodes per method. Master seed {}, git revision `{}`.\n",
        record.experiment.name(),
        record.profile.name(),
        GRID_ALPHAS,
        record.grid.first().map_or(FAITHFUL_DAMPING, |c| c.damping),
        GRID_DELTAS,
        record.first_round_runs,
        record.rounds,
        record.episodes,
        record.budget_episodes,
        record.master_seed,
        record.git_revision,
    );
    for m in &record.methods {
        s += &format!(
            "\n## {}\n\n| round | alpha | delta | runs | successes | mean first pass | kept |\n| --- | --- | --- | --- | --- | --- | --- |\n",
            m.method.name()
        );
        for round in &m.rounds {
            for sc in &round.scores {
                s += &format!(
                    "| {} | {} | {} | {} | {} | {:.1} | {} |\n",
                    round.round,
                    sc.candidate.alpha,
                    sc.candidate.delta,
                    sc.runs,
                    sc.successes,
                    sc.mean_first_pass,
                    if sc.kept { "yes" } else { "" }
                );
            }
        }
        match (&m.choice, &m.held_out) {
            (Some(c), Some(h)) => {
                let fmt = |i: &Option<Interval>| {
                    i.map_or("-".to_string(), |i| {
                        format!("{:.1} [{:.1}, {:.1}]", i.estimate, i.low, i.high)
                    })
                };
                s += &format!(
                    "\nChosen: alpha = {}, delta = {}. Held out: {}/{} successful (Wilson 95 % [{:.2}, {:.2}]), {} with a pass; first pass mean {}, IQM {} (bootstrap 95 %).\n",
                    c.alpha,
                    c.delta,
                    h.successes,
                    h.runs,
                    h.success_rate.low,
                    h.success_rate.high,
                    h.runs_with_a_pass,
                    fmt(&h.mean_first_pass),
                    fmt(&h.iqm_first_pass),
                );
            }
            (Some(c), None) => {
                s += &format!("\nChosen: alpha = {}, delta = {}.\n", c.alpha, c.delta);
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

    fn s(alpha: f64, successes: usize, mean_first_pass: f64) -> Score {
        Score {
            candidate: Candidate {
                alpha,
                delta: 0.0,
                damping: 0.0,
            },
            runs: 4,
            successes,
            mean_first_pass,
            kept: false,
        }
    }

    #[test]
    fn the_rank_puts_successes_first_then_an_early_pass_then_the_grid() {
        let mut scores = vec![
            s(1.0, 2, 10.0),
            s(2.0, 3, 90.0),
            s(3.0, 2, 5.0),
            s(4.0, 2, 5.0),
        ];
        rank(&mut scores);
        let order: Vec<f64> = scores.iter().map(|s| s.candidate.alpha).collect();
        assert_eq!(order, vec![2.0, 3.0, 4.0, 1.0]);
    }

    #[test]
    fn the_grid_is_declared_and_every_method_gets_the_same_settings_but_its_own() {
        let grid = Candidate::grid(1e-2);
        assert_eq!(grid.len(), GRID_ALPHAS.len() * GRID_DELTAS.len());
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
    fn the_budget_counts_each_training_run_once() {
        // 9 candidates, 2 runs, 3 rounds: round 0 runs 9 x 2; round 1 keeps 5 with 4 runs
        // (2 new each); round 2 keeps 3 with 8 runs (4 new each): 18 + 10 + 12 = 40 runs.
        let total: usize = (0..3)
            .map(|r| 9usize.div_ceil(1 << r) * (2 << r) - previous(r, 2, 9))
            .sum();
        assert_eq!(total, 40);
    }
}
