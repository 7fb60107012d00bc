//! The Euclidean length of eta for the step rules and the records, over the whole range of f64.

/// |x|, also where the sum of squares overflows f64 or underflows into its subnormals (|x|
/// beyond about 1e154 or below about 1e-154), which the plain sum would turn into infinity or
/// zero. Elsewhere it is the plain sqrt(sum_k x_k^2), to the bit. (Infinite only where |x|
/// itself exceeds f64; see [`norm_parts`].)
pub(crate) fn euclidean_norm(x: &[f64]) -> f64 {
    let (scale, unit) = norm_parts(x);
    scale * unit
}

/// |x| as scale x unit, so that a length or a factor computed from it can avoid the overflow
/// of |x| itself: (1, the plain sqrt(sum_k x_k^2)) where the sum of squares is a normal
/// number (or NaN), and otherwise (max_k |x_k|, |x / max_k |x_k||), whose squares lie in
/// [0, 1] with the largest 1, so that their sum neither overflows nor underflows.
pub(crate) fn norm_parts(x: &[f64]) -> (f64, f64) {
    let squares: f64 = x.iter().map(|v| v * v).sum();
    if squares.is_normal() || squares.is_nan() {
        return (1.0, squares.sqrt());
    }
    let scale = x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    if scale == 0.0 || scale == f64::INFINITY {
        return (1.0, squares.sqrt());
    }
    let unit = x
        .iter()
        .map(|v| (v / scale) * (v / scale))
        .sum::<f64>()
        .sqrt();
    (scale, unit)
}

/// The cosine of the angle between `a` and `b` (equal lengths), computed on the vectors
/// scaled by their largest entries so that it neither overflows nor underflows; clamped to
/// [-1, 1] against rounding. `None` where either is zero or not finite.
pub(crate) fn cosine(a: &[f64], b: &[f64]) -> Option<f64> {
    debug_assert_eq!(a.len(), b.len());
    let unit = |x: &[f64]| -> Option<Vec<f64>> {
        let scale = x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        (scale > 0.0 && scale.is_finite()).then(|| x.iter().map(|v| v / scale).collect())
    };
    let (a, b) = (unit(a)?, unit(b)?);
    let dot: f64 = a.iter().zip(&b).map(|(x, y)| x * y).sum();
    let na = a.iter().map(|v| v * v).sum::<f64>().sqrt();
    let nb = b.iter().map(|v| v * v).sum::<f64>().sqrt();
    Some((dot / (na * nb)).clamp(-1.0, 1.0))
}

#[cfg(test)]
mod cosine_tests {
    use super::cosine;

    #[test]
    fn the_cosine_is_scale_free_and_refuses_zero() {
        assert_eq!(cosine(&[1.0, 0.0], &[0.0, 3.0]), Some(0.0));
        // Scale-free: no overflow or underflow where the plain products would.
        assert!((cosine(&[2.0, 2.0], &[1e-200, 1e-200]).unwrap() - 1.0).abs() < 1e-15);
        assert_eq!(cosine(&[1e300, 0.0], &[-1e300, 0.0]), Some(-1.0));
        // By hand: (3 + 8) / (5 sqrt 5) = 0.98386...
        let c = cosine(&[3.0, 4.0], &[1.0, 2.0]).unwrap();
        assert!((c - 11.0 / (5.0 * 5f64.sqrt())).abs() < 1e-15);
        assert_eq!(cosine(&[0.0, 0.0], &[1.0, 2.0]), None);
        assert_eq!(cosine(&[f64::NAN, 0.0], &[1.0, 2.0]), None);
    }
}
