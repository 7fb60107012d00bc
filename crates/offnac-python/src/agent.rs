//! The learner behind `offnac.agents.OffNAC`, `OnNAC`, `Reinforce`, `GPOMDP` and `ENAC`:
//! nac's off-NAC (Algorithm 2), on-NAC or an episodic policy-gradient baseline
//! (`nac::PolicyGradient`) driving a Gymnasium environment that Python steps.
//!
//! Everything that learns is Rust: the trajectory store, the importance weights, the critic,
//! the step rules, the exploration meta-control and the start weights, and also the feature
//! map and the observation normaliser. Python only steps the environment: an episode runs
//! with the GIL released, and each environment step takes it back for the one call of
//! `env.step` (`GymTask` below is the `nac::Environment` that does so).

use std::sync::Mutex;

use bench_tasks::experiments::{
    LearnerSettings, Method, MethodSettings, PolicyForm, Profile, RunStart, run_start,
};
use hier_policy::{CpgObservation, FlatCpgPolicy};
use nac::{
    ActionBounds, Bounds, DeltaScale, EpisodeRecord, Exploration, FeatureMap, Featurised,
    FourierBasis, GradientEstimator, Iteration, Learner, LearningConstants, LinearBasis,
    LinearGaussian, LinearSoftmax, NacError, OffNac, OffNacConfig, OnNac, OnNacConfig, Policy,
    PolicyGradient, PolicyGradientConfig, RadialBasis, RunningNormaliser, Step, StepInfo, StepSize,
    TileCoding,
};
use numpy::{PyArray1, PyReadonlyArray1};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyString, PyTuple};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

pub(crate) type Map = Box<dyn FeatureMap + Send + Sync>;
type Discrete = Featurised<Map, LinearSoftmax>;
type Continuous = Featurised<Map, LinearGaussian>;

/// The largest number of unknowns (value weights and policy parameters) the agent's critic
/// may have: A is dense, q x q, built from every stored step, so q = 4096 already means a
/// 134 MB matrix and about 17 million operations per stored step.
pub const MAX_CRITIC_DIM: usize = 4096;

/// The learner and its policy family.
enum Inner {
    OffDiscrete(OffNac<Discrete>),
    OnDiscrete(OnNac<Discrete>),
    OffContinuous(OffNac<Continuous>),
    OnContinuous(OnNac<Continuous>),
    OffPaper(OffNac<FlatCpgPolicy>),
    OnPaper(OnNac<FlatCpgPolicy>),
    PgDiscrete(PolicyGradient<Discrete>),
    PgContinuous(PolicyGradient<Continuous>),
    PgPaper(PolicyGradient<FlatCpgPolicy>),
}

/// Calls `$body` with `$l` bound to the learner, whatever its type.
macro_rules! with_learner {
    ($inner:expr, $l:ident => $body:expr) => {
        match $inner {
            Inner::OffDiscrete($l) => $body,
            Inner::OnDiscrete($l) => $body,
            Inner::OffContinuous($l) => $body,
            Inner::OnContinuous($l) => $body,
            Inner::OffPaper($l) => $body,
            Inner::OnPaper($l) => $body,
            Inner::PgDiscrete($l) => $body,
            Inner::PgContinuous($l) => $body,
            Inner::PgPaper($l) => $body,
        }
    };
}

/// What the agent keeps besides the learner.
struct State {
    inner: Inner,
    rng: ChaCha8Rng,
    normaliser: Option<RunningNormaliser>,
    /// The bounds that clip a continuous action before the environment sees it.
    action_bounds: Option<ActionBounds>,
    /// The seed of the first `reset`, used once.
    reset_seed: Option<u64>,
    /// The last observation (normalised) if the next learner episode may continue from it.
    resume: Option<Vec<f64>>,
    /// The paper's continuation of a crank episode (`reset(options={"continue": True})`).
    paper: bool,
    /// Environment steps so far.
    steps: u64,
    /// Return and length of the environment episode under way.
    env_return: f64,
    env_length: u64,
}

/// The learner of `offnac.agents`; see `python/offnac/agents.py` for the Python API.
#[pyclass(module = "offnac._native")]
pub struct NativeAgent {
    state: Mutex<State>,
    observation_dim: usize,
    /// Some(n) for n discrete actions, None for continuous ones.
    discrete: Option<usize>,
    task_seed: Option<u64>,
}

/// A constant of the agent's constructor, as Python passed it.
fn constant(constants: &Bound<'_, PyDict>, name: &str, default: f64) -> PyResult<f64> {
    match constants.get_item(name)? {
        None => Ok(default),
        Some(v) => {
            let value: f64 = v
                .extract()
                .map_err(|_| PyValueError::new_err(format!("{name} must be a number, got {v}")))?;
            if value.is_nan() {
                return Err(PyValueError::new_err(format!("{name} is NaN")));
            }
            Ok(value)
        }
    }
}

/// A count of the agent's constructor.
fn count(constants: &Bound<'_, PyDict>, name: &str, default: usize) -> PyResult<usize> {
    match constants.get_item(name)? {
        None => Ok(default),
        Some(v) => v.extract::<usize>().map_err(|_| {
            PyValueError::new_err(format!("{name} must be a non-negative integer, got {v}"))
        }),
    }
}

pub(crate) fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// The learning constants from Python's keyword arguments, over the defaults that
/// `docs/agents.md` explains (chosen on CartPole-v1 with validation seeds).
fn learning_constants(constants: &Bound<'_, PyDict>) -> PyResult<LearningConstants> {
    let alpha = constant(constants, "alpha", 0.3)?;
    let damping = constant(constants, "damping", 1e-3)?;
    let step: String = match constants.get_item("step")? {
        None => "fisher".into(),
        Some(v) => v
            .extract()
            .map_err(|_| PyValueError::new_err(format!("step must be a string, got {v}")))?,
    };
    let step_size = match step.as_str() {
        "fisher" => StepSize::FisherNormalised { alpha, damping },
        "normalised" | "normalized" => StepSize::Normalised { alpha },
        "plain" => StepSize::Plain { alpha },
        "capped" => StepSize::Capped {
            alpha,
            cap: constant(constants, "cap", 0.3)?,
            damping,
        },
        other => {
            return Err(PyValueError::new_err(format!(
                "step must be \"fisher\", \"normalised\", \"plain\" or \"capped\", got {other:?}"
            )));
        }
    };
    let delta_scale = match constants.get_item("delta_scale")? {
        None => DeltaScale::PerSample,
        Some(v) => match v
            .extract::<String>()
            .map_err(|_| PyValueError::new_err(format!("delta_scale must be a name, got {v}")))?
            .as_str()
        {
            "per_sample" => DeltaScale::PerSample,
            "absolute" => DeltaScale::Absolute,
            other => {
                return Err(PyValueError::new_err(format!(
                    "delta_scale must be \"per_sample\" or \"absolute\", got {other:?}"
                )));
            }
        },
    };
    Ok(LearningConstants {
        step_size,
        gamma: constant(constants, "gamma", 0.99)?,
        lambda: constant(constants, "lambda_", 0.99)?,
        delta: constant(constants, "delta", 1e-3)?,
        delta_scale,
        max_steps: count(constants, "max_steps", 100_000)?,
        ..LearningConstants::default()
    })
}

/// The feature map named by `spec` (a dict with "name" and its parameters) over `bounds`.
pub(crate) fn feature_map(spec: &Bound<'_, PyDict>, bounds: Bounds) -> PyResult<Map> {
    let name: String = match spec.get_item("name")? {
        Some(v) => v.extract()?,
        None => "linear".into(),
    };
    let map: Map = match name.as_str() {
        "linear" => Box::new(LinearBasis::new(bounds)),
        "fourier" => {
            let order = count(spec, "order", 3)?;
            let coupled = match spec.get_item("coupled")? {
                Some(v) => v.extract::<bool>()?,
                None => true,
            };
            Box::new(
                if coupled {
                    FourierBasis::new(bounds, order)
                } else {
                    FourierBasis::uncoupled(bounds, order)
                }
                .map_err(value_error)?,
            )
        }
        "rbf" => Box::new(
            RadialBasis::grid(
                bounds,
                count(spec, "per_dim", 5)?,
                constant(spec, "width", 0.2)?,
            )
            .map_err(value_error)?,
        ),
        "tiles" => Box::new(
            TileCoding::new(bounds, count(spec, "tilings", 8)?, count(spec, "tiles", 4)?)
                .map_err(value_error)?,
        ),
        other => {
            return Err(PyValueError::new_err(format!(
                "features must be \"linear\", \"fourier\", \"rbf\" or \"tiles\", got {other:?}"
            )));
        }
    };
    Ok(map)
}

/// An error of the learner as the Python exception it came from (an environment's own
/// exception is re-raised as it was) or a `ValueError`.
fn learner_error(e: NacError) -> PyErr {
    match e {
        NacError::Environment { source, .. } => match source.downcast::<PyErr>() {
            Ok(err) => *err,
            Err(other) => PyRuntimeError::new_err(other.to_string()),
        },
        other => PyValueError::new_err(other.to_string()),
    }
}

/// Off-NAC's configuration: the shared constants and K, K0, M, sigma.
fn off_config(
    constants: &Bound<'_, PyDict>,
    shared: LearningConstants,
) -> PyResult<nac::ValidOffNacConfig> {
    OffNacConfig {
        constants: shared,
        capacity: count(constants, "capacity", 10)?,
        initial_trajectories: count(constants, "initial_trajectories", 0)?,
        iterations: count(constants, "iterations", 1)?,
        exploration: Exploration::Constant {
            sigma: constant(constants, "sigma", 0.1)?,
        },
        ..OffNacConfig::default()
    }
    .validate()
    .map_err(value_error)
}

/// On-NAC's configuration: the shared constants and the forgetting factor beta.
fn on_config(
    constants: &Bound<'_, PyDict>,
    shared: LearningConstants,
) -> PyResult<nac::ValidOnNacConfig> {
    OnNacConfig {
        constants: shared,
        forgetting: constant(constants, "beta", 0.9)?,
    }
    .validate()
    .map_err(value_error)
}

/// The episodic baseline's configuration: the shared constants, the estimator, N, whether it
/// uses its baseline and eNAC's ridge.
fn pg_config(
    constants: &Bound<'_, PyDict>,
    shared: LearningConstants,
    estimator: GradientEstimator,
) -> PyResult<nac::ValidPolicyGradientConfig> {
    let defaults = PolicyGradientConfig::default();
    let baseline = match constants.get_item("baseline")? {
        None => defaults.baseline,
        Some(v) => v.extract::<bool>().map_err(|_| {
            PyValueError::new_err(format!("baseline must be True or False, got {v}"))
        })?,
    };
    PolicyGradientConfig {
        constants: shared,
        estimator,
        episodes_per_update: count(
            constants,
            "episodes_per_update",
            defaults.episodes_per_update,
        )?,
        baseline,
        ridge: constant(constants, "ridge", defaults.ridge)?,
    }
    .validate()
    .map_err(value_error)
}

/// The estimator of a baseline's method name, None for "off" and "on".
fn estimator(method: &str) -> Option<GradientEstimator> {
    match method {
        "reinforce" => Some(GradientEstimator::Reinforce),
        "gpomdp" => Some(GradientEstimator::Gpomdp),
        "enac" => Some(GradientEstimator::Enac),
        _ => None,
    }
}

/// The learner of `method` ("off", "on" or a baseline's name) for `policy` from `theta0`, as
/// the variant that `off`, `on` or `pg` makes of it.
fn learner<P: Policy>(
    method: &str,
    policy: P,
    theta0: Vec<f64>,
    constants: &Bound<'_, PyDict>,
    shared: LearningConstants,
    off: fn(OffNac<P>) -> Inner,
    on: fn(OnNac<P>) -> Inner,
    pg: fn(PolicyGradient<P>) -> Inner,
) -> PyResult<Inner> {
    Ok(match (method, estimator(method)) {
        ("off", _) => {
            off(OffNac::new(policy, theta0, off_config(constants, shared)?).map_err(value_error)?)
        }
        (_, Some(e)) => pg(
            PolicyGradient::new(policy, theta0, pg_config(constants, shared, e)?)
                .map_err(value_error)?,
        ),
        _ => on(OnNac::new(policy, theta0, on_config(constants, shared)?).map_err(value_error)?),
    })
}

/// The method names the agent accepts.
const METHODS: [&str; 5] = ["off", "on", "reinforce", "gpomdp", "enac"];

/// The Python class of a method name, for messages.
fn class_name(method: &str) -> &'static str {
    match method {
        "off" => "OffNAC",
        "on" => "OnNAC",
        "reinforce" => "Reinforce",
        "gpomdp" => "GPOMDP",
        _ => "ENAC",
    }
}

/// Refuses keyword arguments the agent does not know, naming them.
fn check_names(constants: &Bound<'_, PyDict>, method: &str) -> PyResult<()> {
    const SHARED: [&str; 9] = [
        "alpha",
        "damping",
        "step",
        "cap",
        "delta_scale",
        "gamma",
        "lambda_",
        "delta",
        "max_steps",
    ];
    let own: &[&str] = match method {
        "off" => &["capacity", "initial_trajectories", "iterations", "sigma"],
        "on" => &["beta"],
        _ => &["episodes_per_update", "baseline", "ridge"],
    };
    for (key, value) in constants.iter() {
        let key: String = key.extract()?;
        if !(SHARED.contains(&key.as_str()) || own.contains(&key.as_str())) {
            return Err(PyValueError::new_err(format!(
                "unknown constant {key:?} for {}",
                class_name(method)
            )));
        }
        if key == "baseline" {
            // A flag, checked by pg_config.
            continue;
        }
        // A number (not a bool, which Python would take for 0 or 1) or, for the rules, a name.
        let number = !value.is_instance_of::<PyBool>()
            && (value.extract::<f64>().is_ok() || value.is_instance_of::<PyString>());
        if !number {
            return Err(PyValueError::new_err(format!(
                "{key} must be a number (or, for step and delta_scale, a name), got {value}"
            )));
        }
        if value.extract::<f64>().is_ok_and(f64::is_nan) {
            return Err(PyValueError::new_err(format!("{key} is NaN")));
        }
    }
    Ok(())
}

#[pymethods]
impl NativeAgent {
    /// An agent for observations of `observation_dim` numbers, with `n_actions` discrete
    /// actions or (when it is None) continuous actions in the box [`action_low`,
    /// `action_high`]. The feature map works on observations normalised online (clipped to
    /// [-3, 3]) when `normalise` is set, otherwise on the box [`observation_low`,
    /// `observation_high`].
    #[new]
    #[pyo3(signature = (method, observation_dim, n_actions, action_low, action_high, normalise, observation_low, observation_high, features, constants, seed))]
    fn new(
        method: &str,
        observation_dim: usize,
        n_actions: Option<usize>,
        action_low: Option<Vec<f64>>,
        action_high: Option<Vec<f64>>,
        normalise: bool,
        observation_low: Option<Vec<f64>>,
        observation_high: Option<Vec<f64>>,
        features: &Bound<'_, PyDict>,
        constants: &Bound<'_, PyDict>,
        seed: u64,
    ) -> PyResult<Self> {
        if !METHODS.contains(&method) {
            return Err(PyValueError::new_err(format!(
                "method must be one of {METHODS:?}, got {method:?}"
            )));
        }
        check_names(constants, method)?;
        if observation_dim == 0 {
            return Err(PyValueError::new_err(
                "observation_space: the observations have no numbers",
            ));
        }
        let bounds = if normalise {
            Bounds::symmetric(observation_dim, 3.0).map_err(value_error)?
        } else {
            Bounds::new(
                observation_low.unwrap_or_default(),
                observation_high.unwrap_or_default(),
            )
            .map_err(|e| PyValueError::new_err(format!("observation_space: {e}")))?
        };
        let normaliser = if normalise {
            Some(RunningNormaliser::new(observation_dim, 3.0).map_err(value_error)?)
        } else {
            None
        };
        let map = feature_map(features, bounds)?;
        let n = map.output_dim();
        // The critic solves for q = n value weights and the policy's parameters at once, with a
        // dense q x q matrix built from every stored step: beyond a few thousand unknowns it
        // takes gigabytes and minutes per iteration.
        let parameters = match n_actions {
            Some(a) => a.saturating_sub(1).saturating_mul(n),
            None => action_low
                .as_ref()
                .map_or(0, Vec::len)
                .saturating_mul(n + 1),
        };
        let q = n.saturating_add(parameters);
        if q > MAX_CRITIC_DIM {
            return Err(PyValueError::new_err(format!(
                "features: the map gives {n} features, so the critic would solve for {q} unknowns \
                 (a {q} x {q} matrix of {:.1} GB); at most {MAX_CRITIC_DIM} are allowed: choose a \
                 smaller map (a lower order, fewer centres or tiles, or the uncoupled Fourier basis)",
                (q as f64).powi(2) * 8e-9
            )));
        }
        let shared = learning_constants(constants)?;
        let (inner, action_bounds) = match n_actions {
            Some(actions) => {
                let policy =
                    Featurised::new(map, LinearSoftmax::new(actions, n).map_err(value_error)?)
                        .map_err(value_error)?;
                let theta0 = vec![0.0; policy.parameter_dim()];
                let inner = learner(
                    method,
                    policy,
                    theta0,
                    constants,
                    shared,
                    Inner::OffDiscrete,
                    Inner::OnDiscrete,
                    Inner::PgDiscrete,
                )?;
                (inner, None)
            }
            None => {
                let bounds = ActionBounds::new(
                    action_low.unwrap_or_default(),
                    action_high.unwrap_or_default(),
                )
                .map_err(|e| PyValueError::new_err(format!("action_space: {e}")))?;
                let gaussian = LinearGaussian::new(bounds.dim(), n).map_err(value_error)?;
                // The initial spread: half the action range where it is finite, else 1.
                let mut theta0 = gaussian.initial_theta(1.0).map_err(value_error)?;
                for (k, (l, h)) in bounds.low().iter().zip(bounds.high()).enumerate() {
                    let range = h - l;
                    if range.is_finite() && range > 0.0 {
                        theta0[gaussian.log_std_offset() + k] = (0.5 * range).ln();
                    }
                }
                let policy = Featurised::new(map, gaussian).map_err(value_error)?;
                let inner = learner(
                    method,
                    policy,
                    theta0,
                    constants,
                    shared,
                    Inner::OffContinuous,
                    Inner::OnContinuous,
                    Inner::PgContinuous,
                )?;
                (inner, Some(bounds))
            }
        };
        Ok(Self {
            state: Mutex::new(State {
                inner,
                rng: ChaCha8Rng::seed_from_u64(seed),
                normaliser,
                action_bounds,
                reset_seed: Some(seed),
                resume: None,
                paper: false,
                steps: 0,
                env_return: 0.0,
                env_length: 0,
            }),
            observation_dim,
            discrete: n_actions,
            task_seed: None,
        })
    }

    /// The learner of run `seed` of `method` (`"off-nac"` or `"on-nac"` of Table 1, or any
    /// flat-policy method of the catalogue) under `profile`, as `cargo xtask reproduce`
    /// builds it: the same theta_0, constants and random numbers. Drive it on
    /// `OffNac/CrankCoursePaper-v0` reset with [`NativeAgent::task_seed`] to compute the
    /// same run.
    #[staticmethod]
    #[pyo3(signature = (method, seed, profile = "tuned"))]
    fn paper(method: &str, seed: u64, profile: &str) -> PyResult<Self> {
        let (_, start, inner) = paper_start(method, seed, profile)?;
        Ok(Self::on_paper(inner, start))
    }

    /// An episodic policy-gradient baseline (`method` "reinforce", "gpomdp" or "enac") on
    /// the crank course under the paper's protocol, from the start of Table 1's off-NAC run
    /// `seed`: the four-parameter flat CPG policy, the same theta_0, task seed and random
    /// numbers, and its gamma and T unless `constants` sets them. The step rule and the
    /// baseline's own constants come from `constants`, as for the constructor.
    #[staticmethod]
    #[pyo3(signature = (method, seed, constants))]
    fn paper_baseline(method: &str, seed: u64, constants: &Bound<'_, PyDict>) -> PyResult<Self> {
        let Some(e) = estimator(method) else {
            return Err(PyValueError::new_err(format!(
                "method must be \"reinforce\", \"gpomdp\" or \"enac\", got {method:?}"
            )));
        };
        check_names(constants, method)?;
        let (settings, start) = paper_settings("off-nac", seed, "tuned")?;
        let mut shared = learning_constants(constants)?;
        let paper = settings.constants();
        if constants.get_item("gamma")?.is_none() {
            shared.gamma = paper.gamma;
        }
        if constants.get_item("max_steps")?.is_none() {
            shared.max_steps = paper.max_steps;
        }
        let learner = PolicyGradient::new(
            FlatCpgPolicy::four(),
            start.theta0.clone(),
            pg_config(constants, shared, e)?,
        )
        .map_err(value_error)?;
        Ok(Self::on_paper(Inner::PgPaper(learner), start))
    }

    /// The number of discrete actions, or None for continuous actions.
    #[getter]
    fn n_actions(&self) -> Option<usize> {
        self.discrete
    }

    /// The task seed of a [`NativeAgent::paper`] agent (None otherwise).
    #[getter]
    fn task_seed(&self) -> Option<u64> {
        self.task_seed
    }

    /// Environment steps taken so far.
    #[getter]
    fn num_timesteps(&self) -> u64 {
        self.lock().steps
    }

    /// One learning episode in `env`, stopping early once `max_env_steps` more steps have
    /// run (the next call then continues the environment's episode); returns its record as
    /// a dict. The GIL is released while the learner works.
    fn run_episode<'py>(
        &self,
        py: Python<'py>,
        env: Bound<'py, PyAny>,
        max_env_steps: u64,
    ) -> PyResult<Bound<'py, PyDict>> {
        let env = env.unbind();
        let dim = self.observation_dim;
        let mut state = self.lock();
        let state = &mut *state;
        let budget = state.steps.saturating_add(max_env_steps.max(1));
        let (record, finished) = py.detach(|| -> PyResult<_> {
            let mut task = GymTask {
                env,
                state_steps: &mut state.steps,
                budget,
                dim,
                normaliser: state.normaliser.as_mut(),
                action_bounds: state.action_bounds.as_ref(),
                reset_seed: &mut state.reset_seed,
                resume: &mut state.resume,
                env_return: &mut state.env_return,
                env_length: &mut state.env_length,
                finished: Vec::new(),
            };
            let rng = &mut state.rng;
            let record = match &mut state.inner {
                Inner::OffDiscrete(l) => l.run_episode(&mut task, rng),
                Inner::OnDiscrete(l) => l.run_episode(&mut task, rng),
                Inner::OffContinuous(l) => l.run_episode(&mut Continuous_(&mut task), rng),
                Inner::OnContinuous(l) => l.run_episode(&mut Continuous_(&mut task), rng),
                Inner::OffPaper(l) => l.run_episode(&mut Paper(&mut task), rng),
                Inner::OnPaper(l) => l.run_episode(&mut Paper(&mut task), rng),
                Inner::PgDiscrete(l) => l.run_episode(&mut task, rng),
                Inner::PgContinuous(l) => l.run_episode(&mut Continuous_(&mut task), rng),
                Inner::PgPaper(l) => l.run_episode(&mut Paper(&mut task), rng),
            }
            .map_err(learner_error)?;
            Ok((record, task.finished))
        })?;
        record_dict(py, &record, &finished)
    }

    /// The action for one observation: the most probable action (discrete) or the mean
    /// (continuous, clipped to the action box) when `deterministic`, a draw otherwise.
    fn predict<'py>(
        &self,
        py: Python<'py>,
        observation: &Bound<'py, PyAny>,
        deterministic: bool,
    ) -> PyResult<Bound<'py, PyAny>> {
        let mut state = self.lock();
        let state = &mut *state;
        let mut x = observation_vector(observation, self.observation_dim, "observation")?;
        if state.paper {
            return Err(PyValueError::new_err(
                "predict needs the paper's raw observation (Lambda, d, nu); use the crank agent's run_episode",
            ));
        }
        if let Some(n) = &state.normaliser {
            n.normalise(&mut x);
        }
        match &state.inner {
            Inner::OffDiscrete(l) => discrete_action(py, l, &x, deterministic, &mut state.rng),
            Inner::OnDiscrete(l) => discrete_action(py, l, &x, deterministic, &mut state.rng),
            Inner::OffContinuous(l) => continuous_action(
                py,
                l,
                &x,
                deterministic,
                state.action_bounds.as_ref(),
                &mut state.rng,
            ),
            Inner::OnContinuous(l) => continuous_action(
                py,
                l,
                &x,
                deterministic,
                state.action_bounds.as_ref(),
                &mut state.rng,
            ),
            Inner::PgDiscrete(l) => discrete_action(py, l, &x, deterministic, &mut state.rng),
            Inner::PgContinuous(l) => continuous_action(
                py,
                l,
                &x,
                deterministic,
                state.action_bounds.as_ref(),
                &mut state.rng,
            ),
            Inner::OffPaper(_) | Inner::OnPaper(_) | Inner::PgPaper(_) => Err(
                PyValueError::new_err("predict is not available for the paper's crank agent"),
            ),
        }
    }

    /// theta.
    fn theta(&self) -> Vec<f64> {
        with_learner!(&self.lock().inner, l => l.theta().to_vec())
    }

    /// Sets theta (after checking its length and values).
    fn set_theta(&self, theta: Vec<f64>) -> PyResult<()> {
        with_learner!(&mut self.lock().inner, l => l.set_theta(&theta)).map_err(value_error)
    }

    /// The normaliser's state (count, mean, variance), or None.
    fn normaliser_state(&self) -> Option<(f64, Vec<f64>, Vec<f64>)> {
        self.lock()
            .normaliser
            .as_ref()
            .map(|n| (n.count(), n.mean().to_vec(), n.variance()))
    }

    /// Restores the normaliser's state (from [`NativeAgent::normaliser_state`]).
    fn set_normaliser_state(&self, count: f64, mean: Vec<f64>, variance: Vec<f64>) -> PyResult<()> {
        let mut state = self.lock();
        let Some(n) = state.normaliser.as_mut() else {
            return Err(PyValueError::new_err(
                "this agent does not normalise observations",
            ));
        };
        n.restore(count, &mean, &variance).map_err(value_error)
    }

    /// Freezes (or thaws) the normaliser's statistics.
    fn freeze_normaliser(&self, frozen: bool) {
        if let Some(n) = self.lock().normaliser.as_mut() {
            n.set_frozen(frozen);
        }
    }
}

impl NativeAgent {
    /// An agent of `inner` on the crank course under the paper's protocol, from `start`: its
    /// learner's random numbers and the task seed of the first reset.
    fn on_paper(inner: Inner, start: RunStart) -> Self {
        Self {
            state: Mutex::new(State {
                inner,
                rng: start.learner_rng,
                normaliser: None,
                action_bounds: None,
                reset_seed: Some(start.task_seed),
                resume: None,
                paper: true,
                steps: 0,
                env_return: 0.0,
                env_length: 0,
            }),
            observation_dim: 3,
            discrete: Some(2),
            task_seed: Some(start.task_seed),
        }
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, State> {
        // A panic cannot leave the state half-written in a way later calls would misread:
        // every field is written whole. Recover the guard.
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }
}

fn discrete_action<'py, L: Learner>(
    py: Python<'py>,
    learner: &L,
    x: &Vec<f64>,
    deterministic: bool,
    rng: &mut ChaCha8Rng,
) -> PyResult<Bound<'py, PyAny>>
where
    L::Policy: Policy<Observation = Vec<f64>, Action = usize>,
{
    let policy = learner.policy();
    let mut encoding = vec![0.0; policy.encoding_dim()];
    policy.encode(x, &mut encoding);
    let theta = learner.theta();
    let action = if deterministic {
        (0..policy.action_count())
            .map(|a| (a, policy.log_probability(theta, &encoding, &a)))
            .fold((0, f64::NEG_INFINITY), |b, n| if n.1 > b.1 { n } else { b })
            .0
    } else {
        policy.sample(theta, &encoding, rng)
    };
    Ok(action.into_pyobject(py)?.into_any())
}

fn continuous_action<'py, L: Learner<Policy = Continuous>>(
    py: Python<'py>,
    learner: &L,
    x: &Vec<f64>,
    deterministic: bool,
    bounds: Option<&ActionBounds>,
    rng: &mut ChaCha8Rng,
) -> PyResult<Bound<'py, PyAny>> {
    let policy = learner.policy();
    let mut encoding = vec![0.0; policy.encoding_dim()];
    policy.encode(x, &mut encoding);
    let theta = learner.theta();
    let mut action = if deterministic {
        policy.inner().mean_action(theta, &encoding)
    } else {
        policy.sample(theta, &encoding, rng)
    };
    if let Some(bounds) = bounds {
        bounds.clip(&mut action);
    }
    Ok(PyArray1::from_vec(py, action).into_any())
}

/// An observation as a vector of `dim` finite numbers; a `ValueError` names `what`
/// otherwise.
pub(crate) fn observation_vector(
    o: &Bound<'_, PyAny>,
    dim: usize,
    what: &str,
) -> PyResult<Vec<f64>> {
    let x: Vec<f64> = if let Ok(a) = o.extract::<PyReadonlyArray1<f64>>() {
        a.as_slice()?.to_vec()
    } else if let Ok(a) = o.extract::<PyReadonlyArray1<f32>>() {
        a.as_slice()?.iter().map(|&v| f64::from(v)).collect()
    } else {
        let flat = o
            .py()
            .import("numpy")?
            .call_method1("asarray", (o, "float64"))?
            .call_method0("ravel")?;
        flat.extract::<PyReadonlyArray1<f64>>()?
            .as_slice()?
            .to_vec()
    };
    if x.len() != dim {
        return Err(PyValueError::new_err(format!(
            "{what} has {} numbers, but the observation space has {dim}: the environment's observations must match its observation_space",
            x.len()
        )));
    }
    if let Some(k) = x.iter().position(|v| !v.is_finite()) {
        return Err(PyValueError::new_err(format!(
            "{what} entry {k} is {}, not finite",
            x[k]
        )));
    }
    Ok(x)
}

/// A Gymnasium environment as a `nac::Environment`, for one learner episode.
struct GymTask<'a> {
    env: Py<PyAny>,
    state_steps: &'a mut u64,
    budget: u64,
    dim: usize,
    normaliser: Option<&'a mut RunningNormaliser>,
    action_bounds: Option<&'a ActionBounds>,
    reset_seed: &'a mut Option<u64>,
    resume: &'a mut Option<Vec<f64>>,
    env_return: &'a mut f64,
    env_length: &'a mut u64,
    /// (return, length) of every environment episode that ended in this learner episode.
    finished: Vec<(f64, u64)>,
}

/// What one `env.step` returned, parsed.
struct Parsed {
    observation: Vec<f64>,
    reward: f64,
    terminated: bool,
    truncated: bool,
}

impl GymTask<'_> {
    /// `env.reset(seed=..., options=...)` and its observation (or the paper's raw one).
    fn reset(&mut self, continue_: bool, paper: bool) -> PyResult<Vec<f64>> {
        Python::attach(|py| {
            let kwargs = PyDict::new(py);
            kwargs.set_item("seed", self.reset_seed.take())?;
            if paper {
                let options = PyDict::new(py);
                options.set_item("continue", continue_)?;
                kwargs.set_item("options", options)?;
            }
            let out = self.env.bind(py).call_method("reset", (), Some(&kwargs))?;
            let out = out.cast::<PyTuple>().map_err(|_| {
                PyValueError::new_err("env.reset() must return (observation, info)")
            })?;
            let observation = if paper {
                raw_observation(&out.get_item(1)?)?
            } else {
                observation_vector(
                    &out.get_item(0)?,
                    self.dim,
                    "the observation of env.reset()",
                )?
            };
            Ok(observation)
        })
    }

    /// `env.step(action)`, parsed.
    fn call_step(&mut self, action: Action<'_>) -> PyResult<Parsed> {
        let parsed = Python::attach(|py| -> PyResult<Parsed> {
            let action: Bound<'_, PyAny> = match action {
                Action::Discrete(a) => a.into_pyobject(py)?.into_any(),
                Action::Continuous(a) => {
                    let mut a = a.to_vec();
                    if let Some(bounds) = self.action_bounds {
                        bounds.clip(&mut a);
                    }
                    PyArray1::from_vec(py, a).into_any()
                }
            };
            let out = self.env.bind(py).call_method1("step", (action,))?;
            let out = out.cast::<PyTuple>().map_err(|_| {
                PyValueError::new_err(
                    "env.step() must return (observation, reward, terminated, truncated, info)",
                )
            })?;
            if out.len() != 5 {
                return Err(PyValueError::new_err(format!(
                    "env.step() returned {} values, but Gymnasium's API has 5 (observation, reward, terminated, truncated, info)",
                    out.len()
                )));
            }
            let reward: f64 = out
                .get_item(1)?
                .extract()
                .map_err(|_| PyValueError::new_err("env.step(): the reward must be a number"))?;
            let terminated: bool = out.get_item(2)?.extract()?;
            let truncated: bool = out.get_item(3)?.extract()?;
            let observation =
                observation_vector(&out.get_item(0)?, self.dim, "the observation of env.step()")?;
            if !reward.is_finite() {
                return Err(PyValueError::new_err(format!(
                    "env.step() returned the reward {reward}, which is not finite"
                )));
            }
            Ok(Parsed {
                observation,
                reward,
                terminated,
                truncated,
            })
        })?;
        *self.state_steps += 1;
        *self.env_return += parsed.reward;
        *self.env_length += 1;
        if parsed.terminated || parsed.truncated {
            self.finished.push((*self.env_return, *self.env_length));
            *self.env_return = 0.0;
            *self.env_length = 0;
        }
        Ok(parsed)
    }

    /// The next `nac::Step`, its observation normalised; remembers whether the next learner
    /// episode may continue from it.
    fn finish(&mut self, mut p: Parsed) -> Step<Vec<f64>> {
        if let Some(n) = self.normaliser.as_mut() {
            n.update_and_normalise(&mut p.observation);
        }
        let out_of_budget = *self.state_steps >= self.budget;
        if p.terminated || p.truncated {
            *self.resume = None;
        } else {
            // Reuse the kept buffer: this runs at every step, and is read once per episode.
            let kept = self.resume.get_or_insert_with(Vec::new);
            kept.clear();
            kept.extend_from_slice(&p.observation);
        }
        Step {
            observation: p.observation,
            reward: p.reward,
            terminal: p.terminated,
            truncated: p.truncated || out_of_budget,
            info: StepInfo::default(),
        }
    }

    /// `env.step_raw(action)` of the paper's crank course as the learner's step. The task's
    /// own length is the learner's T: the learner stops there by its step count, as in a
    /// reproduction, so the length is not reported as a truncation.
    fn call_step_raw(&mut self, action: usize) -> PyResult<Step<CpgObservation>> {
        let out = Python::attach(|py| -> PyResult<_> {
            self.env
                .bind(py)
                .call_method1("step_raw", (action,))?
                .extract::<(f64, f64, f64, f64, bool, bool, bool, bool)>()
        })?;
        let (lambda, d, nu, reward, terminal, _length, collision, success) = out;
        *self.state_steps += 1;
        Ok(Step {
            observation: CpgObservation { lambda, d, nu },
            reward,
            terminal,
            truncated: false,
            info: StepInfo { collision, success },
        })
    }

    fn start_generic(&mut self) -> PyResult<Vec<f64>> {
        let mut x = self.reset(false, false)?;
        *self.env_return = 0.0;
        *self.env_length = 0;
        if let Some(n) = self.normaliser.as_mut() {
            n.update_and_normalise(&mut x);
        }
        Ok(x)
    }
}

enum Action<'a> {
    Discrete(usize),
    Continuous(&'a [f64]),
}

/// (Lambda, d, nu) from the paper environment's `info["raw"]`.
fn raw_observation(info: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
    let raw: (f64, f64, f64) = info
        .get_item("raw")
        .and_then(|v| v.extract())
        .map_err(|_| {
            PyValueError::new_err(
                "the paper agent needs info[\"raw\"] = (Lambda, d, nu): use OffNac/CrankCoursePaper-v0",
            )
        })?;
    Ok(vec![raw.0, raw.1, raw.2])
}

impl nac::Environment for GymTask<'_> {
    type Observation = Vec<f64>;
    type Action = usize;
    type Error = PyErr;

    fn start<R: rand::Rng + ?Sized>(&mut self, _: &mut R) -> PyResult<Vec<f64>> {
        self.start_generic()
    }

    fn resume(&mut self) -> Option<Vec<f64>> {
        self.resume.take()
    }

    fn step<R: rand::Rng + ?Sized>(
        &mut self,
        action: &usize,
        _: &mut R,
    ) -> PyResult<Step<Vec<f64>>> {
        let parsed = self.call_step(Action::Discrete(*action))?;
        Ok(self.finish(parsed))
    }
}

/// The same task with continuous actions.
struct Continuous_<'t, 'a>(&'t mut GymTask<'a>);

impl nac::Environment for Continuous_<'_, '_> {
    type Observation = Vec<f64>;
    type Action = Vec<f64>;
    type Error = PyErr;

    fn start<R: rand::Rng + ?Sized>(&mut self, _: &mut R) -> PyResult<Vec<f64>> {
        self.0.start_generic()
    }

    fn resume(&mut self) -> Option<Vec<f64>> {
        self.0.resume.take()
    }

    fn step<R: rand::Rng + ?Sized>(
        &mut self,
        action: &Vec<f64>,
        _: &mut R,
    ) -> PyResult<Step<Vec<f64>>> {
        let parsed = self.0.call_step(Action::Continuous(action))?;
        Ok(self.0.finish(parsed))
    }
}

/// The crank course under the paper's protocol (`OffNac/CrankCoursePaper-v0`): the
/// observation is the raw (Lambda, d, nu), and an episode cut by its length continues where
/// it stopped when the task allows it, as `bench_tasks::learning::CrankEnvironment` does.
struct Paper<'t, 'a>(&'t mut GymTask<'a>);

impl nac::Environment for Paper<'_, '_> {
    type Observation = CpgObservation;
    type Action = usize;
    type Error = PyErr;

    fn start<R: rand::Rng + ?Sized>(&mut self, _: &mut R) -> PyResult<CpgObservation> {
        let x = self.0.reset(false, true)?;
        Ok(cpg(&x))
    }

    fn resume(&mut self) -> Option<CpgObservation> {
        let can = Python::attach(|py| -> PyResult<bool> {
            self.0
                .env
                .bind(py)
                .getattr("unwrapped")?
                .call_method0("can_continue")?
                .extract()
        })
        .unwrap_or(false);
        if !can {
            return None;
        }
        self.0.reset(true, true).ok().map(|x| cpg(&x))
    }

    fn step<R: rand::Rng + ?Sized>(
        &mut self,
        action: &usize,
        _: &mut R,
    ) -> PyResult<Step<CpgObservation>> {
        self.0.call_step_raw(*action)
    }
}

fn cpg(x: &[f64]) -> CpgObservation {
    CpgObservation {
        lambda: x[0],
        d: x[1],
        nu: x[2],
    }
}

/// An episode record as the dict of the agent's log.
fn record_dict<'py>(
    py: Python<'py>,
    r: &EpisodeRecord,
    finished: &[(f64, u64)],
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("episode", r.episode)?;
    d.set_item("steps", r.steps)?;
    d.set_item("return", r.total_reward)?;
    d.set_item("terminal", r.terminal)?;
    d.set_item("started_fresh", r.started_fresh)?;
    d.set_item("collisions", r.collisions)?;
    d.set_item("successes", r.successes)?;
    d.set_item("sigma", r.sigma)?;
    d.set_item("eta_norm", r.eta_norm())?;
    d.set_item("ess", r.effective_sample_size())?;
    d.set_item(
        "step_length",
        r.iterations.last().and_then(Iteration::step_length),
    )?;
    d.set_item("held_iterations", r.held_iterations())?;
    d.set_item("stored_trajectories", r.stored_trajectories)?;
    d.set_item("theta", r.theta.clone())?;
    d.set_item(
        "episode_returns",
        finished.iter().map(|f| f.0).collect::<Vec<_>>(),
    )?;
    d.set_item(
        "episode_lengths",
        finished.iter().map(|f| f.1).collect::<Vec<_>>(),
    )?;
    d.set_item("seconds", r.time_spent().as_secs_f64())?;
    Ok(d)
}

/// The settings and the run start of run `seed` of `method` under `profile`, which must use
/// the four-parameter flat CPG policy.
fn paper_settings(method: &str, seed: u64, profile: &str) -> PyResult<(MethodSettings, RunStart)> {
    let method_value = Method::from_name(method).ok_or_else(|| {
        PyValueError::new_err(format!(
            "unknown method {method:?} (for example \"off-nac\")"
        ))
    })?;
    let profile = Profile::from_name(profile)
        .ok_or_else(|| PyValueError::new_err(format!("unknown profile {profile:?}")))?;
    let settings = MethodSettings::with_profile(method_value, profile);
    if settings.policy != PolicyForm::Flat4 {
        return Err(PyValueError::new_err(format!(
            "{method} does not use the four-parameter flat policy; the Python agent drives only that one"
        )));
    }
    let start = run_start(&settings, seed).map_err(value_error)?;
    Ok((settings, start))
}

/// The settings, the run start and the learner of run `seed` of `method` under `profile`, as
/// `bench_tasks::experiments::run` builds them, for the four-parameter flat CPG policy.
fn paper_start(
    method: &str,
    seed: u64,
    profile: &str,
) -> PyResult<(MethodSettings, RunStart, Inner)> {
    let (settings, start) = paper_settings(method, seed, profile)?;
    let policy = FlatCpgPolicy::four();
    let theta0 = start.theta0.clone();
    let inner = match &settings.learner {
        LearnerSettings::OffNac(c) => Inner::OffPaper(
            OffNac::new(policy, theta0, c.validate().map_err(value_error)?).map_err(value_error)?,
        ),
        LearnerSettings::OnNac(c) => Inner::OnPaper(
            OnNac::new(policy, theta0, c.validate().map_err(value_error)?).map_err(value_error)?,
        ),
    };
    Ok((settings, start, inner))
}

/// Seconds that `episodes` learning episodes of run `seed` of `method` take in Rust alone
/// (the task stepped by `bench_tasks::learning::CrankEnvironment`, no Python), with the
/// theta after each episode: the baseline of the Python agent's speed on the crank course,
/// and a second check that both drive the same run.
#[pyfunction]
#[pyo3(signature = (method, seed, episodes, profile = "tuned"))]
pub fn rust_paper_run_seconds(
    py: Python<'_>,
    method: &str,
    seed: u64,
    episodes: usize,
    profile: &str,
) -> PyResult<(f64, Vec<Vec<f64>>)> {
    let (settings, start, mut inner) = paper_start(method, seed, profile)?;
    py.detach(|| -> PyResult<_> {
        let task = bench_tasks::CrankTask::new(settings.task.clone(), start.task_seed)
            .map_err(value_error)?;
        let mut env = bench_tasks::learning::CrankEnvironment::new(task);
        let mut rng = start.learner_rng;
        let clock = std::time::Instant::now();
        let mut thetas = Vec::with_capacity(episodes);
        for _ in 0..episodes {
            let record = match &mut inner {
                Inner::OffPaper(l) => l.run_episode(&mut env, &mut rng),
                Inner::OnPaper(l) => l.run_episode(&mut env, &mut rng),
                _ => {
                    return Err(PyRuntimeError::new_err(
                        "paper_start builds only the flat CPG policy's learners",
                    ));
                }
            };
            thetas.push(record.map_err(value_error)?.theta);
        }
        Ok((clock.elapsed().as_secs_f64(), thetas))
    })
}
