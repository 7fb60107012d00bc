//! The experiment plans (which methods, how many runs and episodes, the paper's numbers) and
//! the glue between `bench_tasks::experiments` and the run files.

use std::path::Path;

use anyhow::{Context, Result, bail};
use bench_tasks::experiments::{self as ex, EpisodeSummary, Method, MethodSettings};
use rand::{RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::json;

use crate::store::{EpisodeRow, Evaluation, RunRecord, load_runs};

/// Which run a learning-curve figure shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FigureRun {
    /// The earliest first pass.
    Best,
    /// The median first pass.
    Typical,
}

/// How large a reproduction is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Scale {
    /// The quick form.
    pub quick: bool,
    /// Runs per method, overriding the default.
    pub runs: Option<usize>,
    /// Episodes per run, overriding the default.
    pub episodes: Option<usize>,
    /// Overrides of the learning constants, for every method.
    pub overrides: Overrides,
}

/// Learning constants that replace the defaults of every method (for sensitivity studies).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Overrides {
    /// The step size alpha.
    pub alpha: Option<f64>,
    /// The discount gamma.
    pub gamma: Option<f64>,
    /// The regulariser delta.
    pub delta: Option<f64>,
}

impl Overrides {
    /// Applies the overrides to `settings`.
    pub fn apply(&self, mut settings: MethodSettings) -> MethodSettings {
        if let Some(a) = self.alpha {
            settings = settings.with_alpha(a);
        }
        if let Some(g) = self.gamma {
            settings = settings.with_gamma(g);
        }
        if let Some(d) = self.delta {
            settings = settings.with_delta(d);
        }
        settings
    }
}

/// One method of an experiment.
#[derive(Debug, Clone)]
pub struct MethodPlan {
    /// File name.
    pub name: String,
    /// Label in figures.
    pub label: String,
    /// The settings.
    pub settings: MethodSettings,
    /// The paper's successful runs out of 10.
    pub paper_successes: Option<usize>,
    /// The paper's mean episodes to the first pass.
    pub paper_mean_first_pass: Option<f64>,
    /// Which run the figure shows (figure 5: a typical off-NAC run and the best on-NAC run).
    pub figure_run: FigureRun,
}

/// One experiment.
#[derive(Debug, Clone)]
pub struct ExperimentPlan {
    /// Directory name.
    pub name: &'static str,
    /// What it compares.
    pub title: &'static str,
    /// The paper's figure of its learning curves.
    pub figure: &'static str,
    /// Title of that figure.
    pub figure_title: &'static str,
    /// The success rule in words.
    pub success_rule: &'static str,
    /// The methods.
    pub methods: Vec<MethodPlan>,
    /// Runs per method.
    pub runs: usize,
    /// Learning episodes per run.
    pub episodes: usize,
    /// Whether this is the quick form.
    pub quick: bool,
}

fn method_plan(
    method: Method,
    label: &'static str,
    paper: (Option<usize>, Option<f64>),
    figure_run: FigureRun,
) -> MethodPlan {
    MethodPlan {
        name: method.name().to_string(),
        label: label.to_string(),
        settings: MethodSettings::paper(method),
        paper_successes: paper.0,
        paper_mean_first_pass: paper.1,
        figure_run,
    }
}

/// The plan of experiment `name` at `scale`.
pub fn plan(name: &str, scale: &Scale) -> Result<ExperimentPlan> {
    // (runs, episodes) for the full and the quick form.
    let (full, quick, mut p) = match name {
        "table1" => (
            (10, 500),
            (3, 100),
            ExperimentPlan {
                name: "table1",
                title: "off-NAC against on-NAC (section 4.2, Table 1)",
                figure: "figure5",
                figure_title: "Figure 5",
                success_rule: "after learning, the final policy passes the course twice without a wall contact (test of up to 40,000 steps)",
                methods: vec![
                    method_plan(
                        Method::OffNac,
                        "off-NAC (typical run)",
                        (Some(10), Some(20.6)),
                        FigureRun::Typical,
                    ),
                    method_plan(
                        Method::OnNac,
                        "on-NAC, beta = 0.9 (best run)",
                        (Some(7), Some(145.7)),
                        FigureRun::Best,
                    ),
                    method_plan(
                        Method::OnNacUnbiased,
                        "on-NAC, beta = 0 (best run)",
                        (None, None),
                        FigureRun::Best,
                    ),
                ],
                runs: 0,
                episodes: 0,
                quick: false,
            },
        ),
        "table2" => (
            (10, 500),
            (3, 200),
            ExperimentPlan {
                name: "table2",
                title: "off-NAC_0 against off-NAC_2 from theta0 ~ U[39,41]^4 (section 4.2, Table 2)",
                figure: "figure6",
                figure_title: "Figure 6",
                success_rule: "after learning, the final policy passes the course twice without a wall contact (test of up to 40,000 steps)",
                methods: vec![
                    method_plan(
                        Method::OffNac0,
                        "off-NAC_0 (sigma = 0)",
                        (Some(7), Some(170.0)),
                        FigureRun::Typical,
                    ),
                    method_plan(
                        Method::OffNac2,
                        "off-NAC_2 (sigma = 2/(1+n/100))",
                        (Some(9), Some(99.4)),
                        FigureRun::Typical,
                    ),
                ],
                runs: 0,
                episodes: 0,
                quick: false,
            },
        ),
        "table4" => (
            (10, 100),
            (3, 40),
            ExperimentPlan {
                name: "table4",
                title: "hierarchical against flat 32-parameter off-NAC (section 4.3, Table 4)",
                figure: "figure7",
                figure_title: "Figure 7",
                success_rule: "after 100 episodes, the final policy passes the course twice without a wall contact (test of up to 40,000 steps)",
                methods: vec![
                    method_plan(
                        Method::Hierarchical,
                        "hierarchical off-NAC",
                        (Some(8), Some(54.0)),
                        FigureRun::Typical,
                    ),
                    method_plan(
                        Method::Flat32,
                        "flat 32-parameter off-NAC",
                        (Some(0), None),
                        FigureRun::Best,
                    ),
                ],
                runs: 0,
                episodes: 0,
                quick: false,
            },
        ),
        other => bail!("unknown experiment {other}: expected table1, table2 or table4"),
    };
    let (runs, episodes) = if scale.quick { quick } else { full };
    p.runs = scale.runs.unwrap_or(runs);
    p.episodes = scale.episodes.unwrap_or(episodes);
    p.quick = scale.quick;
    for m in &mut p.methods {
        m.settings = scale.overrides.apply(m.settings.clone());
    }
    if p.runs == 0 || p.episodes == 0 {
        bail!("--runs and --episodes must be at least 1");
    }
    Ok(p)
}

/// The seed of run `run` of `experiment`: the master seed's ChaCha8 stream number is the run
/// index, offset per experiment, so that every method of an experiment starts run i from the
/// same theta_0 and start states (the paper's paired comparison).
pub fn run_seed(master: u64, experiment: &str, run: usize) -> u64 {
    let offset: u64 = match experiment {
        "table1" => 1 << 32,
        "table2" => 2 << 32,
        "table4" => 4 << 32,
        _ => 7 << 32,
    };
    let mut rng = ChaCha8Rng::seed_from_u64(master);
    rng.set_stream(offset + run as u64);
    rng.next_u64()
}

fn settings_json(settings: &MethodSettings, quick: bool, episodes: usize) -> serde_json::Value {
    let mut map = serde_json::Map::new();
    for (k, v) in settings.describe() {
        map.insert(k, json!(v));
    }
    map.insert("quick".into(), json!(quick));
    map.insert("episodes".into(), json!(episodes));
    serde_json::Value::Object(map)
}

/// Rows for the run file, with episodes since the last wall contact.
pub fn episode_rows(episodes: &[EpisodeSummary]) -> Vec<EpisodeRow> {
    let mut since = 0usize;
    episodes
        .iter()
        .map(|e| {
            since = if e.contacts > 0 { 0 } else { since + 1 };
            EpisodeRow {
                episode: e.episode,
                steps: e.steps,
                started_fresh: e.started_fresh,
                total_reward: e.total_reward,
                average_reward: if e.steps > 0 {
                    e.total_reward / e.steps as f64
                } else {
                    0.0
                },
                contacts: e.contacts,
                passes: e.passes,
                episodes_since_contact: since,
                sigma: e.sigma,
                layer: e.layer,
                eta_norm: e.eta_norm,
                effective_trajectories: e.effective_trajectories,
                failed_iterations: e.failed_iterations,
                theta: e.theta.clone(),
                leaf_theta: e.leaf_theta.clone(),
                seconds: e.seconds,
            }
        })
        .collect()
}

/// Runs one learning run and returns its record (the caller saves it).
pub fn run_one(
    plan: &ExperimentPlan,
    method: &str,
    run: usize,
    seed: u64,
    tick: &(dyn Fn() + Sync),
) -> Result<RunRecord> {
    let m = plan
        .methods
        .iter()
        .find(|m| m.name == method)
        .with_context(|| format!("no method {method} in {}", plan.name))?;
    let (settings, episodes) = (&m.settings, plan.episodes);
    let clock = std::time::Instant::now();
    let outcome = ex::run(settings, seed, episodes, &mut |_| tick())?;
    Ok(RunRecord {
        experiment: plan.name.to_string(),
        method: method.to_string(),
        run,
        seed,
        settings: {
            let mut s = settings_json(settings, plan.quick, episodes);
            s["theta0"] = json!(outcome.theta0);
            s
        },
        episodes: episode_rows(&outcome.episodes),
        first_pass_episode: outcome.first_pass,
        evaluation: Evaluation {
            passes: outcome.evaluation.passes,
            contact: outcome.evaluation.contact,
            steps: outcome.evaluation.steps,
        },
        success: outcome.success,
        seconds: clock.elapsed().as_secs_f64(),
    })
}

/// Whether the runs already in `dir/experiment` were quick ones.
pub fn recorded_quick(dir: &Path, experiment: &str) -> Result<bool> {
    let plan = plan(
        experiment,
        &Scale {
            quick: false,
            runs: None,
            episodes: None,
            overrides: Overrides::default(),
        },
    )?;
    for m in &plan.methods {
        if let Some(r) = load_runs(dir, experiment, &m.name)?.first() {
            return Ok(r
                .settings
                .get("quick")
                .and_then(|q| q.as_bool())
                .unwrap_or(false));
        }
    }
    Ok(false)
}
