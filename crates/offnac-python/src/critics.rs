//! The critics of `lstdq` on numpy arrays, behind `offnac.critics`.
//!
//! The Python side hands over C-contiguous float64 arrays (it converts any other layout) and
//! checks their shapes first, in the user's terms: the rewards define T, and each other array
//! is named with its rows x columns when it does not fit them (`lstdq` sees flattened slices,
//! so its length errors count elements). Everything else, finiteness, rho and g >= 0, trace
//! overflow, conditioning, and the lengths again as the last guard, is checked here by
//! `lstdq`, whose typed errors become `ValueError`s with the same message. The GIL is released while the statistics are built,
//! solved or updated.

use lstdq::{
    AdvantageTrajectory, EpisodeEnd, LstdError, LstdParams, QTrajectory, RecursiveLstdq,
    RestartConvention, SolveOptions, Statistics, StatisticsBuilder,
};
use numpy::{
    PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods,
};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;

fn lstd_error(e: LstdError) -> PyErr {
    PyValueError::new_err(e.to_string())
}

fn episode_end(name: &str) -> PyResult<EpisodeEnd> {
    match name {
        "terminal" => Ok(EpisodeEnd::Terminal),
        "truncated" => Ok(EpisodeEnd::Truncated),
        other => Err(PyValueError::new_err(format!(
            "unknown episode end {other:?}: expected \"terminal\" or \"truncated\""
        ))),
    }
}

fn restart_convention(name: &str) -> PyResult<RestartConvention> {
    match name {
        "state" => Ok(RestartConvention::StateRestart),
        "algorithm1" => Ok(RestartConvention::Algorithm1Literal),
        other => Err(PyValueError::new_err(format!(
            "unknown restart convention {other:?}: expected \"state\" (eq. 20) or \"algorithm1\" (Algorithm 1, line 7, as printed)"
        ))),
    }
}

fn params(gamma: f64, lam: f64, delta: f64, restart: &str) -> PyResult<LstdParams> {
    Ok(LstdParams::new(gamma, lam, delta)
        .map_err(lstd_error)?
        .with_restart(restart_convention(restart)?))
}

fn slice<'a, D: numpy::ndarray::Dimension>(
    what: &str,
    a: &'a numpy::PyReadonlyArray<'_, f64, D>,
) -> PyResult<&'a [f64]> {
    a.as_slice()
        .map_err(|e| PyValueError::new_err(format!("{what}: {e}")))
}

fn optional<'a>(
    what: &str,
    a: &'a Option<PyReadonlyArray1<'_, f64>>,
) -> PyResult<Option<&'a [f64]>> {
    a.as_ref().map(|a| slice(what, a)).transpose()
}

/// Row-major q x q numpy matrix from a column-major slice.
fn matrix<'py>(
    py: Python<'py>,
    q: usize,
    entry: impl Fn(usize, usize) -> f64,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let mut data = Vec::with_capacity(q * q);
    for i in 0..q {
        for j in 0..q {
            data.push(entry(i, j));
        }
    }
    PyArray1::from_vec(py, data).reshape([q, q])
}

/// One Q trajectory's arrays, borrowed from numpy.
struct QArrays<'a> {
    features: &'a [f64],
    rewards: &'a [f64],
    rho: Option<&'a [f64]>,
    start_weights: Option<&'a [f64]>,
    end: EpisodeEnd,
    dim: usize,
}

impl<'a> QArrays<'a> {
    fn view(&self) -> QTrajectory<'a> {
        let mut t = QTrajectory::new(self.dim, self.features, self.rewards, self.end);
        if let Some(rho) = self.rho {
            t = t.with_rho(rho);
        }
        if let Some(g) = self.start_weights {
            t = t.with_start_weights(g);
        }
        t
    }
}

/// One advantage trajectory's arrays, borrowed from numpy.
struct AdvantageArrays<'a> {
    state_features: &'a [f64],
    state_dim: usize,
    advantage_features: &'a [f64],
    advantage_dim: usize,
    rewards: &'a [f64],
    rho: Option<&'a [f64]>,
    start_weights: Option<&'a [f64]>,
    end: EpisodeEnd,
}

impl<'a> AdvantageArrays<'a> {
    fn view(&self) -> AdvantageTrajectory<'a> {
        let mut t = AdvantageTrajectory::new(
            self.state_dim,
            self.state_features,
            self.advantage_dim,
            self.advantage_features,
            self.rewards,
            self.end,
        );
        if let Some(rho) = self.rho {
            t = t.with_rho(rho);
        }
        if let Some(g) = self.start_weights {
            t = t.with_start_weights(g);
        }
        t
    }
}

/// The two forms of the critic.
enum Form {
    /// Algorithm 1 in batch: statistics streamed into blocks, solved by LU.
    Batch {
        builder: StatisticsBuilder,
        total: Statistics,
        delta: f64,
    },
    /// Appendix D: the inverse kept by Sherman-Morrison after every sample.
    Recursive(RecursiveLstdq),
}

impl Form {
    fn add(&mut self, t: &QTrajectory<'_>) -> Result<(), LstdError> {
        match self {
            Form::Batch { builder, .. } => builder.add(t),
            Form::Recursive(critic) => critic.add(t),
        }
    }

    fn add_advantage(&mut self, t: &AdvantageTrajectory<'_>) -> Result<(), LstdError> {
        match self {
            Form::Batch { builder, .. } => builder.add_advantage(t),
            Form::Recursive(critic) => critic.add_advantage(t),
        }
    }
}

/// Off-policy LSTDQ(lambda) / LSTD-Q(lambda) (Algorithm 1, section 2.4), in batch or in the
/// recursive form of Appendix D.
#[pyclass(module = "offnac._native")]
pub struct NativeCritic {
    form: Form,
}

#[pymethods]
impl NativeCritic {
    /// A critic of dimension `dim` (q) with gamma, lambda, delta and the restart convention;
    /// `recursive` keeps B^{-1} by Sherman-Morrison from B = delta I (delta > 0).
    #[new]
    fn new(
        dim: usize,
        gamma: f64,
        lam: f64,
        delta: f64,
        restart: &str,
        recursive: bool,
    ) -> PyResult<Self> {
        let params = params(gamma, lam, delta, restart)?;
        let form = if recursive {
            Form::Recursive(RecursiveLstdq::new(dim, params).map_err(lstd_error)?)
        } else {
            Form::Batch {
                builder: StatisticsBuilder::new(dim, params).map_err(lstd_error)?,
                total: Statistics::zeros(dim).map_err(lstd_error)?,
                delta,
            }
        };
        Ok(Self { form })
    }

    /// Adds one trajectory of off-policy LSTDQ(lambda): features (T + 1) x q, rewards T,
    /// rho T + 1 (or T when terminal), start weights T.
    #[pyo3(signature = (features, rewards, rho, start_weights, end))]
    fn add_q(
        &mut self,
        py: Python<'_>,
        features: PyReadonlyArray2<'_, f64>,
        rewards: PyReadonlyArray1<'_, f64>,
        rho: Option<PyReadonlyArray1<'_, f64>>,
        start_weights: Option<PyReadonlyArray1<'_, f64>>,
        end: &str,
    ) -> PyResult<()> {
        let arrays = QArrays {
            dim: features.shape()[1],
            features: slice("features", &features)?,
            rewards: slice("rewards", &rewards)?,
            rho: optional("rho", &rho)?,
            start_weights: optional("start_weights", &start_weights)?,
            end: episode_end(end)?,
        };
        let form = &mut self.form;
        py.detach(|| form.add(&arrays.view())).map_err(lstd_error)
    }

    /// Adds one trajectory of off-policy LSTD-Q(lambda): state features (T + 1) x p,
    /// advantage features T x m, rewards T, rho T, start weights T.
    #[pyo3(signature = (state_features, advantage_features, rewards, rho, start_weights, end))]
    fn add_advantage(
        &mut self,
        py: Python<'_>,
        state_features: PyReadonlyArray2<'_, f64>,
        advantage_features: PyReadonlyArray2<'_, f64>,
        rewards: PyReadonlyArray1<'_, f64>,
        rho: Option<PyReadonlyArray1<'_, f64>>,
        start_weights: Option<PyReadonlyArray1<'_, f64>>,
        end: &str,
    ) -> PyResult<()> {
        let arrays = AdvantageArrays {
            state_dim: state_features.shape()[1],
            state_features: slice("state_features", &state_features)?,
            advantage_dim: advantage_features.shape()[1],
            advantage_features: slice("advantage_features", &advantage_features)?,
            rewards: slice("rewards", &rewards)?,
            rho: optional("rho", &rho)?,
            start_weights: optional("start_weights", &start_weights)?,
            end: episode_end(end)?,
        };
        let form = &mut self.form;
        py.detach(|| form.add_advantage(&arrays.view()))
            .map_err(lstd_error)
    }

    /// Batch form: (A, b, trajectories, samples) of everything added; A excludes delta I.
    #[allow(clippy::type_complexity)]
    fn statistics<'py>(
        &mut self,
        py: Python<'py>,
    ) -> PyResult<(
        Bound<'py, PyArray2<f64>>,
        Bound<'py, PyArray1<f64>>,
        usize,
        u64,
    )> {
        let (total, _) = self.collect(py)?;
        let a = total.a();
        Ok((
            matrix(py, total.dim(), |i, j| a[(i, j)])?,
            PyArray1::from_slice(py, total.b()),
            total.trajectories(),
            total.samples(),
        ))
    }

    /// Batch form: w = (A + delta I)^{-1} b and the 1-norm condition number of A + delta I.
    #[pyo3(signature = (max_condition=None))]
    fn solve<'py>(
        &mut self,
        py: Python<'py>,
        max_condition: Option<f64>,
    ) -> PyResult<(Bound<'py, PyArray1<f64>>, f64)> {
        let (total, delta) = self.collect(py)?;
        let mut options = SolveOptions::new(delta).map_err(lstd_error)?;
        if let Some(limit) = max_condition {
            options = options.with_max_condition(limit).map_err(lstd_error)?;
        }
        let solution = py
            .detach(|| total.solve_with(&options))
            .map_err(lstd_error)?;
        Ok((PyArray1::from_vec(py, solution.w), solution.condition))
    }

    /// Recursive form: w = B^{-1} b after the last sample.
    fn weights<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let critic = self.recursive()?;
        let mut w = vec![0.0; critic.b().len()];
        critic.weights_into(&mut w).map_err(lstd_error)?;
        Ok(PyArray1::from_vec(py, w))
    }

    /// Recursive form: B^{-1} as a q x q matrix.
    fn inverse<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let inv = self.recursive()?.inverse();
        let q = inv.dim();
        let data = inv.inverse();
        matrix(py, q, |i, j| data[j * q + i])
    }

    /// Recursive form: the accumulated b.
    fn b<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        Ok(PyArray1::from_slice(py, self.recursive()?.b()))
    }

    /// Recursive form: (trajectories added, rank-one updates applied).
    fn counts(&self) -> PyResult<(usize, u64)> {
        let critic = self.recursive()?;
        Ok((critic.trajectories(), critic.inverse().updates()))
    }
}

impl NativeCritic {
    /// Batch form: moves what the builder holds into the running total, and returns the total
    /// with delta.
    fn collect(&mut self, py: Python<'_>) -> PyResult<(&Statistics, f64)> {
        match &mut self.form {
            Form::Batch {
                builder,
                total,
                delta,
            } => {
                py.detach(|| total.merge(&builder.finish()))
                    .map_err(lstd_error)?;
                Ok((total, *delta))
            }
            Form::Recursive(_) => Err(PyTypeError::new_err(
                "the recursive critic keeps no statistics to solve: use weights()",
            )),
        }
    }

    fn recursive(&self) -> PyResult<&RecursiveLstdq> {
        match &self.form {
            Form::Recursive(critic) => Ok(critic),
            Form::Batch { .. } => Err(PyTypeError::new_err(
                "the batch critic keeps no inverse: use solve()",
            )),
        }
    }
}
