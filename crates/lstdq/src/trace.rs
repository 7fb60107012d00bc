//! The backward view: the eligibility-trace recursion of Algorithm 1, lines 5-8.
//!
//! c_t = rho_t (c_{t-1} + g_t) (eq. 20; or the literal line 7, see [`RestartConvention`]),
//! z_t = gamma lambda rho_t z_{t-1} + c_t phi_t, and for each step the pair
//! (z_t, phi_t - gamma rho_{t+1} phi_{t+1}) with the reward r_{t+1}. Line 10 of the algorithm
//! (A^k = sum_t z_t d_t') is left to the caller, who multiplies blocks of these pairs.

use crate::trajectory::SampleSource;
use crate::{LstdError, LstdParams, RestartConvention};

/// Scratch space for one pass of the recursion: three vectors of length q.
#[derive(Debug, Clone)]
pub(crate) struct TraceScratch {
    pub(crate) z: Vec<f64>,
    pub(crate) d: Vec<f64>,
    pub(crate) phi: Vec<f64>,
}

impl TraceScratch {
    pub(crate) fn new(q: usize) -> Result<Self, LstdError> {
        let vector = || crate::alloc::zeros(q, 1, "trace scratch", q);
        Ok(Self {
            z: vector()?,
            d: vector()?,
            phi: vector()?,
        })
    }
}

/// The trace weight c_t from c_{t-1} (Algorithm 1, lines 5 and 7; eq. 20).
#[inline]
pub(crate) fn next_trace_weight(
    restart: RestartConvention,
    t: usize,
    previous: f64,
    rho: f64,
    g: f64,
) -> f64 {
    match restart {
        RestartConvention::StateRestart => rho * (previous + g),
        RestartConvention::Algorithm1Literal => {
            if t == 0 {
                rho * g
            } else {
                rho * previous + g
            }
        }
    }
}

/// Checks, before anything is accumulated, that the trace and the products z_t d_t' stay
/// finite: |z_t| <= gamma lambda rho_t |z_{t-1}| + c_t |phi_t| bounds the trace norm.
pub(crate) fn check_trace_bound<S: SampleSource>(
    source: &S,
    params: &LstdParams,
    trajectory: usize,
) -> Result<(), LstdError> {
    let gl = params.gamma() * params.lambda();
    let mut c = 0.0;
    let mut bound = 0.0;
    let mut total = 0.0;
    let mut phi_norm = source.current_norm(0);
    for t in 0..source.len() {
        let rho = source.rho(t);
        c = next_trace_weight(params.restart(), t, c, rho, source.start_weight(t));
        bound = gl * rho * bound + c * phi_norm;
        // |d_t| <= |phi_t| + gamma rho_{t+1} |phi_{t+1}| <= |phi_t| + rho_{t+1} |phi_{t+1}|.
        let next_norm = if t + 1 < source.len() {
            source.current_norm(t + 1)
        } else {
            0.0
        };
        let next_rho = if t + 1 < source.len() {
            source.rho(t + 1)
        } else {
            0.0
        };
        total += bound * (phi_norm + next_rho * next_norm + 1.0) * (1.0 + source.reward(t).abs());
        // A trace beyond sqrt(f64::MAX) makes the products overflow whatever the rewards:
        // the ratios (or the features) are to blame. Below it, the rewards or features are.
        let trace_too_large = bound > 1e154;
        if !(c.is_finite() && bound.is_finite()) || (!total.is_finite() && trace_too_large) {
            return Err(LstdError::TraceOverflow {
                trajectory,
                step: t,
                bound,
            });
        }
        if !total.is_finite() {
            return Err(LstdError::ProductOverflow {
                trajectory,
                step: t,
                bound: total,
            });
        }
        phi_norm = next_norm;
    }
    Ok(())
}

/// Runs the recursion over one validated trajectory and hands each step's
/// (z_t, d_t, r_{t+1}) to `sample`.
pub(crate) fn for_each_sample<S, F>(
    source: &S,
    params: &LstdParams,
    scratch: &mut TraceScratch,
    mut sample: F,
) where
    S: SampleSource,
    F: FnMut(&[f64], &[f64], f64),
{
    let gamma = params.gamma();
    let gl = gamma * params.lambda();
    let restart = params.restart();
    let TraceScratch { z, d, phi } = scratch;
    z.fill(0.0);
    let mut c = 0.0;
    for t in 0..source.len() {
        let rho = source.rho(t);
        c = next_trace_weight(restart, t, c, rho, source.start_weight(t));
        let decay = gl * rho;
        source.write_current(t, phi);
        for (zi, pi) in z.iter_mut().zip(phi.iter()) {
            *zi = decay * *zi + c * pi;
        }
        source.write_difference(t, gamma, d);
        sample(z, d, source.reward(t));
    }
}
