//! The plans of a reproduction (the catalogue's experiments at a scale, with overrides of the
//! learning constants) and the glue between `bench_tasks::experiments::run` and the run files.

use std::path::Path;

use anyhow::{Context, Result, bail};
use bench_tasks::experiments::{
    self as ex, Experiment, FAITHFUL_DAMPING, FigureRun, LearnerSettings, MethodSettings,
    PaperResult, Profile, Scale as RunsAndEpisodes,
};
use nac::{DeltaScale, ImportanceWeights, StepSize};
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
    /// The protocol every method starts from.
    pub profile: Profile,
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

/// The step rules of Algorithm 2, line 31, by name on the command line.
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    Eq,
    Default,
    clap::ValueEnum,
    serde::Serialize,
    serde::Deserialize,
)]
#[serde(rename_all = "kebab-case")]
pub enum StepRule {
    /// theta += alpha eta, as printed.
    Plain,
    /// theta += alpha eta / |eta|.
    Normalised,
    /// theta += alpha eta / sqrt(eta' (F + eps I) eta).
    #[default]
    Fisher,
    /// theta += alpha eta, shortened to Fisher length cap where it is longer.
    Capped,
}

/// The Fisher length cap of the capped step where a command line switches to that rule
/// without giving one (`--step capped` without `--cap`).
pub const DEFAULT_STEP_CAP: f64 = 1.0;

/// How delta enters the critic, by name on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum DeltaRule {
    /// (A + delta I) w = b.
    Absolute,
    /// (A + N delta I) w = b, N the samples in A.
    PerSample,
}

/// Learning constants that replace the defaults of every method (for sensitivity studies
/// and ablations).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Overrides {
    /// The step size alpha.
    pub alpha: Option<f64>,
    /// The discount gamma.
    pub gamma: Option<f64>,
    /// The regulariser delta.
    pub delta: Option<f64>,
    /// The step rule (keeping alpha, and eps where the rule has one).
    pub step: Option<StepRule>,
    /// eps of the Fisher-normalised or capped step (only where that is the step rule).
    pub damping: Option<f64>,
    /// The Fisher length cap of the capped step (only where that is the step rule).
    pub cap: Option<f64>,
    /// How delta scales with the samples in A.
    pub delta_scale: Option<DeltaRule>,
    /// off-NAC's critic with rho = 1 for every stored step (on-NAC has no importance
    /// weights and is unchanged).
    pub unit_weights: bool,
    /// The physics solver's iterations per step (`SnakeParams::solver_iterations`) of the
    /// learning task and of the test after learning.
    pub solver_iterations: Option<usize>,
}

impl StepRule {
    /// The rule with step length (or factor) `alpha`, for the Fisher rules damping `eps`, and
    /// for the capped step the Fisher length `cap` (the values a rule has no use for are
    /// ignored).
    pub fn step_size(self, alpha: f64, damping: f64, cap: f64) -> StepSize {
        match self {
            StepRule::Plain => StepSize::Plain { alpha },
            StepRule::Normalised => StepSize::Normalised { alpha },
            StepRule::Fisher => StepSize::FisherNormalised { alpha, damping },
            StepRule::Capped => StepSize::Capped {
                alpha,
                cap,
                damping,
            },
        }
    }

    /// Whether the rule has a damping eps.
    pub fn has_damping(self) -> bool {
        matches!(self, StepRule::Fisher | StepRule::Capped)
    }

    /// The name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            StepRule::Plain => "plain",
            StepRule::Normalised => "normalised",
            StepRule::Fisher => "fisher",
            StepRule::Capped => "capped",
        }
    }
}

impl Overrides {
    /// Refuses values no learner accepts, before any run starts.
    pub fn check(&self) -> Result<()> {
        let positive = |v: Option<f64>, what: &str| match v {
            Some(v) if !(v.is_finite() && v > 0.0) => {
                bail!("--{what} must be finite and positive, not {v}")
            }
            _ => Ok(()),
        };
        positive(self.alpha, "alpha")?;
        positive(self.delta, "delta")?;
        positive(self.cap, "cap")?;
        if let Some(g) = self.gamma
            && !(g > 0.0 && g <= 1.0)
        {
            bail!("--gamma must lie in (0, 1], not {g}");
        }
        if let Some(eps) = self.damping
            && !(eps.is_finite() && eps >= 0.0)
        {
            bail!("--damping must be finite and non-negative, not {eps}");
        }
        if let Some(n) = self.solver_iterations {
            // The simulator's own check of the parameter, so that the range lives in one place.
            cpg_snake::SnakeParams {
                solver_iterations: n,
                ..cpg_snake::SnakeParams::default()
            }
            .validate()
            .with_context(|| format!("--solver-iterations {n}"))?;
        }
        Ok(())
    }

    /// Applies the overrides to `settings`.
    pub fn apply(&self, mut settings: MethodSettings) -> MethodSettings {
        if let Some(rule) = self.step {
            let step = &mut settings.constants_mut().step_size;
            let alpha = step.alpha();
            let damping = step.damping().unwrap_or(FAITHFUL_DAMPING);
            let cap = match *step {
                StepSize::Capped { cap, .. } => cap,
                _ => DEFAULT_STEP_CAP,
            };
            *step = rule.step_size(alpha, damping, cap);
        }
        if let Some(eps) = self.damping
            && let StepSize::FisherNormalised { damping, .. } | StepSize::Capped { damping, .. } =
                &mut settings.constants_mut().step_size
        {
            *damping = eps;
        }
        if let Some(c) = self.cap
            && let StepSize::Capped { cap, .. } = &mut settings.constants_mut().step_size
        {
            *cap = c;
        }
        if let Some(a) = self.alpha {
            settings = settings.with_alpha(a);
        }
        if let Some(rule) = self.delta_scale {
            settings.constants_mut().delta_scale = match rule {
                DeltaRule::Absolute => DeltaScale::Absolute,
                DeltaRule::PerSample => DeltaScale::PerSample,
            };
        }
        if self.unit_weights
            && let LearnerSettings::OffNac(c) = &mut settings.learner
        {
            c.importance_weights = ImportanceWeights::Unit;
        }
        if let Some(g) = self.gamma {
            settings = settings.with_gamma(g);
        }
        if let Some(d) = self.delta {
            settings = settings.with_delta(d);
        }
        if let Some(n) = self.solver_iterations {
            settings.task.snake.solver_iterations = n;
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
            settings: scale
                .overrides
                .apply(MethodSettings::with_profile(e.method, scale.profile)),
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
            // Names, labels and the paper's numbers only: the runs' own settings are in
            // their files.
            profile: Profile::FirstReproduction,
            overrides: Overrides::default(),
        },
    )?;
    Ok((p, master_seed))
}

#[cfg(test)]
mod tests {
    use super::*;
    use bench_tasks::experiments::{FAITHFUL_ALPHA, Method};

    fn faithful(method: Method) -> MethodSettings {
        MethodSettings::with_profile(method, Profile::Faithful)
    }

    #[test]
    fn the_step_rule_override_keeps_alpha_and_the_damping_applies_only_to_the_fisher_step() {
        let plain = Overrides {
            step: Some(StepRule::Plain),
            damping: Some(0.5),
            ..Overrides::default()
        };
        let s = plain.apply(faithful(Method::OffNac));
        assert_eq!(
            s.constants().step_size,
            StepSize::Plain {
                alpha: FAITHFUL_ALPHA
            }
        );
        let fisher = Overrides {
            damping: Some(0.5),
            alpha: Some(2.0),
            ..Overrides::default()
        };
        assert_eq!(
            fisher
                .apply(faithful(Method::Hierarchical))
                .constants()
                .step_size,
            StepSize::FisherNormalised {
                alpha: 2.0,
                damping: 0.5
            }
        );
        // From the first reproduction's normalised step to the Fisher step: the profile's
        // damping unless one is given.
        let to_fisher = Overrides {
            step: Some(StepRule::Fisher),
            ..Overrides::default()
        };
        assert_eq!(
            to_fisher
                .apply(MethodSettings::paper(Method::OffNac))
                .constants()
                .step_size,
            StepSize::FisherNormalised {
                alpha: ex::DEFAULT_ALPHA,
                damping: FAITHFUL_DAMPING
            }
        );
        let none = Overrides::default();
        assert_eq!(none.apply(faithful(Method::OnNac)), faithful(Method::OnNac));
        // To the capped step: the profile's alpha and damping, the given cap (or the default
        // one); a cap given without the capped rule changes nothing.
        let capped = |cap| Overrides {
            step: Some(StepRule::Capped),
            cap,
            ..Overrides::default()
        };
        assert_eq!(
            capped(Some(0.3))
                .apply(faithful(Method::Flat32))
                .constants()
                .step_size,
            StepSize::Capped {
                alpha: FAITHFUL_ALPHA,
                cap: 0.3,
                damping: FAITHFUL_DAMPING
            }
        );
        assert_eq!(
            capped(None)
                .apply(faithful(Method::Flat32))
                .constants()
                .step_size,
            StepSize::Capped {
                alpha: FAITHFUL_ALPHA,
                cap: DEFAULT_STEP_CAP,
                damping: FAITHFUL_DAMPING
            }
        );
        let cap_only = Overrides {
            cap: Some(0.3),
            ..Overrides::default()
        };
        assert_eq!(
            cap_only.apply(faithful(Method::OffNac)),
            faithful(Method::OffNac)
        );
    }

    #[test]
    fn unit_weights_change_off_nac_only_and_the_delta_rule_every_method() {
        let o = Overrides {
            unit_weights: true,
            delta_scale: Some(DeltaRule::Absolute),
            ..Overrides::default()
        };
        let off = o.apply(faithful(Method::OffNac));
        let LearnerSettings::OffNac(c) = &off.learner else {
            panic!("off-NAC's settings are not off-NAC's");
        };
        assert_eq!(c.importance_weights, ImportanceWeights::Unit);
        assert_eq!(off.constants().delta_scale, DeltaScale::Absolute);
        let mut on = faithful(Method::OnNac);
        assert_eq!(on.constants().delta_scale, DeltaScale::PerSample);
        let changed = o.apply(on.clone());
        on.constants_mut().delta_scale = DeltaScale::Absolute;
        assert_eq!(changed, on);
    }

    #[test]
    fn the_solver_iterations_change_the_learning_task_and_the_test_and_nothing_else() {
        let o = Overrides {
            solver_iterations: Some(4),
            ..Overrides::default()
        };
        for method in [Method::OffNac, Method::Hierarchical] {
            let mut settings = faithful(method);
            assert_eq!(settings.task.snake.solver_iterations, 1);
            let changed = o.apply(settings.clone());
            assert_eq!(changed.task.snake.solver_iterations, 4);
            assert_eq!(changed.evaluation_task().snake.solver_iterations, 4);
            settings.task.snake.solver_iterations = 4;
            assert_eq!(changed, settings);
        }
        assert!(o.check().is_ok());
    }

    #[test]
    fn bad_overrides_are_refused_before_any_run() {
        let ok = Overrides {
            alpha: Some(0.3),
            gamma: Some(1.0),
            delta: Some(1e-2),
            damping: Some(0.0),
            ..Overrides::default()
        };
        assert!(ok.check().is_ok());
        for bad in [
            Overrides {
                alpha: Some(0.0),
                ..ok
            },
            Overrides {
                delta: Some(f64::NAN),
                ..ok
            },
            Overrides {
                gamma: Some(1.5),
                ..ok
            },
            Overrides {
                damping: Some(-1e-3),
                ..ok
            },
            Overrides {
                cap: Some(0.0),
                ..ok
            },
            Overrides {
                solver_iterations: Some(0),
                ..ok
            },
        ] {
            assert!(bad.check().is_err(), "{bad:?} was accepted");
        }
    }

    #[test]
    fn the_plan_starts_every_method_from_the_profile() {
        let scale = Scale {
            quick: true,
            runs: None,
            episodes: None,
            profile: Profile::Faithful,
            overrides: Overrides::default(),
        };
        let p = plan(Experiment::Table4, &scale).unwrap();
        for m in &p.methods {
            assert_eq!(m.settings, faithful(m.settings.method));
        }
    }
}
