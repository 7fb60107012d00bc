//! A fast `atan2` for the joint angles the servos read every physics step.

/// `atan2(y, x)` to within 3e-8 rad: Abramowitz and Stegun 4.4.49 (a degree-17 odd
/// polynomial on [-1, 1], error below 2e-8) after reduction to that range. It is exact enough
/// for `f32` angles and several times cheaper than the C library's `atan2f`, which was the
/// largest item of the simulator's own cost per step.
pub(crate) fn atan2(y: f64, x: f64) -> f64 {
    use std::f64::consts::{FRAC_PI_2, PI};
    const A: [f64; 8] = [
        -0.333_331_452_8,
        0.199_935_508_5,
        -0.142_088_994_4,
        0.106_562_639_3,
        -0.075_289_640_0,
        0.042_909_613_8,
        -0.016_165_736_7,
        0.002_866_225_7,
    ];
    if x == 0.0 && y == 0.0 {
        return 0.0;
    }
    let atan_unit = |t: f64| {
        let t2 = t * t;
        let mut p = A[7];
        for k in (0..7).rev() {
            p = p * t2 + A[k];
        }
        t * (1.0 + p * t2)
    };
    if x.abs() >= y.abs() {
        let a = atan_unit(y / x);
        if x > 0.0 {
            a
        } else if y >= 0.0 {
            a + PI
        } else {
            a - PI
        }
    } else {
        let a = atan_unit(x / y);
        if y > 0.0 {
            FRAC_PI_2 - a
        } else {
            -FRAC_PI_2 - a
        }
    }
}

#[cfg(test)]
mod tests {
    use super::atan2;

    #[test]
    fn fast_atan2_matches_the_library_everywhere() {
        let mut worst: f64 = 0.0;
        for i in 0..3600 {
            let angle = -std::f64::consts::PI + i as f64 * std::f64::consts::TAU / 3600.0 + 1e-4;
            for r in [1e-6, 0.5, 1.0, 3.0] {
                let (y, x) = (r * angle.sin(), r * angle.cos());
                worst = worst.max((atan2(y, x) - y.atan2(x)).abs());
            }
        }
        assert!(worst < 3e-8, "worst error {worst}");
        assert_eq!(atan2(0.0, 0.0), 0.0);
        assert!((atan2(0.0, -1.0) - std::f64::consts::PI).abs() < 1e-15);
        assert!((atan2(1.0, 0.0) - std::f64::consts::FRAC_PI_2).abs() < 1e-15);
    }
}
