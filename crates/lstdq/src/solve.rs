//! Solving (A + delta I) w = b by LU with partial pivoting (Algorithm 1, lines 13-14).

use faer::Mat;
use faer::linalg::solvers::DenseSolveCore;
use faer::prelude::*;

use crate::{LstdError, Statistics};

/// The default limit on the 1-norm condition number of A + delta I: beyond it, about four
/// of the sixteen significant digits of w remain, and the answer is refused.
pub const DEFAULT_MAX_CONDITION: f64 = 1e12;

/// How to solve: the regulariser delta and the largest acceptable condition number.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolveOptions {
    delta: f64,
    max_condition: f64,
}

impl SolveOptions {
    /// Regulariser delta >= 0 (finite) and the default condition limit.
    pub fn new(delta: f64) -> Result<Self, LstdError> {
        crate::params::check_delta(delta)?;
        Ok(Self {
            delta,
            max_condition: DEFAULT_MAX_CONDITION,
        })
    }

    /// Sets the condition limit (must be above 1; infinity accepts any non-singular A).
    pub fn with_max_condition(mut self, max_condition: f64) -> Result<Self, LstdError> {
        // Written so that NaN is refused too.
        if max_condition.is_nan() || max_condition <= 1.0 {
            return Err(LstdError::InvalidParameter {
                name: "max_condition",
                value: max_condition,
                range: "(1, inf]",
            });
        }
        self.max_condition = max_condition;
        Ok(self)
    }

    /// The regulariser delta.
    pub fn delta(&self) -> f64 {
        self.delta
    }

    /// The condition limit.
    pub fn max_condition(&self) -> f64 {
        self.max_condition
    }
}

/// The critic weights w = (A + delta I)^{-1} b and the conditioning of the solve.
#[derive(Debug, Clone, PartialEq)]
pub struct Solution {
    /// The weights w (for LSTD-Q(lambda): [v; eta], value weights first).
    pub w: Vec<f64>,
    /// The 1-norm condition number ||A + delta I||_1 ||(A + delta I)^{-1}||_1.
    pub condition: f64,
}

impl Solution {
    /// Splits w = [v; eta] after the first `state_dim` entries: for off-policy LSTD-Q(lambda)
    /// the value weights v and the advantage weights eta (the natural gradient in NAC,
    /// Algorithm 2 line 30). Returns `None` when `state_dim` exceeds the dimension.
    pub fn split(&self, state_dim: usize) -> Option<(&[f64], &[f64])> {
        (state_dim <= self.w.len()).then(|| self.w.split_at(state_dim))
    }
}

impl Statistics {
    /// Solves (A + delta I) w = b with the default condition limit.
    pub fn solve(&self, delta: f64) -> Result<Solution, LstdError> {
        self.solve_with(&SolveOptions::new(delta)?)
    }

    /// Solves (A + delta I) w = b. The regulariser is added to a copy of A; the stored
    /// statistics never change. A is not symmetric, so the factorisation is LU with partial
    /// pivoting; the condition number is computed from the explicit inverse (O(q^3), the same
    /// order as the factorisation).
    pub fn solve_with(&self, options: &SolveOptions) -> Result<Solution, LstdError> {
        let q = self.dim();
        if q == 0 {
            return Err(LstdError::ZeroDimension);
        }
        let mut m: Mat<f64> = self.a().to_owned();
        for i in 0..q {
            m[(i, i)] += options.delta();
        }
        if !all_finite(m.as_ref()) || self.b().iter().any(|v| !v.is_finite()) {
            return Err(LstdError::NonFiniteStatistics);
        }
        let lu = m.partial_piv_lu();
        crate::upper_state::clear_upper_state();
        let u = lu.U();
        if (0..q).any(|i| u[(i, i)] == 0.0) {
            return Err(LstdError::Singular {
                condition: f64::INFINITY,
            });
        }
        let inverse = lu.inverse();
        crate::upper_state::clear_upper_state();
        if !all_finite(inverse.as_ref()) {
            return Err(LstdError::Singular {
                condition: f64::INFINITY,
            });
        }
        let condition = norm_1(m.as_ref()) * norm_1(inverse.as_ref());
        if !condition.is_finite() {
            return Err(LstdError::Singular { condition });
        }
        if condition > options.max_condition() {
            return Err(LstdError::IllConditioned {
                condition,
                limit: options.max_condition(),
            });
        }
        let rhs = MatRef::from_column_major_slice(self.b(), q, 1);
        let x = lu.solve(rhs);
        crate::upper_state::clear_upper_state();
        let w: Vec<f64> = (0..q).map(|i| x[(i, 0)]).collect();
        if w.iter().any(|v| !v.is_finite()) {
            return Err(LstdError::Singular {
                condition: f64::INFINITY,
            });
        }
        Ok(Solution { w, condition })
    }
}

/// The operator 1-norm: the largest column sum of absolute values.
pub(crate) fn norm_1(m: MatRef<'_, f64>) -> f64 {
    (0..m.ncols())
        .map(|j| (0..m.nrows()).map(|i| m[(i, j)].abs()).sum::<f64>())
        .fold(0.0, f64::max)
}

fn all_finite(m: MatRef<'_, f64>) -> bool {
    (0..m.ncols()).all(|j| (0..m.nrows()).all(|i| m[(i, j)].is_finite()))
}
