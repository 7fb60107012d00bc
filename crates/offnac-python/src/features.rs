//! nac's feature maps on numpy arrays (`offnac.features.FeatureMap`): the same map an agent
//! puts in front of its linear policy, for code outside the agent that must see the same
//! features (a peer library's learner in a benchmark, an analysis of a learned policy).

use nac::{Bounds, FeatureMap};
use numpy::{PyArray1, PyArray2, PyReadonlyArray2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::agent::{Map, feature_map, observation_vector, value_error};

/// A feature map over the box [`low`, `high`] (see `docs/agents.md`, "Feature maps").
#[pyclass(module = "offnac._native")]
pub struct NativeFeatures {
    map: Map,
}

#[pymethods]
impl NativeFeatures {
    /// The map named by `spec` ({"name": "linear" | "fourier" | "rbf" | "tiles", ...}) over the
    /// box [`low`, `high`], which must be finite.
    #[new]
    fn new(spec: &Bound<'_, PyDict>, low: Vec<f64>, high: Vec<f64>) -> PyResult<Self> {
        let bounds =
            Bounds::new(low, high).map_err(|e| PyValueError::new_err(format!("bounds: {e}")))?;
        Ok(Self {
            map: feature_map(spec, bounds)?,
        })
    }

    /// The length of an observation.
    #[getter]
    fn input_dim(&self) -> usize {
        self.map.input_dim()
    }

    /// The number of features.
    #[getter]
    fn dim(&self) -> usize {
        self.map.output_dim()
    }

    /// The features of one observation (a vector of `input_dim` finite numbers).
    fn encode<'py>(
        &self,
        py: Python<'py>,
        observation: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let x = observation_vector(observation, self.map.input_dim(), "observation")?;
        let mut out = vec![0.0; self.map.output_dim()];
        self.map
            .checked_features(&x, &mut out)
            .map_err(value_error)?;
        Ok(PyArray1::from_vec(py, out))
    }

    /// The features of N observations (an N x `input_dim` float64 array), N x `dim`.
    fn encode_batch<'py>(
        &self,
        py: Python<'py>,
        observations: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let x = observations.as_array();
        let (n, d) = (x.nrows(), x.ncols());
        if d != self.map.input_dim() {
            return Err(PyValueError::new_err(format!(
                "observations have {d} columns, but the map takes {}",
                self.map.input_dim()
            )));
        }
        let m = self.map.output_dim();
        let mut out = vec![0.0; n * m];
        let mut row = vec![0.0; d];
        for (i, chunk) in out.chunks_mut(m.max(1)).enumerate().take(n) {
            for (k, v) in row.iter_mut().enumerate() {
                *v = x[[i, k]];
            }
            self.map
                .checked_features(&row, chunk)
                .map_err(|e| PyValueError::new_err(format!("observation {i}: {e}")))?;
        }
        let array = numpy::ndarray::Array2::from_shape_vec((n, m), out)
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        Ok(PyArray2::from_owned_array(py, array))
    }
}
