//! The central pattern generator: eq. 27 for the phase, eq. 26 (in this crate's reading) for
//! the joint targets.
//!
//! Every phase here is a sum: Lambda + omega in eq. 27, Lambda + i xi2 + xi3 in eq. 26. f64
//! rounds a sum to about 1.1e-16 of its largest term, so a term far smaller than the others
//! is lost (omega = 1e-300 leaves Lambda where it was: the CPG stands still) and a term far
//! larger swamps the others (omega = 1e300 makes Lambda + omega = omega at every step: the
//! CPG stands still too, at a phase that is the remainder of 1e300). The public functions
//! therefore take phase terms of magnitude at most [`MAX_PHASE`] (a billion turns) and phase
//! increments of magnitude at least [`MIN_PHASE_STEP`] (or exactly 0), which keeps every term
//! to seven significant digits against the others; `SnakeParams::validate` holds the
//! simulator's constants to the same rule, so its own step calls the unchecked forms.

use std::f64::consts::TAU;

use crate::SnakeError;

/// The ratio below which a term of a sum is lost to rounding against the sum's largest term,
/// as far as this crate is concerned: f64 keeps a term 1e-9 of the largest to 1.1e-7 of
/// itself, seven significant digits.
pub(crate) const PHASE_RESOLUTION: f64 = 1e-9;

/// The largest magnitude of a phase term (Lambda, omega, i xi2, xi3, a start phase or an
/// angle to wrap): 2 pi 1e9 rad, a billion turns. There f64 rounds a sum with a phase in
/// [0, 2 pi) by at most 4.8e-7 rad, and the reduction into [0, 2 pi) against f64's 2 pi
/// (short of the true 2 pi by 2.4e-16) drifts by 2.4e-7 rad.
pub const MAX_PHASE: f64 = TAU / PHASE_RESOLUTION;

/// The smallest non-zero magnitude of a phase increment omega (rad per control step):
/// 2 pi 1e-9 rad, 1e-9 of the largest phase Lambda < 2 pi it is added to, so that eq. 27
/// keeps it to 1.1e-7 of itself. (A CPG at this rate turns once in a billion steps.)
pub const MIN_PHASE_STEP: f64 = TAU * PHASE_RESOLUTION;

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
    ///
    /// Errors: [`SnakeError::InvalidArgument`] for a lambda that is not finite or beyond
    /// [`MAX_PHASE`] in magnitude (its remainder would be rounding noise).
    pub fn new(lambda: f64) -> Result<Self, SnakeError> {
        check_phase("lambda", lambda)?;
        Ok(Self::starting_at(lambda))
    }

    /// [`Cpg::new`] for a phase the caller has checked (a validated start pose).
    pub(crate) fn starting_at(lambda: f64) -> Self {
        Self {
            lambda: wrap(lambda),
        }
    }

    /// The phase Lambda in `[0, 2 pi)`.
    pub fn lambda(&self) -> f64 {
        self.lambda
    }

    /// Eq. 27: advance the phase by `omega`.
    ///
    /// Errors: [`SnakeError::InvalidArgument`], leaving the phase as it was, for an omega
    /// that is not finite, beyond [`MAX_PHASE`], or non-zero and below [`MIN_PHASE_STEP`] in
    /// magnitude: the phase would be NaN, or the increment lost to rounding (1e300 and
    /// 1e-300 both leave the phase standing).
    pub fn advance(&mut self, omega: f64) -> Result<(), SnakeError> {
        check_phase_step("omega", omega)?;
        self.step(omega);
        Ok(())
    }

    /// [`Cpg::advance`] for an increment the caller has checked (the simulator's omega0 and
    /// omega0 + delta_omega, checked by `SnakeParams::validate`).
    pub(crate) fn step(&mut self, omega: f64) {
        self.lambda = wrap(self.lambda + omega);
    }
}

/// Eq. 26 as this crate reads it: the target angle of the joint numbered `i` (1-based, counted
/// from the tail so that the body wave runs from head to tail) is
/// `xi1 * cos(Lambda + i * xi2 + xi3)`; a PD servo turns the target into a torque.
///
/// Errors: [`SnakeError::InvalidArgument`] for a non-finite argument, or for a phase whose
/// terms exceed [`MAX_PHASE`]: |Lambda| + i |xi2| + |xi3| must be at most that, or the
/// rounding of the sum swamps Lambda (with xi3 = 1e300 every Lambda gives the same target).
pub fn joint_target(
    lambda: f64,
    i: usize,
    xi1: f64,
    xi2: f64,
    xi3: f64,
) -> Result<f64, SnakeError> {
    for (name, value) in [("lambda", lambda), ("xi1", xi1), ("xi2", xi2), ("xi3", xi3)] {
        if !value.is_finite() {
            return Err(SnakeError::InvalidArgument {
                name,
                value,
                reason: "must be finite",
            });
        }
    }
    let terms = lambda.abs() + i as f64 * xi2.abs() + xi3.abs();
    if terms > MAX_PHASE {
        return Err(SnakeError::InvalidArgument {
            name: "|lambda| + i |xi2| + |xi3|",
            value: terms,
            reason: "exceeds MAX_PHASE (2 pi 1e9 rad), where f64 rounds the phase of eq. 26 away",
        });
    }
    Ok(target_angle(lambda, i, xi1, xi2, xi3))
}

/// [`joint_target`] for arguments the caller has checked (the start posture of validated
/// parameters and pose).
pub(crate) fn target_angle(lambda: f64, i: usize, xi1: f64, xi2: f64, xi3: f64) -> f64 {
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
///
/// Errors: [`SnakeError::InvalidArgument`] for an angle that is not finite (its remainder is
/// NaN) or beyond [`MAX_PHASE`] in magnitude (its remainder against f64's 2 pi is off by more
/// than 2.4e-7 rad, and at 1e300 by more than a turn).
pub fn wrap_angle(angle: f64) -> Result<f64, SnakeError> {
    check_phase("angle", angle)?;
    Ok(wrap(angle))
}

/// [`wrap_angle`] for an angle the caller has checked (the simulator's own phases and
/// sensor angles, which lie within a turn).
pub(crate) fn wrap(angle: f64) -> f64 {
    let w = angle.rem_euclid(TAU);
    if w >= TAU { 0.0 } else { w }
}

/// A phase term: finite and at most [`MAX_PHASE`] in magnitude.
pub(crate) fn check_phase(name: &'static str, value: f64) -> Result<(), SnakeError> {
    if !value.is_finite() {
        return Err(SnakeError::InvalidArgument {
            name,
            value,
            reason: "must be finite",
        });
    }
    if value.abs() > MAX_PHASE {
        return Err(SnakeError::InvalidArgument {
            name,
            value,
            reason: "exceeds MAX_PHASE (2 pi 1e9 rad) in magnitude, where f64 rounds a phase away",
        });
    }
    Ok(())
}

/// A phase increment: a phase term that is 0 or at least [`MIN_PHASE_STEP`] in magnitude.
pub(crate) fn check_phase_step(name: &'static str, value: f64) -> Result<(), SnakeError> {
    check_phase(name, value)?;
    if value != 0.0 && value.abs() < MIN_PHASE_STEP {
        return Err(SnakeError::InvalidArgument {
            name,
            value,
            reason: "is below MIN_PHASE_STEP (2 pi 1e-9 rad) in magnitude and not 0: added to a phase below 2 pi it is lost to rounding",
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_handles_tiny_negative() {
        assert_eq!(wrap_angle(-1e-18), Ok(0.0));
        assert_eq!(wrap(-1e-18), 0.0);
        assert!((wrap(-0.5) - (TAU - 0.5)).abs() < 1e-15);
        assert!((wrap(7.0) - (7.0 - TAU)).abs() < 1e-15);
    }

    #[test]
    fn all_joint_targets_match_the_direct_formula() {
        let (xi1, xi2, xi3) = (0.5, TAU / 9.0, 2.8);
        let mut targets = [0.0_f32; 9];
        for k in 0..50 {
            let lambda = k as f64 * 0.13;
            joint_targets(lambda, xi1, xi2, xi3, &mut targets);
            for (j, &t) in targets.iter().enumerate() {
                let direct = joint_target(lambda, 9 - j, xi1, xi2, xi3).unwrap() as f32;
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
        let mut c = Cpg::new(0.0).unwrap();
        c.advance(1.0).unwrap();
        c.advance(1.0).unwrap();
        assert!((c.lambda() - 2.0).abs() < 1e-15);
        // 1000 steps of 2 pi / 1000 is one cycle: back to (almost) zero.
        let mut c = Cpg::new(0.0).unwrap();
        for _ in 0..1000 {
            c.advance(TAU / 1000.0).unwrap();
        }
        let l = c.lambda();
        assert!(l < 1e-9 || TAU - l < 1e-9, "lambda after a cycle: {l}");
    }
}
