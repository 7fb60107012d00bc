//! The plans of a reproduction (the catalogue's experiments at a scale, with overrides of the
//! learning constants) and the glue between `bench_tasks::experiments::run` and the run files.

use std::path::Path;

use anyhow::{Context, Result, bail};
use bench_tasks::experiments::{
    self as ex, Experiment, FigureRun, MethodSettings, PaperResult, Scale as RunsAndEpisodes,
};
use serde_json::json;

use crate::resume::Expected;
use crate::store::{RunRecord, load_runs};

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

impl Scale {
    /// The catalogue's default scale (full or quick), with the overrides of runs and episodes.
    fn resolve(&self, full: RunsAndEpisodes, quick: RunsAndEpisodes) -> RunsAndEpisodes {
        let base = if self.quick { quick } else { full };
        RunsAndEpisodes {
            runs: self.runs.unwrap_or(base.runs),
            episodes: self.episodes.unwrap_or(base.episodes),
        }
    }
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

/// One method of a plan.
#[derive(Debug, Clone)]
pub struct MethodPlan {
    /// File name.
    pub name: String,
    /// Label in figures.
    pub label: String,
    /// The settings.
    pub settings: MethodSettings,
    /// The paper's numbers.
    pub paper: PaperResult,
    /// Which run the figure shows.
    pub figure_run: FigureRun,
}

/// A set of methods run at one scale into one directory: one of the catalogue's experiments,
/// or the sweep.
#[derive(Debug, Clone)]
pub struct ExperimentPlan {
    /// Directory name.
    pub name: &'static str,
    /// What it compares.
    pub title: &'static str,
    /// File name of the learning-curve figure and its title.
    pub figure: (&'static str, &'static str),
    /// The success rule in words.
    pub success_rule: &'static str,
    /// The offset of the runs' seed streams.
    pub seed_stream: u64,
    /// The methods.
    pub methods: Vec<MethodPlan>,
    /// Runs per method.
    pub runs: usize,
    /// Learning episodes per run.
    pub episodes: usize,
    /// Whether this is the quick form.
    pub quick: bool,
}

impl ExperimentPlan {
    /// The seed of run `run`.
    pub fn run_seed(&self, master: u64, run: usize) -> u64 {
        ex::run_seed(master, self.seed_stream, run)
    }
}

/// The plan of `experiment` at `scale`.
pub fn plan(experiment: Experiment, scale: &Scale) -> Result<ExperimentPlan> {
    let size = scale.resolve(experiment.full_scale(), experiment.quick_scale());
    if size.runs == 0 || size.episodes == 0 {
        bail!("--runs and --episodes must be at least 1");
    }
    let methods = experiment
        .entries()
        .iter()
        .map(|e| MethodPlan {
            name: e.method.name().to_string(),
            label: e.label.to_string(),
            settings: scale.overrides.apply(MethodSettings::paper(e.method)),
            paper: e.paper,
            figure_run: e.figure_run,
        })
        .collect();
    Ok(ExperimentPlan {
        name: experiment.name(),
        title: experiment.title(),
        figure: experiment.figure(),
        success_rule: experiment.success_rule(),
        seed_stream: experiment.seed_stream(),
        methods,
        runs: size.runs,
        episodes: size.episodes,
        quick: scale.quick,
    })
}

/// A plan of methods outside the catalogue (the sweep), at `scale` with defaults
/// `full` and `quick`.
pub fn custom_plan(
    name: &'static str,
    title: &'static str,
    seed_stream: u64,
    methods: Vec<MethodPlan>,
    scale: &Scale,
    full: RunsAndEpisodes,
    quick: RunsAndEpisodes,
) -> ExperimentPlan {
    let size = scale.resolve(full, quick);
    ExperimentPlan {
        name,
        title,
        figure: (name, title),
        success_rule: "the final policy passes twice without a wall contact",
        seed_stream,
        methods,
        runs: size.runs,
        episodes: size.episodes,
        quick: scale.quick,
    }
}

/// The settings of a run as written to its file: the method's settings, serialised, with the
/// scale.
fn settings_json(
    settings: &MethodSettings,
    quick: bool,
    episodes: usize,
) -> Result<serde_json::Value> {
    let mut value = serde_json::to_value(settings).context("serialising the settings")?;
    value["quick"] = json!(quick);
    value["episodes"] = json!(episodes);
    Ok(value)
}

/// Everything that determines run `run` of `method` in `plan`.
pub fn expected(
    plan: &ExperimentPlan,
    method: &MethodPlan,
    run: usize,
    master_seed: u64,
    revision: &str,
) -> Result<Expected> {
    Ok(Expected {
        experiment: plan.name.to_string(),
        method: method.name.clone(),
        run,
        master_seed,
        seed: plan.run_seed(master_seed, run),
        settings: settings_json(&method.settings, plan.quick, plan.episodes)?,
        revision: revision.to_string(),
    })
}

/// Runs one learning run and returns its record (the caller saves it).
pub fn run_one(
    method: &MethodPlan,
    episodes: usize,
    expected: Expected,
    tick: &(dyn Fn() + Sync),
) -> Result<RunRecord> {
    let outcome = ex::run(&method.settings, expected.seed, episodes, &mut |_| tick())?;
    Ok(RunRecord {
        experiment: expected.experiment,
        method: expected.method,
        run: expected.run,
        master_seed: expected.master_seed,
        seed: expected.seed,
        settings: expected.settings,
        revision: expected.revision,
        outcome,
    })
}

/// The plan of the runs of `experiment` already in `dir`, and their master seed: the scale
/// (quick or not, episodes, runs) and the master seed are read from the run files, which must
/// agree; `seed`, when given, must be theirs.
pub fn plan_from_files(
    dir: &Path,
    experiment: Experiment,
    seed: Option<u64>,
) -> Result<(ExperimentPlan, u64)> {
    let mut runs = Vec::new();
    for e in experiment.entries() {
        runs.extend(load_runs(dir, experiment.name(), e.method.name())?);
    }
    let Some(first) = runs.first() else {
        bail!(
            "{}: no run files of {}",
            dir.join(experiment.name()).display(),
            experiment.name()
        );
    };
    let scale_of = |r: &RunRecord| {
        (
            r.master_seed,
            r.settings.get("quick").and_then(|q| q.as_bool()),
            r.settings.get("episodes").and_then(|e| e.as_u64()),
        )
    };
    let (master_seed, quick, episodes) = scale_of(first);
    if let Some(r) = runs.iter().find(|r| scale_of(r) != scale_of(first)) {
        bail!(
            "{}: the run files disagree: {}/{} run {} has (master seed, quick, episodes) {:?}, {}/{} run {} has {:?}",
            dir.join(experiment.name()).display(),
            first.experiment,
            first.method,
            first.run,
            scale_of(first),
            r.experiment,
            r.method,
            r.run,
            scale_of(r)
        );
    }
    if let Some(s) = seed.filter(|&s| s != master_seed) {
        bail!("--seed {s}, but the run files have master seed {master_seed}");
    }
    let (Some(quick), Some(episodes)) = (quick, episodes) else {
        bail!(
            "{}: a run file lacks its scale (quick, episodes)",
            dir.display()
        );
    };
    let runs_planned = runs.iter().map(|r| r.run + 1).max().unwrap_or(0);
    let p = plan(
        experiment,
        &Scale {
            quick,
            runs: Some(runs_planned),
            episodes: Some(episodes as usize),
            overrides: Overrides::default(),
        },
    )?;
    Ok((p, master_seed))
}
