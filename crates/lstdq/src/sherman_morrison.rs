//! The recursive inverse of Appendix D: B^{-1} updated sample by sample by the
//! Sherman-Morrison formula (eq. 37), so that w can be read after any sample in O(q^2).

use crate::alloc::zeros;
use crate::solve::DEFAULT_MAX_CONDITION;
use crate::trace::{TraceScratch, check_trace_bound, for_each_sample};
use crate::trajectory::SampleSource;
use crate::{AdvantageTrajectory, LstdError, LstdParams, QTrajectory};

/// The largest relative residual ||B w - b||_1 / (||B||_1 ||w||_1 + ||b||_1) that
/// [`RecursiveLstdq::weights`] accepts. A backward-stable solve leaves about q eps cond(B);
/// beyond 1e-6 fewer than six digits of w are trustworthy.
pub const MAX_RECURSIVE_RESIDUAL: f64 = 1e-6;

/// The inverse of B = delta I + sum_i x_i y_i', kept up to date by eq. 37:
/// (C + x y')^{-1} = C^{-1} - C^{-1} x y' C^{-1} / (1 + y' C^{-1} x).
///
/// B is not symmetric (x is a trace, y a feature difference), so the general rank-one form is
/// used: the row vector y' C^{-1} is computed on its own, never taken as (C^{-1} y)'.
/// Each update is O(q^2) and allocates nothing. B itself is kept beside its inverse, so that
/// the conditioning of B and the accuracy of the kept inverse can be checked
/// ([`RecursiveInverse::condition`], [`RecursiveLstdq::weights`]).
#[derive(Debug, Clone)]
pub struct RecursiveInverse {
    q: usize,
    /// Column-major q x q.
    inverse: Vec<f64>,
    /// B, column-major q x q.
    matrix: Vec<f64>,
    u: Vec<f64>,
    v: Vec<f64>,
    updates: u64,
}

impl RecursiveInverse {
    /// Starts from B = delta I, so B^{-1} = I / delta; delta must be positive and finite, and
    /// so must 1 / delta (a subnormal delta is refused).
    ///
    /// Errors: [`LstdError::ZeroDimension`], [`LstdError::InvalidParameter`] for delta,
    /// [`LstdError::TooLarge`] when the two q x q matrices cannot be allocated.
    pub fn new(dim: usize, delta: f64) -> Result<Self, LstdError> {
        if dim == 0 {
            return Err(LstdError::ZeroDimension);
        }
        if !(delta.is_finite() && delta > 0.0 && (1.0 / delta).is_finite()) {
            return Err(LstdError::InvalidParameter {
                name: "delta",
                value: delta,
                range: "(0, inf) with 1/delta finite (the recursive inverse starts from (delta I)^-1)",
            });
        }
        let mut inverse = zeros(dim, dim, "inverse B^-1", dim)?;
        let mut matrix = zeros(dim, dim, "matrix B", dim)?;
        for i in 0..dim {
            inverse[i * dim + i] = 1.0 / delta;
            matrix[i * dim + i] = delta;
        }
        Ok(Self {
            q: dim,
            inverse,
            matrix,
            u: zeros(dim, 1, "update vector", dim)?,
            v: zeros(dim, 1, "update vector", dim)?,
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

    /// B^{-1} as kept by the updates, column-major q x q, unchecked: when B is
    /// ill-conditioned its entries may be rounding noise. [`RecursiveInverse::apply`] checks
    /// the product it returns.
    pub fn inverse(&self) -> &[f64] {
        &self.inverse
    }

    /// B = delta I + sum_i x_i y_i', column-major q x q.
    pub fn matrix(&self) -> &[f64] {
        &self.matrix
    }

    /// The 1-norm condition estimate ||B||_1 ||B^-1||_1 with the kept inverse (infinite when
    /// either is not finite).
    pub fn condition(&self) -> f64 {
        let c = column_norm(&self.matrix, self.q) * column_norm(&self.inverse, self.q);
        if c.is_nan() { f64::INFINITY } else { c }
    }

    /// B <- B + x y' (eq. 37). Refuses, leaving B^{-1} unchanged, when the denominator
    /// 1 + y' B^{-1} x vanishes to rounding (the updated B is singular:
    /// [`LstdError::SingularUpdate`]) or is not finite (y' B^{-1} x overflows:
    /// [`LstdError::UpdateOverflow`]); x and y must have q finite entries
    /// ([`LstdError::VectorLength`], [`LstdError::NonFinite`]).
    pub fn rank_one_update(&mut self, x: &[f64], y: &[f64]) -> Result<(), LstdError> {
        let q = self.q;
        check_vector("x", q, x)?;
        check_vector("y", q, y)?;
        self.update_unchecked(x, y)
    }

    /// out = B^{-1} v, checked as [`RecursiveLstdq::weights`] checks its w: the kept inverse
    /// has no pivoting, and when B is ill-conditioned relative to delta (a tiny delta against
    /// the updates, say) its entries cancel to rounding noise while every update looks fine.
    /// So out is returned only when it is finite and solves B out = v to a relative residual
    /// ||B out - v||_1 / (||B||_1 ||out||_1 + ||v||_1) of at most [`MAX_RECURSIVE_RESIDUAL`],
    /// and when the condition estimate ||B||_1 ||B^-1||_1 is at most [`DEFAULT_MAX_CONDITION`].
    /// The residual is measured against B itself, which is kept beside its inverse, so the
    /// check is independent of the scale of B and v.
    ///
    /// Errors: [`LstdError::VectorLength`] or [`LstdError::NonFinite`] for v or out,
    /// [`LstdError::NonFiniteStatistics`] when the product overflows (the inverse has grown
    /// beyond the range of `f64`), [`LstdError::LostAccuracy`], [`LstdError::IllConditioned`].
    /// On error `out` holds the unchecked product.
    pub fn apply(&self, v: &[f64], out: &mut [f64]) -> Result<(), LstdError> {
        check_vector("v", self.q, v)?;
        check_vector("out", self.q, out)?;
        self.apply_unchecked(v, out);
        self.check_solution(v, out)
    }

    /// out = B^{-1} v with the kept inverse, lengths known to be q.
    fn apply_unchecked(&self, v: &[f64], out: &mut [f64]) {
        out.fill(0.0);
        for (j, vj) in v.iter().enumerate() {
            let col = &self.inverse[j * self.q..(j + 1) * self.q];
            for (o, c) in out.iter_mut().zip(col) {
                *o += vj * c;
            }
        }
    }

    /// Whether x, computed with the kept inverse, solves B x = rhs: finite, a relative
    /// residual of at most [`MAX_RECURSIVE_RESIDUAL`] and a condition estimate of at most
    /// [`DEFAULT_MAX_CONDITION`]. The residual comes first: when it is large the kept inverse
    /// has lost its accuracy, and the condition estimate made with it means nothing (a B of
    /// condition 1 can have a kept inverse of norm 1e284).
    fn check_solution(&self, rhs: &[f64], x: &[f64]) -> Result<(), LstdError> {
        let q = self.q;
        let matrix = &self.matrix;
        if x.iter().chain(matrix).chain(rhs).any(|v| !v.is_finite()) {
            return Err(LstdError::NonFiniteStatistics);
        }
        let condition = self.condition();
        // r = B x - rhs, column by column.
        let mut residual: Vec<f64> = rhs.iter().map(|v| -v).collect();
        for (j, xj) in x.iter().enumerate() {
            for (r, c) in residual.iter_mut().zip(&matrix[j * q..(j + 1) * q]) {
                *r += c * xj;
            }
        }
        let l1 = |v: &[f64]| v.iter().map(|e| e.abs()).sum::<f64>();
        let scale = column_norm(matrix, q) * l1(x) + l1(rhs);
        let relative = if scale > 0.0 {
            l1(&residual) / scale
        } else {
            0.0
        };
        if relative.is_nan() || relative > MAX_RECURSIVE_RESIDUAL {
            return Err(LstdError::LostAccuracy {
                residual: relative,
                limit: MAX_RECURSIVE_RESIDUAL,
                condition,
            });
        }
        if condition > DEFAULT_MAX_CONDITION {
            return Err(LstdError::IllConditioned {
                condition,
                limit: DEFAULT_MAX_CONDITION,
            });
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
        if !denominator.is_finite() {
            return Err(LstdError::UpdateOverflow {
                update: self.updates,
                product: yu,
            });
        }
        if denominator.abs() <= 1e3 * f64::EPSILON * (1.0 + scale) {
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
        // B += x y', column j gains y_j x.
        for (j, yj) in y.iter().enumerate() {
            let col = &mut self.matrix[j * q..(j + 1) * q];
            for (c, xi) in col.iter_mut().zip(x) {
                *c += yj * xi;
            }
        }
        self.updates += 1;
        Ok(())
    }
}

/// The largest column sum of absolute values of a column-major q x q matrix.
fn column_norm(m: &[f64], q: usize) -> f64 {
    m.chunks(q.max(1))
        .map(|col| col.iter().map(|v| v.abs()).sum::<f64>())
        .fold(0.0, f64::max)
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
    /// B^{-1}, B and b before the trajectory being added, restored if it fails.
    backup: Vec<f64>,
    matrix_backup: Vec<f64>,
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
            backup: zeros(dim, dim, "backup of B^-1", dim)?,
            matrix_backup: zeros(dim, dim, "backup of B", dim)?,
            b_backup: zeros(dim, 1, "backup of b", dim)?,
            b: zeros(dim, 1, "vector b", dim)?,
            scratch: TraceScratch::new(dim)?,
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

    /// w = B^{-1} b after the last sample, written into `out`, checked as
    /// [`RecursiveLstdq::weights`] checks it (on error `out` holds the unchecked product).
    pub fn weights_into(&self, out: &mut [f64]) -> Result<(), LstdError> {
        check_vector("out", self.inverse.q, out)?;
        self.inverse.apply_unchecked(&self.b, out);
        self.inverse.check_solution(&self.b, out)
    }

    /// w = B^{-1} b after the last sample.
    ///
    /// The recursion has no pivoting, so its rounding errors grow with the condition of B;
    /// w is returned only when it is finite, B is finite, the relative residual
    /// ||B w - b||_1 / (||B||_1 ||w||_1 + ||b||_1) is at most [`MAX_RECURSIVE_RESIDUAL`] and
    /// the condition estimate ||B||_1 ||B^-1||_1 is at most [`DEFAULT_MAX_CONDITION`]
    /// (the checks of [`RecursiveInverse::apply`]). Otherwise
    /// [`LstdError::NonFiniteStatistics`], [`LstdError::LostAccuracy`] or
    /// [`LstdError::IllConditioned`].
    pub fn weights(&self) -> Result<Vec<f64>, LstdError> {
        let mut out = zeros(self.b.len(), 1, "weights", self.b.len())?;
        self.weights_into(&mut out)?;
        Ok(out)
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
        self.matrix_backup.copy_from_slice(self.inverse.matrix());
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
            self.inverse.matrix.copy_from_slice(&self.matrix_backup);
            self.inverse.updates = updates_before;
            self.b.copy_from_slice(&self.b_backup);
            return Err(e);
        }
        self.trajectories += 1;
        Ok(())
    }
}
