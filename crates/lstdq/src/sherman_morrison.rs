//! The recursive inverse of Appendix D: B^{-1} updated sample by sample by the
//! Sherman-Morrison formula (eq. 37), so that w can be read after any sample in O(q^2).

use crate::trace::{TraceScratch, check_trace_bound, for_each_sample};
use crate::trajectory::SampleSource;
use crate::{AdvantageTrajectory, LstdError, LstdParams, QTrajectory};

/// The inverse of B = delta I + sum_i x_i y_i', kept up to date by eq. 37:
/// (C + x y')^{-1} = C^{-1} - C^{-1} x y' C^{-1} / (1 + y' C^{-1} x).
///
/// B is not symmetric (x is a trace, y a feature difference), so the general rank-one form is
/// used: the row vector y' C^{-1} is computed on its own, never taken as (C^{-1} y)'.
/// Each update is O(q^2) and allocates nothing.
#[derive(Debug, Clone)]
pub struct RecursiveInverse {
    q: usize,
    /// Column-major q x q.
    inverse: Vec<f64>,
    u: Vec<f64>,
    v: Vec<f64>,
    updates: u64,
}

impl RecursiveInverse {
    /// Starts from B = delta I, so B^{-1} = I / delta; delta must be positive and finite.
    pub fn new(dim: usize, delta: f64) -> Result<Self, LstdError> {
        if dim == 0 {
            return Err(LstdError::ZeroDimension);
        }
        if !(delta.is_finite() && delta > 0.0) {
            return Err(LstdError::InvalidParameter {
                name: "delta",
                value: delta,
                range: "(0, inf) (the recursive inverse starts from (delta I)^-1)",
            });
        }
        let mut inverse = vec![0.0; dim * dim];
        for i in 0..dim {
            inverse[i * dim + i] = 1.0 / delta;
        }
        Ok(Self {
            q: dim,
            inverse,
            u: vec![0.0; dim],
            v: vec![0.0; dim],
            updates: 0,
        })
    }

    /// The dimension q.
    pub fn dim(&self) -> usize {
        self.q
    }

    /// How many rank-one updates have been applied.
    pub fn updates(&self) -> u64 {
        self.updates
    }

    /// B^{-1}, column-major q x q.
    pub fn inverse(&self) -> &[f64] {
        &self.inverse
    }

    /// B <- B + x y' (eq. 37). Refuses, leaving B^{-1} unchanged, when the denominator
    /// 1 + y' B^{-1} x vanishes to rounding (the updated B is singular).
    pub fn rank_one_update(&mut self, x: &[f64], y: &[f64]) -> Result<(), LstdError> {
        let q = self.q;
        check_vector("x", q, x)?;
        check_vector("y", q, y)?;
        self.update_unchecked(x, y)
    }

    /// out = B^{-1} v.
    pub fn apply(&self, v: &[f64], out: &mut [f64]) -> Result<(), LstdError> {
        check_vector("v", self.q, v)?;
        check_vector("out", self.q, out)?;
        out.fill(0.0);
        for (j, vj) in v.iter().enumerate() {
            let col = &self.inverse[j * self.q..(j + 1) * self.q];
            for (o, c) in out.iter_mut().zip(col) {
                *o += vj * c;
            }
        }
        Ok(())
    }

    fn update_unchecked(&mut self, x: &[f64], y: &[f64]) -> Result<(), LstdError> {
        let q = self.q;
        let Self { inverse, u, v, .. } = self;
        // u = B^{-1} x, accumulated column by column.
        u.fill(0.0);
        for (j, xj) in x.iter().enumerate() {
            let col = &inverse[j * q..(j + 1) * q];
            for (ui, c) in u.iter_mut().zip(col) {
                *ui += xj * c;
            }
        }
        // v' = y' B^{-1}: v_j is y dotted with column j.
        for (j, vj) in v.iter_mut().enumerate() {
            let col = &inverse[j * q..(j + 1) * q];
            *vj = col.iter().zip(y).map(|(c, yi)| c * yi).sum();
        }
        let yu: f64 = y.iter().zip(u.iter()).map(|(a, b)| a * b).sum();
        let scale: f64 = y.iter().zip(u.iter()).map(|(a, b)| (a * b).abs()).sum();
        let denominator = 1.0 + yu;
        if !denominator.is_finite() || denominator.abs() <= 1e3 * f64::EPSILON * (1.0 + scale) {
            return Err(LstdError::SingularUpdate {
                update: self.updates,
                denominator,
            });
        }
        let inv_den = 1.0 / denominator;
        for (j, vj) in v.iter().enumerate() {
            let f = vj * inv_den;
            let col = &mut inverse[j * q..(j + 1) * q];
            for (c, ui) in col.iter_mut().zip(u.iter()) {
                *c -= f * ui;
            }
        }
        self.updates += 1;
        Ok(())
    }
}

fn check_vector(what: &'static str, q: usize, x: &[f64]) -> Result<(), LstdError> {
    if x.len() != q {
        return Err(LstdError::VectorLength {
            what,
            expected: q,
            found: x.len(),
        });
    }
    if let Some(i) = x.iter().position(|v| !v.is_finite()) {
        return Err(LstdError::NonFinite {
            trajectory: 0,
            step: i,
            what,
            value: x[i],
        });
    }
    Ok(())
}

/// Off-policy LSTDQ(lambda) and LSTD-Q(lambda) with the inverse kept by Sherman-Morrison
/// (Appendix D): after every sample, w_i = B_i^{-1} (sum of z r so far) can be read.
///
/// B starts at delta I and receives z_t (phi_t - gamma rho_{t+1} phi_{t+1})' sample by sample,
/// across trajectory boundaries: the trace restarts with each trajectory, the inverse does not.
#[derive(Debug, Clone)]
pub struct RecursiveLstdq {
    params: LstdParams,
    inverse: RecursiveInverse,
    /// B^{-1} and b before the trajectory being added, restored if it fails.
    backup: Vec<f64>,
    b_backup: Vec<f64>,
    b: Vec<f64>,
    scratch: TraceScratch,
    trajectories: usize,
}

impl RecursiveLstdq {
    /// Dimension q; `params.delta()` must be positive.
    pub fn new(dim: usize, params: LstdParams) -> Result<Self, LstdError> {
        let inverse = RecursiveInverse::new(dim, params.delta())?;
        Ok(Self {
            params,
            inverse,
            backup: vec![0.0; dim * dim],
            b_backup: vec![0.0; dim],
            b: vec![0.0; dim],
            scratch: TraceScratch::new(dim),
            trajectories: 0,
        })
    }

    /// Adds one trajectory of (off-policy) LSTDQ(lambda), sample by sample. On error nothing
    /// of this trajectory is kept.
    pub fn add(&mut self, trajectory: &QTrajectory<'_>) -> Result<(), LstdError> {
        let valid = trajectory.validate(self.trajectories, self.inverse.dim())?;
        self.run(&valid)
    }

    /// Adds one trajectory of off-policy LSTD-Q(lambda), sample by sample.
    pub fn add_advantage(&mut self, trajectory: &AdvantageTrajectory<'_>) -> Result<(), LstdError> {
        let valid = trajectory.validate(self.trajectories, self.inverse.dim())?;
        self.run(&valid)
    }

    /// w = B^{-1} b after the last sample, written into `out`.
    pub fn weights_into(&self, out: &mut [f64]) -> Result<(), LstdError> {
        self.inverse.apply(&self.b, out)
    }

    /// w = B^{-1} b after the last sample.
    pub fn weights(&self) -> Vec<f64> {
        let mut out = vec![0.0; self.b.len()];
        self.inverse
            .apply(&self.b, &mut out)
            .expect("dimensions agree by construction");
        out
    }

    /// The inverse and its update count.
    pub fn inverse(&self) -> &RecursiveInverse {
        &self.inverse
    }

    /// The accumulated b.
    pub fn b(&self) -> &[f64] {
        &self.b
    }

    /// How many trajectories have been added.
    pub fn trajectories(&self) -> usize {
        self.trajectories
    }

    fn run<S: SampleSource>(&mut self, source: &S) -> Result<(), LstdError> {
        check_trace_bound(source, &self.params, self.trajectories)?;
        self.backup.copy_from_slice(self.inverse.inverse());
        let updates_before = self.inverse.updates;
        self.b_backup.copy_from_slice(&self.b);
        let mut failure = None;
        let Self {
            params,
            inverse,
            b,
            scratch,
            ..
        } = self;
        for_each_sample(source, params, scratch, |z, d, r| {
            if failure.is_some() {
                return;
            }
            match inverse.update_unchecked(z, d) {
                Ok(()) => {
                    for (bi, zi) in b.iter_mut().zip(z) {
                        *bi += zi * r;
                    }
                }
                Err(e) => failure = Some(e),
            }
        });
        if let Some(e) = failure {
            self.inverse.inverse.copy_from_slice(&self.backup);
            self.inverse.updates = updates_before;
            self.b.copy_from_slice(&self.b_backup);
            return Err(e);
        }
        self.trajectories += 1;
        Ok(())
    }
}
