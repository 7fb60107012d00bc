//! The normalised Gaussian bases over the sensor reading (d, nu): the eight of section 4.1
//! and the 32 leaves of Table 3.
//!
//! The angle nu lies in [0, 2 pi). The Gaussian distance in nu is *not* wrapped around the
//! circle: the eight centres of section 4.1 include both 0 and 2 pi, which would coincide if it
//! were, making psi_1 = psi_5 and psi_3 = psi_7 identically and the parameters theta_1, theta_3
//! of eq. 30 meaningless. Unwrapped, psi_i - psi_{i+4} is positive for a wall ahead-left (nu
//! near 0) and negative for a wall ahead-right (nu near 2 pi), the left/right antisymmetry
//! that eq. 30 builds in. The 32 leaves are treated the same way.

use std::f64::consts::PI;

use crate::PolicyError;
use crate::cpg::CpgObservation;

/// The number of Gaussians of section 4.1.
pub const EIGHT: usize = 8;
/// The number of leaf Gaussians of Table 3 (2^N with N = 5).
pub const LEAVES: usize = 32;

/// Centres mu_d of the eight Gaussians of section 4.1 (metres).
pub const EIGHT_MU_D: [f64; EIGHT] = [0.0, 1.0, 0.0, 1.0, 0.0, 1.0, 0.0, 1.0];
/// Centres mu_nu of the eight Gaussians of section 4.1 (radians).
pub const EIGHT_MU_NU: [f64; EIGHT] = [
    0.0,
    0.0,
    2.0 * PI / 3.0,
    2.0 * PI / 3.0,
    2.0 * PI,
    2.0 * PI,
    4.0 * PI / 3.0,
    4.0 * PI / 3.0,
];
/// sigma_d of the eight Gaussians (section 4.1).
pub const EIGHT_SIGMA_D: f64 = 0.3;
/// sigma_nu of the eight Gaussians (section 4.1).
pub const EIGHT_SIGMA_NU: f64 = 2.0 * PI / 3.0;

/// Table 3 as printed: `TABLE_3[row][column]` is the 1-based leaf index whose centre is
/// mu_nu = (2 row + 1) pi / 8 and mu_d = (2 column + 1) / 8.
pub const TABLE_3: [[usize; 4]; 8] = [
    [1, 3, 9, 11],
    [2, 4, 10, 12],
    [5, 7, 13, 15],
    [6, 8, 14, 16],
    [17, 19, 25, 27],
    [18, 20, 26, 28],
    [21, 23, 29, 31],
    [22, 24, 30, 32],
];
/// sigma_d of the leaf Gaussians (Table 3, section 4.3).
pub const LEAF_SIGMA_D: f64 = 0.25;
/// sigma_nu of the leaf Gaussians (section 4.3).
pub const LEAF_SIGMA_NU: f64 = PI / 4.0;

/// The centres (mu_d, mu_nu) of the 32 leaves, in the paper's leaf order (entry i - 1 is
/// Psi^5_i), read off [`TABLE_3`].
pub fn leaf_centres() -> [(f64, f64); LEAVES] {
    let mut centres = [(0.0, 0.0); LEAVES];
    for (row, leaves) in TABLE_3.iter().enumerate() {
        for (column, &leaf) in leaves.iter().enumerate() {
            centres[leaf - 1] = (
                (2 * column + 1) as f64 / 8.0,
                (2 * row + 1) as f64 * PI / 8.0,
            );
        }
    }
    centres
}

/// The eight normalised Gaussians psi_i(d, nu) = Upsilon_i / sum_j Upsilon_j of section 4.1,
/// written into `out` (psi_1 first).
///
/// Errors: [`PolicyError::InvalidObservation`] for a d or nu that is not finite or an nu
/// beyond [`MAX_ANGLE`](crate::cpg::MAX_ANGLE) (as [`CpgObservation::validate`] refuses them); otherwise `out` is a
/// distribution: finite, non-negative, summing to one.
pub fn eight_basis(d: f64, nu: f64, out: &mut [f64; EIGHT]) -> Result<(), PolicyError> {
    check_reading(d, nu)?;
    write_eight_basis(d, nu, out);
    Ok(())
}

/// [`eight_basis`] for a reading the caller has checked (the policies' encodings, called
/// after `Policy::check_observation`).
pub(crate) fn write_eight_basis(d: f64, nu: f64, out: &mut [f64; EIGHT]) {
    normalised_gaussians(
        d,
        nu,
        &EIGHT_MU_D,
        &EIGHT_MU_NU,
        EIGHT_SIGMA_D,
        EIGHT_SIGMA_NU,
        out,
    );
}

/// The 32 normalised leaf Gaussians Psi^5_i(d, nu) of Table 3 (section 4.3), in the paper's
/// leaf order, written into `out`. Errors as [`eight_basis`].
pub fn leaf_basis(d: f64, nu: f64, out: &mut [f64; LEAVES]) -> Result<(), PolicyError> {
    check_reading(d, nu)?;
    write_leaf_basis(d, nu, out);
    Ok(())
}

/// [`leaf_basis`] for a reading the caller has checked.
pub(crate) fn write_leaf_basis(d: f64, nu: f64, out: &mut [f64; LEAVES]) {
    let centres = leaf_centres();
    let mut mu_d = [0.0; LEAVES];
    let mut mu_nu = [0.0; LEAVES];
    for (i, &(cd, cn)) in centres.iter().enumerate() {
        mu_d[i] = cd;
        mu_nu[i] = cn;
    }
    normalised_gaussians(d, nu, &mu_d, &mu_nu, LEAF_SIGMA_D, LEAF_SIGMA_NU, out);
}

/// |d| beyond which the basis no longer changes (m).
const D_CLAMP: f64 = 1e3;

/// Reduces an angle to [0, 2 pi), the sensor's range.
///
/// Errors: [`PolicyError::InvalidObservation`] for an angle that is not finite (whose
/// remainder is NaN) or beyond [`MAX_ANGLE`](crate::cpg::MAX_ANGLE) (whose remainder against f64's 2 pi is off by
/// more than 2.4e-7 rad).
pub fn wrap_angle(nu: f64) -> Result<f64, PolicyError> {
    check_reading(0.0, nu)?;
    Ok(wrap(nu))
}

/// [`wrap_angle`] for an angle the caller has checked.
fn wrap(nu: f64) -> f64 {
    let wrapped = nu.rem_euclid(2.0 * PI);
    // rem_euclid can round up to exactly 2 pi for tiny negative inputs.
    if wrapped >= 2.0 * PI { 0.0 } else { wrapped }
}

/// The checks of [`CpgObservation::validate`] for d and nu.
fn check_reading(d: f64, nu: f64) -> Result<(), PolicyError> {
    CpgObservation { lambda: 0.0, d, nu }.validate()
}

/// Upsilon_i = exp(-(d - mu_d,i)^2 / 2 sigma_d^2 - (nu - mu_nu,i)^2 / 2 sigma_nu^2), normalised
/// to sum to one. The exponents are shifted by their maximum first, so a reading far from
/// every centre still gives a proper distribution instead of 0 / 0.
fn normalised_gaussians(
    d: f64,
    nu: f64,
    mu_d: &[f64],
    mu_nu: &[f64],
    sigma_d: f64,
    sigma_nu: f64,
    out: &mut [f64],
) {
    let nu = wrap(nu);
    // Beyond a kilometre from every centre the basis is one-hot on the nearest centre in d
    // already; clamping keeps (d - mu)^2 finite, so that a huge d (1e300) gives that one-hot
    // distribution instead of -inf - (-inf) = NaN.
    let d = d.clamp(-D_CLAMP, D_CLAMP);
    let (inv_d, inv_nu) = (0.5 / (sigma_d * sigma_d), 0.5 / (sigma_nu * sigma_nu));
    let mut max_exponent = f64::NEG_INFINITY;
    for i in 0..out.len() {
        let exponent = -(d - mu_d[i]).powi(2) * inv_d - (nu - mu_nu[i]).powi(2) * inv_nu;
        out[i] = exponent;
        max_exponent = max_exponent.max(exponent);
    }
    let mut sum = 0.0;
    for value in out.iter_mut() {
        *value = (*value - max_exponent).exp();
        sum += *value;
    }
    for value in out.iter_mut() {
        *value /= sum;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use super::{write_eight_basis as eight_basis, write_leaf_basis as leaf_basis};

    #[test]
    fn leaf_order_follows_the_bit_pattern_of_the_tree() {
        // Independent reading of Table 3: writing i - 1 in binary as b4 b3 b2 b1 b0, the first
        // layer splits on nu (b4: wall left or right), the second on d (b3), then nu (b2),
        // d (b1), nu (b0). Psi^2_1 = leaves 1-8 is the upper-left block, as section 4.3 says.
        let centres = leaf_centres();
        for i in 0..LEAVES {
            let bit = |k: usize| (i >> k) & 1;
            let row = 4 * bit(4) + 2 * bit(2) + bit(0);
            let column = 2 * bit(3) + bit(1);
            assert_eq!(
                centres[i].0,
                (2 * column + 1) as f64 / 8.0,
                "leaf {}",
                i + 1
            );
            assert_eq!(
                centres[i].1,
                (2 * row + 1) as f64 * PI / 8.0,
                "leaf {}",
                i + 1
            );
        }
        // A few cells read straight from the printed table.
        assert_eq!(centres[13], (5.0 / 8.0, 7.0 * PI / 8.0)); // Psi_14
        assert_eq!(centres[18], (3.0 / 8.0, 9.0 * PI / 8.0)); // Psi_19
        assert_eq!(centres[31], (7.0 / 8.0, 15.0 * PI / 8.0)); // Psi_32
    }

    #[test]
    fn bases_are_normalised_and_unwrapped() {
        let mut eight = [0.0; EIGHT];
        let mut leaves = [0.0; LEAVES];
        for &(d, nu) in &[(0.0, 0.0), (0.5, 3.0), (1.1, 6.2), (40.0, 1.0)] {
            eight_basis(d, nu, &mut eight);
            leaf_basis(d, nu, &mut leaves);
            assert!((eight.iter().sum::<f64>() - 1.0).abs() < 1e-12);
            assert!((leaves.iter().sum::<f64>() - 1.0).abs() < 1e-12);
            assert!(
                eight
                    .iter()
                    .chain(leaves.iter())
                    .all(|v| v.is_finite() && *v >= 0.0)
            );
        }
        // Wall ahead-left (nu slightly above 0) and ahead-right (slightly below 2 pi) are told
        // apart: psi_1 dominates psi_5 in the first, the reverse in the second.
        eight_basis(0.0, 0.1, &mut eight);
        assert!(eight[0] > 10.0 * eight[4]);
        eight_basis(0.0, 2.0 * PI - 0.1, &mut eight);
        assert!(eight[4] > 10.0 * eight[0]);
        // A hand value: at (d, nu) = (0, 0) the unnormalised Upsilon are
        // exp(-(mu_d^2)/0.18 - mu_nu^2 / (2 (2pi/3)^2)).
        eight_basis(0.0, 0.0, &mut eight);
        let s2 = 2.0 * (2.0 * PI / 3.0_f64).powi(2);
        let raw: Vec<f64> = (0..EIGHT)
            .map(|i| (-(EIGHT_MU_D[i].powi(2)) / 0.18 - EIGHT_MU_NU[i].powi(2) / s2).exp())
            .collect();
        let total: f64 = raw.iter().sum();
        for i in 0..EIGHT {
            assert!((eight[i] - raw[i] / total).abs() < 1e-14);
        }
    }
}
