//! The extension module `offnac._native` of the Python package `offnac` (in `python/`).
//!
//! It exposes three things of the Rust crates to Python, on the stable ABI (abi3) of CPython
//! 3.10 and later:
//!
//! - the crank course of `bench-tasks` as the core of a Gymnasium environment
//!   ([`env::CrankCore`], one task) and of its native vector form ([`env::CrankVectorCore`],
//!   N tasks stepped in fixed shares on dedicated threads with the GIL released);
//! - the CPG impulse policies of `hier-policy` (eq. 28-33), mapping observations to the
//!   impulse probability of eq. 29 ([`policy::NativePolicy`]);
//! - the critics of `lstdq` on numpy arrays: off-policy LSTDQ(lambda) (Algorithm 1),
//!   off-policy LSTD-Q(lambda) (section 2.4) and the Sherman-Morrison recursive form
//!   (Appendix D) ([`critics::NativeCritic`]).
//!
//! The Python package wraps these classes in the Gymnasium API and in numpy-friendly
//! functions; `docs/python.md` has the observation encoding and the design choices. This crate
//! holds no learning, physics or numerics of its own: it converts arrays and errors and
//! releases the GIL.

pub mod agent;
pub mod critics;
pub mod env;
pub mod features;
pub mod paper;
pub mod policy;
mod render;
mod shares;

use pyo3::prelude::*;

/// The module `offnac._native`.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<env::CrankCore>()?;
    m.add_class::<env::CrankVectorCore>()?;
    m.add_class::<policy::NativePolicy>()?;
    m.add_class::<critics::NativeCritic>()?;
    m.add_class::<agent::NativeAgent>()?;
    m.add_class::<features::NativeFeatures>()?;
    m.add_class::<paper::CrankPaperCore>()?;
    m.add_function(wrap_pyfunction!(env::rust_step_seconds, m)?)?;
    m.add_function(wrap_pyfunction!(agent::rust_paper_run_seconds, m)?)?;
    m.add_function(wrap_pyfunction!(env::rust_vector_seconds, m)?)?;
    m.add("OBSERVATION_DIM", env::OBSERVATION_DIM)?;
    m.add("D_MAX", env::D_MAX)?;
    m.add("THETA_BEFORE", hier_policy::THETA_BEFORE.to_vec())?;
    m.add("THETA_AFTER", hier_policy::THETA_AFTER.to_vec())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
