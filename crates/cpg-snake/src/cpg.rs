//! The central pattern generator: eq. 27 for the phase, eq. 26 (in this crate's reading) for
//! the joint targets.

use std::f64::consts::TAU;

/// The CPG state Lambda with its update rule, eq. 27:
/// `Lambda(t+1) = Lambda(t) + omega(t)`, `omega = omega0 + a * delta_omega`, `a` in {0, 1}.
///
/// Lambda is kept in `[0, 2 pi)`: the torques depend on it only through cosines, so wrapping
/// changes nothing but keeps the observation bounded.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cpg {
    lambda: f64,
}

impl Cpg {
    /// A CPG at phase `lambda` (wrapped into `[0, 2 pi)`).
    pub fn new(lambda: f64) -> Self {
        Self {
            lambda: wrap_angle(lambda),
        }
    }

    /// The phase Lambda in `[0, 2 pi)`.
    pub fn lambda(&self) -> f64 {
        self.lambda
    }

    /// Eq. 27: advance the phase by `omega`.
    pub fn advance(&mut self, omega: f64) {
        self.lambda = wrap_angle(self.lambda + omega);
    }
}

/// Eq. 26 as this crate reads it: the target angle of the joint numbered `i` (1-based, counted
/// from the tail so that the body wave runs from head to tail) is
/// `xi1 * cos(Lambda + i * xi2 + xi3)`; a PD servo turns the target into a torque.
pub fn joint_target(lambda: f64, i: usize, xi1: f64, xi2: f64, xi3: f64) -> f64 {
    xi1 * (lambda + i as f64 * xi2 + xi3).cos()
}

/// Eq. 26 for every joint at once: `targets[j]` is the target of joint j (between link j and
/// link j + 1, link 0 being the head), which eq. 26 numbers `i = n - j` from the tail, with
/// `n = targets.len()`, so that the wave runs head to tail.
///
/// The cosines `xi1 cos(Lambda + i xi2 + xi3)` come from one rotation per joint instead of one
/// `cos` call each: the same numbers as [`joint_target`] to within a few ulps.
pub(crate) fn joint_targets(lambda: f64, xi1: f64, xi2: f64, xi3: f64, targets: &mut [f32]) {
    let n_joints = targets.len();
    let (s0, c0) = (lambda + xi3 + xi2).sin_cos();
    let (sw, cw) = xi2.sin_cos();
    let (mut re, mut im) = (c0, s0);
    for i in 1..=n_joints {
        targets[n_joints - i] = (xi1 * re) as f32;
        (re, im) = (re * cw - im * sw, re * sw + im * cw);
    }
}

/// `angle` wrapped into `[0, 2 pi)`, guarding against the rounding of `rem_euclid`, which can
/// return exactly `2 pi` for a tiny negative input.
pub fn wrap_angle(angle: f64) -> f64 {
    let w = angle.rem_euclid(TAU);
    if w >= TAU { 0.0 } else { w }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_handles_tiny_negative() {
        assert_eq!(wrap_angle(-1e-18), 0.0);
        assert!(wrap_angle(-1e-18) < TAU);
        assert!((wrap_angle(-0.5) - (TAU - 0.5)).abs() < 1e-15);
        assert!((wrap_angle(7.0) - (7.0 - TAU)).abs() < 1e-15);
    }

    #[test]
    fn all_joint_targets_match_the_direct_formula() {
        let (xi1, xi2, xi3) = (0.5, TAU / 9.0, 2.8);
        let mut targets = [0.0_f32; 9];
        for k in 0..50 {
            let lambda = k as f64 * 0.13;
            joint_targets(lambda, xi1, xi2, xi3, &mut targets);
            for (j, &t) in targets.iter().enumerate() {
                let direct = joint_target(lambda, 9 - j, xi1, xi2, xi3) as f32;
                // A few f64 ulps of drift in the rotation vanish in the rounding to f32.
                assert!(
                    (t - direct).abs() <= 2.0 * f32::EPSILON,
                    "{j}: {t} vs {direct}"
                );
            }
        }
    }

    #[test]
    fn cpg_advances_by_omega() {
        let mut c = Cpg::new(0.0);
        c.advance(1.0);
        c.advance(1.0);
        assert!((c.lambda() - 2.0).abs() < 1e-15);
        // 1000 steps of 2 pi / 1000 is one cycle: back to (almost) zero.
        let mut c = Cpg::new(0.0);
        for _ in 0..1000 {
            c.advance(TAU / 1000.0);
        }
        let l = c.lambda();
        assert!(l < 1e-9 || TAU - l < 1e-9, "lambda after a cycle: {l}");
    }
}
