//! The sufficient statistics (A, b) and their blocked construction (Algorithm 1, lines 10-13).

use faer::linalg::matmul::matmul;
use faer::{Accum, Mat, MatRef, Par};

use crate::trace::{TraceScratch, check_trace_bound, for_each_sample};
use crate::{AdvantageTrajectory, LstdError, LstdParams, QTrajectory};

/// The sums A = sum_k A^k and b = sum_k b^k over trajectories (Algorithm 1, line 13, without
/// the regulariser: delta I is added to a copy when solving, never to the stored A).
///
/// Statistics add across trajectories ([`Statistics::merge`]), so they can be built in pieces
/// (for example one per thread) and combined.
#[derive(Debug, Clone, PartialEq)]
pub struct Statistics {
    a: Mat<f64>,
    b: Vec<f64>,
    trajectories: usize,
    samples: u64,
}

impl Statistics {
    /// Zero statistics of dimension q; [`LstdError::TooLarge`] when A (q x q) cannot be
    /// allocated.
    pub fn zeros(dim: usize) -> Result<Self, LstdError> {
        Ok(Self {
            a: crate::alloc::zero_matrix(dim, dim, "matrix A", dim)?,
            b: crate::alloc::zeros(dim, 1, "vector b", dim)?,
            trajectories: 0,
            samples: 0,
        })
    }

    /// Statistics from a given A (q x q) and b (q), for users who build them elsewhere.
    pub fn from_parts(a: MatRef<'_, f64>, b: &[f64]) -> Result<Self, LstdError> {
        let q = b.len();
        if a.nrows() != q || a.ncols() != q {
            return Err(LstdError::VectorLength {
                what: "A (rows and columns)",
                expected: q,
                found: if a.nrows() != q { a.nrows() } else { a.ncols() },
            });
        }
        Ok(Self {
            a: a.to_owned(),
            b: b.to_vec(),
            trajectories: 0,
            samples: 0,
        })
    }

    /// The dimension q.
    pub fn dim(&self) -> usize {
        self.b.len()
    }

    /// The matrix A = sum_t z_t (phi_t - gamma rho_{t+1} phi_{t+1})' (Algorithm 1, line 10).
    pub fn a(&self) -> MatRef<'_, f64> {
        self.a.as_ref()
    }

    /// The vector b = sum_t z_t r_{t+1} (Algorithm 1, line 11).
    pub fn b(&self) -> &[f64] {
        &self.b
    }

    /// How many trajectories went into these statistics.
    pub fn trajectories(&self) -> usize {
        self.trajectories
    }

    /// How many transitions (samples) went into these statistics.
    pub fn samples(&self) -> u64 {
        self.samples
    }

    /// Adds another set of statistics: A += A', b += b'.
    pub fn merge(&mut self, other: &Statistics) -> Result<(), LstdError> {
        if other.dim() != self.dim() {
            return Err(LstdError::MergeMismatch {
                expected: self.dim(),
                found: other.dim(),
            });
        }
        self.a += &other.a;
        for (x, y) in self.b.iter_mut().zip(&other.b) {
            *x += y;
        }
        self.trajectories += other.trajectories;
        self.samples += other.samples;
        Ok(())
    }

    /// Multiplies A and b by `factor`: the forgetting factor beta of on-policy NAC.
    /// A factor that is negative or not finite is refused.
    pub fn scale(&mut self, factor: f64) -> Result<(), LstdError> {
        if !(factor.is_finite() && factor >= 0.0) {
            return Err(LstdError::InvalidParameter {
                name: "scale factor",
                value: factor,
                range: "[0, inf)",
            });
        }
        self.a *= faer::Scale(factor);
        for x in &mut self.b {
            *x *= factor;
        }
        Ok(())
    }

    pub(crate) fn a_mut(&mut self) -> &mut Mat<f64> {
        &mut self.a
    }

    pub(crate) fn b_mut(&mut self) -> &mut Vec<f64> {
        &mut self.b
    }
}

/// Streams trajectories into [`Statistics`].
///
/// For each step the backward-view recursion writes the trace z_t and the difference
/// d_t = phi_t - gamma rho_{t+1} phi_{t+1} into a column of a block; a full block is multiplied
/// at once, [A | b] += Z [D; r]' (one faer product gives A and b together). The recursion is
/// O(T q) and sequential; the products carry the O(T q^2) flops. Blocks span trajectory
/// boundaries, so short trajectories cost no extra calls.
///
/// The builder keeps its buffers across [`StatisticsBuilder::finish`], so one builder serves
/// every policy-improvement iteration without allocating.
#[derive(Debug, Clone)]
pub struct StatisticsBuilder {
    q: usize,
    params: LstdParams,
    block_cols: usize,
    filled: usize,
    z_block: Vec<f64>,
    d_block: Vec<f64>,
    a_aug: Mat<f64>,
    scratch: TraceScratch,
    trajectories: usize,
    samples: u64,
    par: Par,
}

impl StatisticsBuilder {
    /// A builder for critic dimension `dim` (q) with the given constants. The products run on
    /// the calling thread; see [`StatisticsBuilder::with_parallelism`].
    ///
    /// Errors: [`LstdError::ZeroDimension`] for q = 0, [`LstdError::TooLarge`] when the
    /// q x (q + 1) accumulator or the blocks cannot be allocated.
    pub fn new(dim: usize, params: LstdParams) -> Result<Self, LstdError> {
        if dim == 0 {
            return Err(LstdError::ZeroDimension);
        }
        // About 256 KiB per block: the two blocks stay in the second-level cache.
        let block_cols = (32_768 / dim).clamp(256, 8_192);
        let rows_plus_one = dim.checked_add(1).ok_or(LstdError::TooLarge {
            what: "matrix [A | b]",
            dim,
        })?;
        // The q x (q + 1) accumulator first: when anything is too large, it is.
        let a_aug = crate::alloc::zero_matrix(dim, rows_plus_one, "matrix [A | b]", dim)?;
        Ok(Self {
            q: dim,
            params,
            block_cols,
            filled: 0,
            z_block: crate::alloc::zeros(dim, block_cols, "trace block", dim)?,
            d_block: crate::alloc::zeros(rows_plus_one, block_cols, "difference block", dim)?,
            a_aug,
            scratch: TraceScratch::new(dim)?,
            trajectories: 0,
            samples: 0,
            par: Par::Seq,
        })
    }

    /// Sets the parallelism of the block products (default: sequential, which is right when
    /// independent runs are already spread over the cores).
    pub fn with_parallelism(mut self, par: Par) -> Self {
        self.par = par;
        self
    }

    /// Sets how many samples a block holds before it is multiplied (at least 1; the default
    /// keeps each block near 256 KiB). Larger blocks mean fewer, larger products; the
    /// statistics do not depend on it beyond rounding. Pending samples are multiplied first.
    /// [`LstdError::TooLarge`] when the blocks cannot be allocated.
    pub fn with_block_columns(mut self, columns: usize) -> Result<Self, LstdError> {
        self.flush();
        let columns = columns.max(1);
        self.z_block = crate::alloc::zeros(self.q, columns, "trace block", self.q)?;
        self.d_block = crate::alloc::zeros(self.q + 1, columns, "difference block", self.q)?;
        self.block_cols = columns;
        Ok(self)
    }

    /// How many samples a block holds.
    pub fn block_columns(&self) -> usize {
        self.block_cols
    }

    /// The constants in use.
    pub fn params(&self) -> &LstdParams {
        &self.params
    }

    /// The dimension q.
    pub fn dim(&self) -> usize {
        self.q
    }

    /// Adds one trajectory of (off-policy) LSTDQ(lambda), Algorithm 1 lines 3-11. On-policy
    /// LSTDQ(lambda) (eq. 2-3) is the case rho = 1, g_0 = 1.
    ///
    /// The trajectory is checked in full before anything is accumulated: on error the builder
    /// is unchanged.
    pub fn add(&mut self, trajectory: &QTrajectory<'_>) -> Result<(), LstdError> {
        if self.q == 0 {
            return Err(LstdError::ZeroDimension);
        }
        let valid = trajectory.validate(self.trajectories, self.q)?;
        check_trace_bound(&valid, &self.params, self.trajectories)?;
        self.accumulate(&valid);
        Ok(())
    }

    /// Adds one trajectory of off-policy LSTD-Q(lambda) (section 2.4): phi~_t = [psi_t; adv_t]
    /// in the trace, phi~_t - gamma phi-_{t+1} in the difference, without rho_{t+1}.
    pub fn add_advantage(&mut self, trajectory: &AdvantageTrajectory<'_>) -> Result<(), LstdError> {
        if self.q == 0 {
            return Err(LstdError::ZeroDimension);
        }
        let valid = trajectory.validate(self.trajectories, self.q)?;
        check_trace_bound(&valid, &self.params, self.trajectories)?;
        self.accumulate(&valid);
        Ok(())
    }

    /// Returns the statistics of everything added since the last call and resets the builder
    /// (its buffers are kept).
    pub fn finish(&mut self) -> Statistics {
        self.flush();
        let q = self.q;
        let mut stats = Statistics {
            a: self.a_aug.as_ref().subcols(0, q).to_owned(),
            b: Vec::new(),
            trajectories: 0,
            samples: 0,
        };
        stats.b_mut().extend((0..q).map(|i| self.a_aug[(i, q)]));
        stats.trajectories = self.trajectories;
        stats.samples = self.samples;
        self.a_aug.fill(0.0);
        self.trajectories = 0;
        self.samples = 0;
        stats
    }

    fn accumulate<S: crate::trajectory::SampleSource>(&mut self, source: &S) {
        let q = self.q;
        let Self {
            params,
            block_cols,
            filled,
            z_block,
            d_block,
            a_aug,
            scratch,
            par,
            ..
        } = self;
        for_each_sample(source, params, scratch, |z, d, r| {
            let j = *filled;
            z_block[j * q..(j + 1) * q].copy_from_slice(z);
            let col = &mut d_block[j * (q + 1)..(j + 1) * (q + 1)];
            col[..q].copy_from_slice(d);
            col[q] = r;
            *filled += 1;
            if *filled == *block_cols {
                multiply_block(a_aug, z_block, d_block, q, *filled, *par);
                *filled = 0;
            }
        });
        self.trajectories += 1;
        self.samples += source.len() as u64;
    }

    fn flush(&mut self) {
        if self.filled > 0 {
            multiply_block(
                &mut self.a_aug,
                &self.z_block,
                &self.d_block,
                self.q,
                self.filled,
                self.par,
            );
            self.filled = 0;
        }
    }
}

/// [A | b] += Z [D; r]' for the first `cols` columns of the blocks.
fn multiply_block(
    a_aug: &mut Mat<f64>,
    z_block: &[f64],
    d_block: &[f64],
    q: usize,
    cols: usize,
    par: Par,
) {
    let z = MatRef::from_column_major_slice(&z_block[..q * cols], q, cols);
    let d = MatRef::from_column_major_slice(&d_block[..(q + 1) * cols], q + 1, cols);
    matmul(a_aug.as_mut(), Accum::Add, z, d.transpose(), 1.0, par);
}
