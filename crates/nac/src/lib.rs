//! Natural actor-critic learning: on-policy NAC and the off-policy NAC of the paper's
//! Algorithm 2, with behaviour policies drawn around the target policy (eq. 21) and a
//! trajectory store.
//!
//! This crate knows nothing about physics or about the snake robot; it talks to a task through
//! small [`Environment`] and [`Policy`] traits.

mod environment;
mod policy;

pub use environment::{Environment, Step, StepInfo};
pub use policy::{Policy, logistic, softplus};
