//! The paper's CPG impulse policies (eq. 28-33) behind `offnac.FlatCpgPolicy` and
//! `offnac.HierarchicalCpgPolicy`: an observation of the environment in, the impulse
//! probability p of eq. 29 out. The parameterisations are those of `hier-policy`.

use std::f64::consts::TAU;

use hier_policy::{CpgObservation, FlatCpgPolicy, HierarchicalCpgPolicy};
use numpy::{PyArray1, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use crate::env::OBSERVATION_DIM;

/// Recovers (Lambda, d, nu) from an encoded observation (cos Lambda, sin Lambda, d, cos nu,
/// sin nu); nu is put back into [0, 2 pi) as the policies' Gaussians expect.
pub fn decode(row: &[f64]) -> CpgObservation {
    let lambda = row[1].atan2(row[0]).rem_euclid(TAU);
    let mut nu = row[4].atan2(row[3]).rem_euclid(TAU);
    if nu >= TAU {
        nu = 0.0;
    }
    CpgObservation {
        lambda,
        d: row[2],
        nu,
    }
}

fn checked_theta(theta: Vec<f64>, expected: usize, what: &str) -> PyResult<Vec<f64>> {
    if theta.len() != expected {
        return Err(PyValueError::new_err(format!(
            "{what} takes {expected} parameters, but theta has {}",
            theta.len()
        )));
    }
    if let Some(i) = theta.iter().position(|v| !v.is_finite()) {
        return Err(PyValueError::new_err(format!(
            "theta[{i}] = {} is not finite",
            theta[i]
        )));
    }
    Ok(theta)
}

/// Which of the paper's parameterisations of Psi^0.
#[derive(Debug, Clone, Copy)]
enum Form {
    /// Eq. 30 or eq. 33.
    Flat(FlatCpgPolicy),
    /// Eq. 31-32.
    Tree(HierarchicalCpgPolicy),
}

/// A CPG impulse policy with its parameters: the flat policy of eq. 30 (four parameters) or
/// eq. 33 (32 parameters), or the hierarchical one of section 4.3 (eq. 31-32, 62 parameters on
/// a tree of height 5 over the 32 leaf Gaussians).
#[pyclass(module = "offnac._native", frozen)]
pub struct NativePolicy {
    form: Form,
    theta: Vec<f64>,
}

impl NativePolicy {
    /// p of eq. 29 at `o`.
    fn probability(&self, o: &CpgObservation) -> f64 {
        match &self.form {
            Form::Flat(policy) => policy.impulse_probability(&self.theta, o),
            Form::Tree(policy) => {
                hier_policy::cpg::impulse_probability(policy.psi0(&self.theta, o), o.lambda)
            }
        }
    }
}

#[pymethods]
impl NativePolicy {
    /// The flat policy; `basis` is "four" (eq. 30) or "thirty_two" (eq. 33).
    #[staticmethod]
    fn flat(theta: Vec<f64>, basis: &str) -> PyResult<Self> {
        let (policy, n) = match basis {
            "four" => (FlatCpgPolicy::four(), 4),
            "thirty_two" => (FlatCpgPolicy::thirty_two(), 32),
            other => {
                return Err(PyValueError::new_err(format!(
                    "unknown basis {other:?}: expected \"four\" (eq. 30) or \"thirty_two\" (eq. 33)"
                )));
            }
        };
        Ok(Self {
            form: Form::Flat(policy),
            theta: checked_theta(theta, n, "the flat policy")?,
        })
    }

    /// The hierarchical policy with the 62 parameters `theta` (layer by layer, top first).
    #[staticmethod]
    fn hierarchical(theta: Vec<f64>) -> PyResult<Self> {
        let policy = HierarchicalCpgPolicy::new();
        let n = policy.tree().parameter_count();
        Ok(Self {
            form: Form::Tree(policy),
            theta: checked_theta(theta, n, "the hierarchical policy")?,
        })
    }

    /// The paper's initial hierarchical parameters: layer 1 = `top`, every lower layer 1.
    #[staticmethod]
    fn initial_hierarchical_theta(top: [f64; 2]) -> Vec<f64> {
        HierarchicalCpgPolicy::new().initial_theta(top)
    }

    /// theta.
    #[getter]
    fn theta(&self) -> Vec<f64> {
        self.theta.clone()
    }

    /// p of eq. 29 at (Lambda, d, nu).
    fn impulse_probability_at(&self, lambda: f64, d: f64, nu: f64) -> f64 {
        self.probability(&CpgObservation { lambda, d, nu })
    }

    /// p of eq. 29 for each row of an N x 5 array of observations.
    fn impulse_probabilities<'py>(
        &self,
        py: Python<'py>,
        observations: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let shape = observations.shape();
        if shape[1] != OBSERVATION_DIM {
            return Err(PyValueError::new_err(format!(
                "an observation has {OBSERVATION_DIM} entries (cos Lambda, sin Lambda, d, cos nu, sin nu), got {}",
                shape[1]
            )));
        }
        let mut out = Vec::with_capacity(shape[0]);
        for row in observations.as_array().rows() {
            let row = [row[0], row[1], row[2], row[3], row[4]];
            if let Some(i) = row.iter().position(|v| !v.is_finite()) {
                return Err(PyValueError::new_err(format!(
                    "observation {} has a non-finite entry {} at position {i}",
                    out.len(),
                    row[i]
                )));
            }
            out.push(self.probability(&decode(&row)));
        }
        Ok(PyArray1::from_vec(py, out))
    }
}
