//! The crank course under the paper's episode protocol, behind
//! `offnac.CrankCoursePaperEnv` (`OffNac/CrankCoursePaper-v0`).
//!
//! Unlike [`CrankCore`](crate::env::CrankCore), whose Gymnasium episodes begin at a start
//! state and go on until a wall or Gymnasium's time limit, one episode here is one episode of
//! the paper's experiments (section 4.1, as `bench_tasks::learning::CrankEnvironment` runs
//! it): at most 3000 control steps (then truncated), a wall contact ends it (terminated), and
//! `reset(options={"continue": True})` continues from where the last one stopped unless the
//! task judged it stuck or it ended at a wall. The task keeps one seeded start-state
//! generator across episodes, made by the reset that passes a seed, as a reproduction does.

use bench_tasks::experiments::{Experiment, MethodSettings, Profile};
use bench_tasks::{CrankConfig, CrankTask, EpisodeEnd, Observation, Outcome, TaskError};
use numpy::PyArray1;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::env::{action_index, encode, task_error};

/// The task of `experiment`'s learning runs (`"table1"`, `"table2"` or `"table4"`).
pub fn experiment_task(experiment: &str) -> PyResult<CrankConfig> {
    let experiment = Experiment::from_name(experiment).ok_or_else(|| {
        PyValueError::new_err(format!(
            "unknown experiment {experiment:?}: expected \"table1\", \"table2\" or \"table4\""
        ))
    })?;
    let method = experiment.entries()[0].method;
    Ok(MethodSettings::with_profile(method, Profile::Tuned).task)
}

/// The native core of `CrankCoursePaperEnv`.
#[pyclass(module = "offnac._native")]
pub struct CrankPaperCore {
    config: CrankConfig,
    task: Option<CrankTask>,
    terminated: bool,
}

type StepResult<'py> = (
    Bound<'py, PyArray1<f32>>,
    f64,
    bool,
    bool,
    Bound<'py, PyDict>,
);

#[pymethods]
impl CrankPaperCore {
    /// A core running the task of `experiment`'s learning runs.
    #[new]
    #[pyo3(signature = (experiment = "table1"))]
    fn new(experiment: &str) -> PyResult<Self> {
        Ok(Self {
            config: experiment_task(experiment)?,
            task: None,
            terminated: false,
        })
    }

    /// Begins an episode. With `seed`, the task and its start-state generator are made anew
    /// from it; without, the task goes on (the first reset needs a seed). `continue_`
    /// continues the last episode where it stopped when [`CrankPaperCore::can_continue`]
    /// says so, and begins at a start state otherwise.
    #[pyo3(signature = (seed, continue_))]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        seed: Option<u64>,
        continue_: bool,
    ) -> PyResult<(Bound<'py, PyArray1<f32>>, Bound<'py, PyDict>)> {
        if let Some(seed) = seed {
            self.task = Some(CrankTask::new(self.config.clone(), seed).map_err(task_error)?);
            self.terminated = false;
        }
        let continued = continue_ && self.can_continue();
        let task = self
            .task
            .as_mut()
            .ok_or_else(|| task_error(TaskError::NoEpisode))?;
        if !continued {
            task.require_start_state();
        }
        let begin = task.begin_episode().map_err(task_error)?;
        self.terminated = false;
        let info = self.info(py, &begin.observation, false, false, continued)?;
        Ok((PyArray1::from_slice(py, &encode(&begin.observation)), info))
    }

    /// Whether `reset(continue_=True)` would continue the last episode: it ended by its
    /// length, at no wall, and the task did not judge it stuck.
    fn can_continue(&self) -> bool {
        !self.terminated
            && self
                .task
                .as_ref()
                .is_some_and(|t| t.last_episode_stuck() == Some(false))
    }

    /// One control step: (observation, reward, terminated, truncated, info), with
    /// `info["raw"]` = (Lambda, d, nu) in float64 and the step's `contact` and `passed`.
    fn step<'py>(&mut self, py: Python<'py>, action: i64) -> PyResult<StepResult<'py>> {
        let out = self.advance(action)?;
        let info = self.info(py, &out.observation, out.contact, out.passed, false)?;
        Ok((
            PyArray1::from_slice(py, &encode(&out.observation)),
            out.reward,
            out.end == Some(EpisodeEnd::Crash),
            out.end == Some(EpisodeEnd::Length),
            info,
        ))
    }

    /// [`CrankPaperCore::step`] without the Gymnasium observation and the info dict, for a
    /// learner that reads the paper's observation: (Lambda, d, nu, reward, terminated,
    /// truncated, contact, passed).
    #[allow(clippy::type_complexity)]
    fn step_raw(&mut self, action: i64) -> PyResult<(f64, f64, f64, f64, bool, bool, bool, bool)> {
        let out = self.advance(action)?;
        let o = &out.observation;
        Ok((
            o.lambda,
            o.d,
            o.nu,
            out.reward,
            out.end == Some(EpisodeEnd::Crash),
            out.end == Some(EpisodeEnd::Length),
            out.contact,
            out.passed,
        ))
    }
}

impl CrankPaperCore {
    /// One step of the task, remembering whether it ended at a wall.
    fn advance(&mut self, action: i64) -> PyResult<Outcome> {
        let action = action_index(action)?;
        let task = self
            .task
            .as_mut()
            .ok_or_else(|| task_error(TaskError::NoEpisode))?;
        let out = task.step(action).map_err(task_error)?;
        self.terminated = out.end == Some(EpisodeEnd::Crash);
        Ok(out)
    }

    fn info<'py>(
        &self,
        py: Python<'py>,
        o: &Observation,
        contact: bool,
        passed: bool,
        continued: bool,
    ) -> PyResult<Bound<'py, PyDict>> {
        let info = PyDict::new(py);
        info.set_item("raw", (o.lambda, o.d, o.nu))?;
        info.set_item("contact", contact)?;
        info.set_item("passed", passed)?;
        info.set_item("continued", continued)?;
        let passes = self.task.as_ref().map_or(0, |t| t.passes());
        info.set_item("passes", passes)?;
        Ok(info)
    }
}
