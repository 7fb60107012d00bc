//! The crank course behind `offnac.CrankCourseEnv` and `offnac.CrankCourseVectorEnv`.
//!
//! One `Episode` is a [`CrankTask`] seeded for one Gymnasium episode. The task's own episode
//! rules stay in `bench-tasks` (reward -1 and the end on a wall contact, the restart after a
//! pass); what Gymnasium owns is kept out of the task: the time limit (Gymnasium's
//! `TimeLimit` for the single environment, `max_episode_steps` of the vector form) and the
//! start of every episode from a start state (`reset`). So the task runs with the stuck rule
//! switched off, and a task "episode" that reaches its internal length is continued at once.

use bench_tasks::{CrankConfig, CrankTask, EpisodeEnd, Observation, StartDistribution, TaskError};
use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict};

use hier_policy::cpg::{IMPULSE, NO_IMPULSE};

use crate::render::{self, Picture};
use crate::shares::Shares;

/// Length of the observation vector: (cos Lambda, sin Lambda, d, cos nu, sin nu).
pub const OBSERVATION_DIM: usize = 5;

/// Upper bound of d in the observation (m). Inside the course the sensor point is never more
/// than 3 / (2 sqrt 2) = 1.06 m from a wall (the half-width of the diagonal corridors); the
/// bound leaves room and d is clipped to it, which the course geometry never needs.
pub const D_MAX: f64 = 2.0;

/// Control steps of one internal task episode, after which the task is continued at once (the
/// task keeps a progress record of this length; Gymnasium's time limit is separate).
const TASK_CHUNK: usize = 3000;

/// The paper's observation (Lambda, d, nu) encoded for Gymnasium.
pub fn encode(o: &Observation) -> [f32; OBSERVATION_DIM] {
    let (sl, cl) = o.lambda.sin_cos();
    let (sn, cn) = o.nu.sin_cos();
    [
        cl as f32,
        sl as f32,
        o.d.clamp(0.0, D_MAX) as f32,
        cn as f32,
        sn as f32,
    ]
}

/// A task error as the Python exception a user expects: a call out of order is a
/// `RuntimeError` that names the Python method to call (the task's own message names its Rust
/// method, `begin_episode`), anything else (a bad action, a simulator blow-up) a `ValueError`.
pub fn task_error(e: TaskError) -> PyErr {
    match e {
        TaskError::NoEpisode => {
            PyRuntimeError::new_err("no episode has begun: call reset() before step()")
        }
        TaskError::EpisodeOver { episode_step } => PyRuntimeError::new_err(format!(
            "the episode is over (it ended after {episode_step} steps): call reset() before step()"
        )),
        other => PyValueError::new_err(other.to_string()),
    }
}

/// Which start distribution an environment draws from.
pub fn start_distribution(name: &str) -> PyResult<StartDistribution> {
    match name {
        "first_straight" => Ok(StartDistribution::FirstStraight),
        "two_sections" => Ok(StartDistribution::TwoSections),
        other => Err(PyValueError::new_err(format!(
            "unknown start distribution {other:?}: expected \"first_straight\" (experiments 4.1-4.2) or \"two_sections\" (experiment 4.3)"
        ))),
    }
}

fn task_config(start: StartDistribution) -> CrankConfig {
    CrankConfig {
        start,
        episode_length: TASK_CHUNK,
        // Never stuck by progress: only a wall contact ends a Gymnasium episode, and reset
        // always starts from a start state.
        stuck_min_progress: f64::MIN,
        ..CrankConfig::default()
    }
}

/// One Gymnasium episode of the crank task.
#[derive(Debug)]
struct Episode {
    task: CrankTask,
    steps: u64,
    contacts: u64,
    terminated: bool,
}

/// What one step reports, in the order the Python side unpacks it.
#[derive(Debug, Clone, Copy, Default)]
struct StepRecord {
    observation: [f32; OBSERVATION_DIM],
    reward: f64,
    terminated: bool,
    passes: u64,
    contacts: u64,
    head: [f64; 2],
    progress: f64,
}

impl Episode {
    fn begin(start: StartDistribution, seed: u64) -> Result<(Self, StepRecord), TaskError> {
        let mut task = CrankTask::new(task_config(start), seed)?;
        let begin = task.begin_episode()?;
        let episode = Self {
            task,
            steps: 0,
            contacts: 0,
            terminated: false,
        };
        let record = episode.record(&begin.observation, 0.0);
        Ok((episode, record))
    }

    fn step(&mut self, action: usize) -> Result<StepRecord, TaskError> {
        if self.terminated {
            return Err(TaskError::EpisodeOver {
                episode_step: self.task.episode_step(),
            });
        }
        let out = self.task.step(action)?;
        self.steps += 1;
        if out.contact {
            self.contacts += 1;
        }
        match out.end {
            Some(EpisodeEnd::Crash) => self.terminated = true,
            // The task's internal length: continue where it stopped (never stuck, see
            // `task_config`), so the Gymnasium episode goes on.
            Some(EpisodeEnd::Length) => {
                self.task.begin_episode()?;
            }
            None => {}
        }
        Ok(self.record(&out.observation, out.reward))
    }

    fn record(&self, observation: &Observation, reward: f64) -> StepRecord {
        let head = self.task.snake().head();
        StepRecord {
            observation: encode(observation),
            reward,
            terminated: self.terminated,
            passes: self.task.passes(),
            contacts: self.contacts,
            head: [head.x, head.y],
            progress: self.task.progress(),
        }
    }

    fn raw_observation(&self) -> [f64; 3] {
        let o = self.task.observation();
        [o.lambda, o.d, o.nu]
    }
}

/// An action as the simulator's index. The simulator refuses any index but 0 and 1 with its
/// own error; a negative action is refused here, where it is still an `i64`.
pub(crate) fn action_index(action: i64) -> PyResult<usize> {
    usize::try_from(action).map_err(|_| {
        PyValueError::new_err(format!(
            "invalid action {action}: the action must be 0 (omega0) or 1 (impulse)"
        ))
    })
}

fn info_dict<'py>(py: Python<'py>, r: &StepRecord) -> PyResult<Bound<'py, PyDict>> {
    let info = PyDict::new(py);
    info.set_item("passes", r.passes)?;
    info.set_item("contacts", r.contacts)?;
    info.set_item("head", PyArray1::from_slice(py, &r.head))?;
    info.set_item("progress", r.progress)?;
    Ok(info)
}

/// The picture of `render_mode="rgb_array"`: height x width x 3 bytes.
fn picture<'py>(
    py: Python<'py>,
    episode: Option<&Episode>,
    width: u32,
    height: u32,
) -> PyResult<Bound<'py, numpy::PyArray3<u8>>> {
    let size = Picture::new(width, height).map_err(PyValueError::new_err)?;
    let pixels = render::draw(&size, episode.map(|e| &e.task)).map_err(PyRuntimeError::new_err)?;
    PyArray1::from_vec(py, pixels).reshape([height as usize, width as usize, 3])
}

/// The native core of one environment: the task, seeded anew at every reset.
///
/// It keeps the current episode's task seed and actions, so that a copy can be made by
/// replaying them (`replay`): the simulator is deterministic, so the replayed episode is the
/// same bit for bit. One byte per step is kept.
#[pyclass(module = "offnac._native")]
pub struct CrankCore {
    start: StartDistribution,
    episode: Option<Episode>,
    /// The task seed of the current episode and the actions it was stepped with.
    history: Option<(u64, Vec<u8>)>,
}

#[pymethods]
impl CrankCore {
    /// A core drawing start states from `start` ("first_straight" or "two_sections").
    #[new]
    fn new(start: &str) -> PyResult<Self> {
        Ok(Self {
            start: start_distribution(start)?,
            episode: None,
            history: None,
        })
    }

    /// Begins an episode from a start state drawn with `seed`; returns (observation, info).
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        seed: u64,
    ) -> PyResult<(Bound<'py, PyArray1<f32>>, Bound<'py, PyDict>)> {
        let (episode, record) = Episode::begin(self.start, seed).map_err(task_error)?;
        self.episode = Some(episode);
        self.history = Some((seed, Vec::new()));
        Ok((
            PyArray1::from_slice(py, &record.observation),
            info_dict(py, &record)?,
        ))
    }

    /// One control step: (observation, reward, terminated, truncated = False, info).
    #[allow(clippy::type_complexity)]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        action: i64,
    ) -> PyResult<(
        Bound<'py, PyArray1<f32>>,
        f64,
        bool,
        bool,
        Bound<'py, PyDict>,
    )> {
        let episode = self
            .episode
            .as_mut()
            .ok_or_else(|| task_error(TaskError::NoEpisode))?;
        let action = action_index(action)?;
        let r = episode.step(action).map_err(task_error)?;
        if let Some((_, actions)) = self.history.as_mut() {
            // A step that succeeded took action 0 or 1.
            actions.push(action as u8);
        }
        Ok((
            PyArray1::from_slice(py, &r.observation),
            r.reward,
            r.terminated,
            false,
            info_dict(py, &r)?,
        ))
    }

    /// The observation in the paper's terms, (Lambda, d, nu) in float64, unclipped.
    fn raw_observation(&self) -> PyResult<(f64, f64, f64)> {
        let e = self
            .episode
            .as_ref()
            .ok_or_else(|| task_error(TaskError::NoEpisode))?;
        let [l, d, n] = e.raw_observation();
        Ok((l, d, n))
    }

    /// Steps taken in the current episode.
    fn steps(&self) -> u64 {
        self.episode.as_ref().map_or(0, |e| e.steps)
    }

    /// The current episode as (task seed, actions as bytes), or None before the first reset.
    fn history<'py>(&self, py: Python<'py>) -> Option<(u64, Bound<'py, PyBytes>)> {
        self.history
            .as_ref()
            .map(|(seed, actions)| (*seed, PyBytes::new(py, actions)))
    }

    /// Begins an episode with `seed` and steps it with `actions` (bytes of 0 or 1), as
    /// `history` gave them: the episode is then the one recorded, bit for bit. The GIL is
    /// released meanwhile.
    fn replay(&mut self, py: Python<'_>, seed: u64, actions: &Bound<'_, PyBytes>) -> PyResult<()> {
        let actions = actions.as_bytes().to_vec();
        if let Some(i) = actions.iter().position(|&a| a > 1) {
            return Err(PyValueError::new_err(format!(
                "actions[{i}] = {}: a recorded action is 0 or 1",
                actions[i]
            )));
        }
        let start = self.start;
        let episode = py
            .detach(|| {
                let (mut episode, _) = Episode::begin(start, seed)?;
                for &a in &actions {
                    episode.step(usize::from(a))?;
                }
                Ok(episode)
            })
            .map_err(task_error)?;
        self.episode = Some(episode);
        self.history = Some((seed, actions));
        Ok(())
    }

    /// An RGB picture of the course and the robot, height x width x 3 bytes.
    fn render<'py>(
        &self,
        py: Python<'py>,
        width: u32,
        height: u32,
    ) -> PyResult<Bound<'py, numpy::PyArray3<u8>>> {
        picture(py, self.episode.as_ref(), width, height)
    }
}

/// One sub-environment of the vector form and what its last step reported.
#[derive(Debug, Default)]
struct Slot {
    episode: Option<Episode>,
    record: StepRecord,
    truncated: bool,
}

/// What one sub-environment is told to do in a vector step.
#[derive(Debug, Clone, Copy)]
struct Command {
    action: usize,
    /// `Some(seed)`: begin a new episode from a start state drawn with `seed` instead.
    reset: Option<u64>,
}

impl Slot {
    fn advance(
        &mut self,
        command: &Command,
        start: StartDistribution,
        limit: Option<u64>,
    ) -> Result<(), TaskError> {
        match (command.reset, self.episode.as_mut()) {
            (Some(seed), _) => {
                let (episode, record) = Episode::begin(start, seed)?;
                self.episode = Some(episode);
                self.record = record;
                self.truncated = false;
            }
            (None, Some(episode)) => {
                self.record = episode.step(command.action)?;
                // As Gymnasium's `TimeLimit` does for the single environment: the limit
                // truncates whether or not the same step also terminated.
                self.truncated = limit.is_some_and(|l| episode.steps >= l);
            }
            (None, None) => return Err(TaskError::NoEpisode),
        }
        Ok(())
    }
}

/// What a vector step returns: observations N x 5, rewards, terminated, truncated, info.
type VectorStep<'py> = (
    Bound<'py, PyArray2<f32>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<bool>>,
    Bound<'py, PyArray1<bool>>,
    Bound<'py, PyDict>,
);

/// The work of one sub-environment in a vector step, for [`Shares`].
type SlotWork = Box<dyn Fn(&mut Slot, &Command) -> Result<(), TaskError> + Send + Sync>;

/// The native core of the vector form: N tasks stepped together, on several threads when
/// asked.
#[pyclass(module = "offnac._native")]
pub struct CrankVectorCore {
    slots: Shares<Slot, Command, TaskError, SlotWork>,
}

impl CrankVectorCore {
    /// Carries out one command per sub-environment, each share of them on its own thread.
    fn advance(&mut self, commands: &[Command]) -> Result<(), TaskError> {
        self.slots.step(commands)
    }

    fn outputs<'py>(&self, py: Python<'py>) -> PyResult<VectorStep<'py>> {
        let n = self.slots.len();
        let r: Vec<StepRecord> = self.slots.map(|s| s.record);
        let observations: Vec<f32> = r.iter().flat_map(|x| x.observation).collect();
        let observations = PyArray1::from_vec(py, observations).reshape([n, OBSERVATION_DIM])?;
        let rewards = PyArray1::from_vec(py, r.iter().map(|x| x.reward).collect());
        let terminated = PyArray1::from_vec(py, r.iter().map(|x| x.terminated).collect());
        let truncated = PyArray1::from_vec(py, self.slots.map(|s| s.truncated));
        let info = PyDict::new(py);
        let heads: Vec<f64> = r.iter().flat_map(|x| x.head).collect();
        let all = || PyArray1::from_vec(py, vec![true; n]);
        let passes: Vec<i64> = r.iter().map(|x| x.passes as i64).collect();
        let contacts: Vec<i64> = r.iter().map(|x| x.contacts as i64).collect();
        info.set_item("passes", PyArray1::from_vec(py, passes))?;
        info.set_item("_passes", all())?;
        info.set_item("contacts", PyArray1::from_vec(py, contacts))?;
        info.set_item("_contacts", all())?;
        info.set_item("head", PyArray1::from_vec(py, heads).reshape([n, 2])?)?;
        info.set_item("_head", all())?;
        info.set_item(
            "progress",
            PyArray1::from_vec(py, r.iter().map(|x| x.progress).collect()),
        )?;
        info.set_item("_progress", all())?;
        Ok((observations, rewards, terminated, truncated, info))
    }
}

#[pymethods]
impl CrankVectorCore {
    /// `num_envs` tasks drawing start states from `start`; `max_episode_steps` truncates an
    /// episode (None: never); `num_threads` > 1 steps them on that many threads.
    #[new]
    #[pyo3(signature = (num_envs, start, max_episode_steps, num_threads))]
    fn new(
        num_envs: usize,
        start: &str,
        max_episode_steps: Option<u64>,
        num_threads: usize,
    ) -> PyResult<Self> {
        if num_envs == 0 {
            return Err(PyValueError::new_err("num_envs must be at least 1"));
        }
        if num_threads == 0 {
            return Err(PyValueError::new_err("num_threads must be at least 1"));
        }
        if max_episode_steps == Some(0) {
            return Err(PyValueError::new_err(
                "max_episode_steps must be at least 1 (or None)",
            ));
        }
        let start = start_distribution(start)?;
        let work: SlotWork = Box::new(move |slot: &mut Slot, command: &Command| {
            slot.advance(command, start, max_episode_steps)
        });
        let slots = (0..num_envs).map(|_| Slot::default()).collect();
        let slots = Shares::new(slots, num_threads, work)
            .map_err(|e| PyRuntimeError::new_err(format!("cannot start a thread: {e}")))?;
        Ok(Self { slots })
    }

    /// Steps every sub-environment, except those with `reset_mask[i]`, which begin a new
    /// episode from a start state drawn with `reset_seeds[i]` (their action is ignored).
    /// Returns (observations, rewards, terminated, truncated, info) as numpy arrays.
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: PyReadonlyArray1<'py, i64>,
        reset_seeds: PyReadonlyArray1<'py, u64>,
        reset_mask: PyReadonlyArray1<'py, bool>,
    ) -> PyResult<VectorStep<'py>> {
        let n = self.slots.len();
        let actions = actions.as_array();
        let reset_seeds = reset_seeds.as_array();
        let reset_mask = reset_mask.as_array();
        for (what, len) in [
            ("actions", actions.len()),
            ("reset_seeds", reset_seeds.len()),
            ("reset_mask", reset_mask.len()),
        ] {
            if len != n {
                return Err(PyValueError::new_err(format!(
                    "{what} has length {len}, but there are {n} sub-environments"
                )));
            }
        }
        // Every action is checked before any sub-environment moves, so that a refused call
        // leaves them all as they were.
        let commands = actions
            .iter()
            .zip(reset_seeds.iter().zip(reset_mask.iter()))
            .map(|(&a, (&seed, &reset))| {
                let action = match action_index(a)? {
                    a @ (NO_IMPULSE | IMPULSE) => a,
                    _ => {
                        return Err(PyValueError::new_err(format!(
                            "invalid action {a}: the action must be 0 (omega0) or 1 (impulse)"
                        )));
                    }
                };
                Ok(Command {
                    action,
                    reset: reset.then_some(seed),
                })
            })
            .collect::<PyResult<Vec<Command>>>()?;
        py.detach(|| self.advance(&commands)).map_err(task_error)?;
        self.outputs(py)
    }

    /// Steps taken in each sub-environment's current episode.
    fn steps(&self) -> Vec<u64> {
        self.slots
            .map(|s| s.episode.as_ref().map_or(0, |e| e.steps))
    }

    /// A picture of sub-environment `index`, height x width x 3 bytes.
    fn render<'py>(
        &self,
        py: Python<'py>,
        index: usize,
        width: u32,
        height: u32,
    ) -> PyResult<Bound<'py, numpy::PyArray3<u8>>> {
        self.slots
            .with(index, |slot| {
                picture(py, slot.episode.as_ref(), width, height)
            })
            .ok_or_else(|| {
                PyValueError::new_err(format!(
                    "index {index} is out of range for {} sub-environments",
                    self.slots.len()
                ))
            })?
    }
}

/// The baseline of the speed script (`python/bench/speed.py`): `steps` control steps of one
/// task in a Rust loop, with the action `actions[t % len]` at step t and a new episode (seed
/// + 1) after each wall contact, exactly the work of `CrankCore.step` without Python.
/// Returns the wall time in seconds; the GIL is released meanwhile.
#[pyfunction]
pub fn rust_step_seconds(
    py: Python<'_>,
    start: &str,
    seed: u64,
    steps: u64,
    actions: Vec<i64>,
) -> PyResult<f64> {
    let start = start_distribution(start)?;
    if actions.is_empty() {
        return Err(PyValueError::new_err("actions must not be empty"));
    }
    let actions = actions
        .into_iter()
        .map(action_index)
        .collect::<PyResult<Vec<usize>>>()?;
    py.detach(|| {
        let begin = std::time::Instant::now();
        let mut seed = seed;
        let (mut episode, _) = Episode::begin(start, seed)?;
        for t in 0..steps {
            let record = episode.step(actions[t as usize % actions.len()])?;
            std::hint::black_box(&record);
            if record.terminated {
                seed += 1;
                episode = Episode::begin(start, seed)?.0;
            }
        }
        Ok(begin.elapsed().as_secs_f64())
    })
    .map_err(task_error)
}

/// The vector form's baseline in `python/bench/speed.py`: `steps` vector steps of `num_envs`
/// tasks on `num_threads` threads, the work of `CrankVectorCore.step` (the same shares on the
/// same threads, the next-step autoreset) without Python or numpy. Every sub-environment takes
/// the action `actions[t % len]` at step t; the episodes take the seeds seed, seed + 1, ... in
/// the order they begin. Returns the wall time of the steps after the first reset in seconds;
/// the GIL is released meanwhile.
#[pyfunction]
#[allow(clippy::too_many_arguments)]
pub fn rust_vector_seconds(
    py: Python<'_>,
    start: &str,
    seed: u64,
    num_envs: usize,
    num_threads: usize,
    max_episode_steps: Option<u64>,
    steps: u64,
    actions: Vec<i64>,
) -> PyResult<f64> {
    let mut core = CrankVectorCore::new(num_envs, start, max_episode_steps, num_threads)?;
    if actions.is_empty() {
        return Err(PyValueError::new_err("actions must not be empty"));
    }
    let actions = actions
        .into_iter()
        .map(action_index)
        .collect::<PyResult<Vec<usize>>>()?;
    py.detach(|| {
        let mut seeds = seed..;
        let mut commands: Vec<Command> = (0..num_envs)
            .map(|_| Command {
                action: 0,
                reset: seeds.next(),
            })
            .collect();
        core.advance(&commands)?;
        let begin = std::time::Instant::now();
        for t in 0..steps {
            let action = actions[t as usize % actions.len()];
            let ended = core.slots.map(|s| s.record.terminated || s.truncated);
            for (command, ended) in commands.iter_mut().zip(ended) {
                command.action = action;
                command.reset = if ended { seeds.next() } else { None };
            }
            core.advance(&commands)?;
        }
        Ok(begin.elapsed().as_secs_f64())
    })
    .map_err(task_error)
}
