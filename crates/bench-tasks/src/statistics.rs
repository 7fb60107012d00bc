//! The statistics of the comparisons: Wilson score intervals for success rates, a stratified
//! percentile bootstrap of the mean and of the interquartile mean, and the probability of
//! improvement P(X > Y) with its bootstrap interval (the quantities of rliable: Agarwal et
//! al. 2021, "Deep reinforcement learning at the edge of the statistical precipice"), and a
//! score-type interval of P from the ranks alone, for independent or seed-paired runs, which
//! keeps its 95 % coverage on tied run scores where the percentile bootstrap does not
//! ([`probability_of_improvement_interval`], `docs/interval.md`).
//!
//! A *stratum* is a group of runs that are exchangeable among themselves (the runs of one
//! method on one task): the bootstrap resamples runs within each stratum, with replacement,
//! keeping each stratum's size, so that a statistic pooled over several tasks keeps their
//! proportions. With one stratum it is the ordinary bootstrap.
//!
//! ```
//! use bench_tasks::statistics::{Bootstrap, interquartile_mean, wilson};
//! use rand::SeedableRng;
//!
//! let rate = wilson(8, 10)?;
//! assert!((rate.low - 0.4902).abs() < 1e-4 && (rate.high - 0.9433).abs() < 1e-4);
//! let episodes = [12.0, 30.0, 18.0, 25.0, 9.0, 40.0, 22.0];
//! let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
//! let iqm = Bootstrap::new(2000, 0.95)?.interval(&[&episodes], interquartile_mean, &mut rng)?;
//! assert!(iqm.low <= iqm.estimate && iqm.estimate <= iqm.high);
//! # Ok::<(), bench_tasks::statistics::StatisticsError>(())
//! ```

use rand::Rng;

/// The standard normal quantile of 0.975: a two-sided 95 % interval is +-Z95 standard errors.
pub const Z95: f64 = 1.959_963_984_540_054;

/// A bad input to a statistic.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum StatisticsError {
    /// A proportion with no trials.
    #[error("a success rate needs at least one trial")]
    NoTrials,
    /// More successes than trials.
    #[error("{successes} successes out of {trials} trials")]
    SuccessesExceedTrials {
        /// Successes.
        successes: usize,
        /// Trials.
        trials: usize,
    },
    /// A sample (or a stratum of one) is empty.
    #[error("stratum {stratum} of the sample is empty")]
    EmptyStratum {
        /// Which stratum (0 for a single sample).
        stratum: usize,
    },
    /// No strata at all.
    #[error("the sample has no strata")]
    NoStrata,
    /// Two samples to compare have different numbers of strata.
    #[error("X has {x} strata and Y has {y}; they must be compared stratum by stratum")]
    StrataMismatch {
        /// Strata of X.
        x: usize,
        /// Strata of Y.
        y: usize,
    },
    /// A value is NaN or infinite.
    #[error("stratum {stratum}, value {index} is {value}, not a finite number")]
    NonFinite {
        /// Stratum.
        stratum: usize,
        /// Position in the stratum.
        index: usize,
        /// The value.
        value: f64,
    },
    /// The confidence level is outside (0, 1).
    #[error("the confidence level {confidence} must lie strictly between 0 and 1")]
    InvalidConfidence {
        /// The level.
        confidence: f64,
    },
    /// The normal quantile z of a Wilson interval is not positive and finite.
    #[error("the normal quantile z = {z} must be positive, with a finite square")]
    InvalidQuantile {
        /// z.
        z: f64,
    },
    /// More bootstrap resamples than one machine draws in reasonable time.
    #[error(
        "{resamples} bootstrap resamples are too many (at most {})",
        Bootstrap::MAX_RESAMPLES
    )]
    TooManyResamples {
        /// The number asked for.
        resamples: usize,
    },
    /// Too few bootstrap resamples to read the interval's quantiles.
    #[error("{resamples} bootstrap resamples are too few (at least 100)")]
    TooFewResamples {
        /// The number asked for.
        resamples: usize,
    },
    /// One of the two samples of a comparison is empty.
    #[error("sample {sample:?} of the comparison is empty")]
    EmptySample {
        /// Which one.
        sample: Sample,
    },
    /// A value of one of the two samples of a comparison is NaN or infinite.
    #[error("sample {sample:?}, value {index} is {value}, not a finite number")]
    NonFiniteSample {
        /// Which sample.
        sample: Sample,
        /// Position in it.
        index: usize,
        /// The value.
        value: f64,
    },
    /// A verdict rule out of range: alpha in (0, 1/2) and a margin around 1/2 inside (0, 1)
    /// are needed.
    #[error(
        "the verdict rule needs alpha in (0, 1/2) and low < 1/2 < high inside (0, 1); got alpha {alpha}, margin [{low}, {high}]"
    )]
    InvalidVerdictRule {
        /// The family-wise error rate given.
        alpha: f64,
        /// The margin's low end.
        low: f64,
        /// The margin's high end.
        high: f64,
    },
    /// Paired samples of different lengths: run i of X has no partner in Y, or the reverse.
    #[error("paired samples need as many runs of X ({x}) as of Y ({y})")]
    PairedLengths {
        /// Runs of X.
        x: usize,
        /// Runs of Y.
        y: usize,
    },
}

/// One of the two samples of a comparison of X with Y.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Sample {
    /// The first, X (P is the probability that X is better).
    X,
    /// The second, Y.
    Y,
}

/// A point estimate with a confidence interval.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Interval {
    /// The statistic on the sample itself.
    pub estimate: f64,
    /// The lower end.
    pub low: f64,
    /// The upper end.
    pub high: f64,
}

/// The Wilson score 95 % interval of a success rate (Wilson 1927): the rate p = k / n and the
/// roots of |p - pi| = z sqrt(pi (1 - pi) / n) in pi. Unlike the normal approximation it
/// stays inside [0, 1] and does not collapse to a point at k = 0 or k = n.
pub fn wilson(successes: usize, trials: usize) -> Result<Interval, StatisticsError> {
    wilson_with(successes, trials, Z95)
}

/// The Wilson score interval with normal quantile `z` (1.96 for 95 %).
pub fn wilson_with(successes: usize, trials: usize, z: f64) -> Result<Interval, StatisticsError> {
    if trials == 0 {
        return Err(StatisticsError::NoTrials);
    }
    if successes > trials {
        return Err(StatisticsError::SuccessesExceedTrials { successes, trials });
    }
    // z^2 enters the interval: a z whose square overflows gives NaN bounds.
    if !(z.is_finite() && z > 0.0 && (z * z).is_finite()) {
        return Err(StatisticsError::InvalidQuantile { z });
    }
    let n = trials as f64;
    let p = successes as f64 / n;
    let z2 = z * z;
    let denominator = 1.0 + z2 / n;
    let centre = (p + z2 / (2.0 * n)) / denominator;
    let half = z * (p * (1.0 - p) / n + z2 / (4.0 * n * n)).sqrt() / denominator;
    Ok(Interval {
        estimate: p,
        low: (centre - half).max(0.0),
        high: (centre + half).min(1.0),
    })
}

/// The arithmetic mean (NaN for an empty slice). The sum in order, divided by n; where that
/// sum overflows although every value is finite, the mean of the values divided by n, so
/// that the mean of finite values is finite.
pub fn mean(values: &[f64]) -> f64 {
    let n = values.len() as f64;
    let sum = values.iter().sum::<f64>();
    if sum.is_finite() || !values.iter().all(|v| v.is_finite()) {
        return sum / n;
    }
    values.iter().map(|v| v / n).sum()
}

/// The interquartile mean: the mean of the values left after dropping floor(n / 4) of the
/// smallest and as many of the largest (rliable's IQM, scipy's `trim_mean(x, 0.25)`).
/// Robust to a few outlying runs, and less noisy than the median. NaN for an empty slice.
pub fn interquartile_mean(values: &[f64]) -> f64 {
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    let cut = sorted.len() / 4;
    mean(&sorted[cut..sorted.len() - cut])
}

/// The probability of improvement P(X > Y) + P(X = Y) / 2 of a random run of X over a random
/// run of Y (the Mann-Whitney U statistic over n m), averaged over the strata: stratum k of
/// `x` is compared with stratum k of `y` only. "Better" is "larger"; for a quantity where
/// smaller is better (episodes to the first pass) pass the negated values.
pub fn probability_of_improvement(x: &[&[f64]], y: &[&[f64]]) -> Result<f64, StatisticsError> {
    check_pair(x, y)?;
    Ok(improvement(x, y))
}

/// How the runs of the two samples of a comparison are related.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Pairing {
    /// Independent samples, of any sizes.
    Independent,
    /// Run i of X and run i of Y share their seed (theta_0 and the start states): equal
    /// sizes, and the two runs of a pair may be correlated.
    Paired,
}

/// The interval of P(X better than Y) = P(X > Y) + P(X = Y) / 2 (a random run of X against
/// an independent random run of Y; [`probability_of_improvement`] with one stratum) at level
/// `confidence`, from the ranks alone, without resampling. `docs/interval.md` has the method,
/// its sources and its measured coverage.
///
/// It is a score-type interval: the values phi of P for which the continuity-corrected
/// estimate lies within z standard errors *evaluated at phi* (as the Wilson interval does
/// for a proportion), so that it stays inside [0, 1] and keeps a width where every run of X
/// beats every run of Y (estimate 1) or loses to it (estimate 0). The standard error at phi
/// is the larger of two:
///
/// - the variance of Fay and Malinovsky (2018, Statistics in Medicine 37:3991, the
///   asymptotic interval of R's `asht::wmwTest`): Newcombe's (2006) Method 5, the
///   Hanley-McNeil (1982) variance at phi with both sample sizes replaced by their mean,
///   times the tie factor of the mid-ranks. At phi = 1/2 it is the variance of the
///   Wilcoxon-Mann-Whitney test with ties, so the interval excludes 1/2 where that test
///   (with continuity correction) rejects. It comes from a model (Lehmann alternatives) and
///   can be too small where the samples are far from it;
/// - the nonparametric variance of the U statistic, DeLong et al.'s (1988) structural
///   components with mid-ranks; with [`Pairing::Paired`] summed over each seed pair (the
///   one-pair-per-cluster case of Obuchowski 1997), so that a correlation between the two
///   runs of a seed enters. It is carried to phi as an effective sample size
///   n_eff = P(1 - P) / variance at the estimate (Mee 1990), variance phi (1 - phi) / n_eff;
///   absent where the estimate is 0 or 1 or a sample has a single run.
///
/// Neither alone covers 95 % on the tied, discrete scores of the experiments (0.932 and
/// 0.602 in their worst cells of docs/interval.md); the larger of the two does (0.952 or more
/// in every cell). Ties count one half (mid-ranks). If all the values are equal the interval
/// is [0, 1]. With [`Pairing::Paired`] the estimate still compares every run of X with every
/// run of Y (the same number as [`probability_of_improvement`]).
///
/// ```
/// use bench_tasks::statistics::{Pairing, probability_of_improvement_interval};
///
/// // Every run of X beats every run of Y: the estimate is 1, the interval is not a point.
/// let x = [20.0, 35.0, 41.0, 50.0, 52.0];
/// let y = [0.0, 0.0, 3.0, 12.0, 18.0];
/// let p = probability_of_improvement_interval(&x, &y, Pairing::Paired, 0.95)?;
/// assert_eq!((p.estimate, p.high), (1.0, 1.0));
/// assert!(p.low > 0.5 && p.low < 0.9);
/// # Ok::<(), bench_tasks::statistics::StatisticsError>(())
/// ```
pub fn probability_of_improvement_interval(
    x: &[f64],
    y: &[f64],
    pairing: Pairing,
    confidence: f64,
) -> Result<Interval, StatisticsError> {
    check_comparison(x, y, pairing)?;
    if !(confidence > 0.0 && confidence < 1.0) {
        return Err(StatisticsError::InvalidConfidence { confidence });
    }
    let estimate = improvement(&[x], &[y]);
    // From the tail, which keeps its digits for a level near 1 (z = 8.2 for the largest).
    let z = -normal_quantile(0.5 * (1.0 - confidence));
    let ties = tie_factor(x, y);
    // All values equal: the samples say nothing about the order.
    if ties <= 0.0 {
        return Ok(Interval {
            estimate,
            low: 0.0,
            high: 1.0,
        });
    }
    let (n_x, n_y) = (x.len() as f64, y.len() as f64);
    // The nonparametric variance over P (1 - P): 1 / n_eff.
    let per_unit = match rank_variance(x, y, estimate, pairing) {
        Some(variance) if estimate > 0.0 && estimate < 1.0 => {
            variance / (estimate * (1.0 - estimate))
        }
        _ => 0.0,
    };
    let variance = |phi: f64| laph_variance(phi, n_x, n_y, ties).max(per_unit * phi * (1.0 - phi));
    Ok(score_interval(estimate, 0.5 / (n_x * n_y), z, variance))
}

/// Checks the two samples of a comparison: non-empty, finite, and of one length if paired.
fn check_comparison(x: &[f64], y: &[f64], pairing: Pairing) -> Result<(), StatisticsError> {
    for (sample, values) in [(Sample::X, x), (Sample::Y, y)] {
        if values.is_empty() {
            return Err(StatisticsError::EmptySample { sample });
        }
        if let Some(index) = values.iter().position(|v| !v.is_finite()) {
            return Err(StatisticsError::NonFiniteSample {
                sample,
                index,
                value: values[index],
            });
        }
    }
    if pairing == Pairing::Paired && x.len() != y.len() {
        return Err(StatisticsError::PairedLengths {
            x: x.len(),
            y: y.len(),
        });
    }
    Ok(())
}

/// The tie factor 1 - sum(t^3 - t) / (N^3 - N) of the pooled sample of N values, over its
/// groups of t equal values: the variance of the Wilcoxon-Mann-Whitney statistic with these
/// ties (mid-ranks) over its variance without ties, under the null. 0 when all are equal.
fn tie_factor(x: &[f64], y: &[f64]) -> f64 {
    let mut pooled: Vec<f64> = x.iter().chain(y).copied().collect();
    pooled.sort_by(f64::total_cmp);
    let n = pooled.len() as f64;
    let ties: f64 = pooled
        .chunk_by(|a, b| a == b)
        .map(|group| {
            let t = group.len() as f64;
            t * t * t - t
        })
        .sum();
    1.0 - ties / (n * n * n - n)
}

/// The variance of U / (n_x n_y) at P = phi in the "LAPH" form of Fay and Malinovsky (2018,
/// the `VLAPH` of `asht`), Newcombe's (2006) Method 5 times the tie factor:
/// tf phi (1 - phi) / (n_x n_y) [1 + (n_x + n_y - 2) / 2 ((1 - phi) / (2 - phi) + phi / (1 + phi))],
/// the Hanley-McNeil (1982) variance with its exponential-model Q1 = phi / (2 - phi) and
/// Q2 = 2 phi^2 / (1 + phi), and both n_x - 1 and n_y - 1 replaced by their mean.
fn laph_variance(phi: f64, n_x: f64, n_y: f64, tie_factor: f64) -> f64 {
    let n_star = (n_x + n_y - 2.0) / 2.0;
    tie_factor * phi * (1.0 - phi) / (n_x * n_y)
        * (1.0 + n_star * ((1.0 - phi) / (2.0 - phi) + phi / (1.0 + phi)))
}

/// The nonparametric variance of U / (n_x n_y) from DeLong et al.'s (1988) structural
/// components with mid-ranks, V10_i (the share of Y that x_i beats) and V01_j (the share of
/// X that beats y_j), both of mean `estimate`: s10 / n_x + s01 / n_y for independent
/// samples, and for paired ones the sample variance of V10_i + V01_i over the n pairs, over
/// n (the first-order term of U when x_i and y_i may be dependent; Obuchowski 1997 with one
/// run of each method per cluster). None where a sample variance needs a second run.
fn rank_variance(x: &[f64], y: &[f64], estimate: f64, pairing: Pairing) -> Option<f64> {
    let share = |value: f64, sorted: &[f64]| {
        let below = sorted.partition_point(|b| *b < value);
        let not_above = sorted.partition_point(|b| *b <= value);
        (below as f64 + 0.5 * (not_above - below) as f64) / sorted.len() as f64
    };
    let mut sorted_x = x.to_vec();
    sorted_x.sort_by(f64::total_cmp);
    let mut sorted_y = y.to_vec();
    sorted_y.sort_by(f64::total_cmp);
    let v10: Vec<f64> = x.iter().map(|&a| share(a, &sorted_y)).collect();
    let v01: Vec<f64> = y.iter().map(|&b| 1.0 - share(b, &sorted_x)).collect();
    // The sample variance of values of mean `centre`, over their number.
    let spread = |values: &[f64], centre: f64| {
        let n = values.len() as f64;
        values
            .iter()
            .map(|v| (v - centre) * (v - centre))
            .sum::<f64>()
            / (n - 1.0)
            / n
    };
    match pairing {
        Pairing::Independent if x.len() >= 2 && y.len() >= 2 => {
            Some(spread(&v10, estimate) + spread(&v01, estimate))
        }
        Pairing::Paired if x.len() >= 2 => {
            let sums: Vec<f64> = v10.iter().zip(&v01).map(|(a, b)| a + b).collect();
            Some(spread(&sums, 2.0 * estimate))
        }
        _ => None,
    }
}

/// The root in (below, above) of a function whose sign at `below` differs from its sign at
/// `above`, by bisection to an interval of 1e-16 or less (a subinterval of [0, 1]: at most
/// 54 halvings).
fn bisect(mut below: f64, mut above: f64, f: impl Fn(f64) -> f64) -> f64 {
    let positive_below = f(below) > 0.0;
    while above - below > 1e-16 {
        let middle = 0.5 * (below + above);
        if middle <= below || middle >= above {
            break;
        }
        if (f(middle) > 0.0) == positive_below {
            below = middle;
        } else {
            above = middle;
        }
    }
    0.5 * (below + above)
}

/// The score interval of an estimate with continuity correction `correction` and variance
/// `variance(phi)`: from the phi where (estimate - correction - phi) / sd(phi) = z up to the
/// phi where (estimate + correction - phi) / sd(phi) = -z. Both ratios fall as phi rises
/// (for a variance of the form c phi (1 - phi) and for the LAPH variance, so for their
/// maximum), from +infinity at 0 to -infinity at 1; an end whose corrected estimate is
/// already at or past 0 (or 1) is 0 (or 1).
fn score_interval(
    estimate: f64,
    correction: f64,
    z: f64,
    variance: impl Fn(f64) -> f64,
) -> Interval {
    let lower = estimate - correction;
    let low = if lower <= 0.0 {
        0.0
    } else {
        bisect(0.0, lower, |phi| {
            if phi <= 0.0 {
                f64::INFINITY
            } else {
                (lower - phi) / variance(phi).sqrt() - z
            }
        })
    };
    let upper = estimate + correction;
    let high = if upper >= 1.0 {
        1.0
    } else {
        bisect(upper, 1.0, |phi| {
            if phi >= 1.0 {
                f64::NEG_INFINITY
            } else {
                (upper - phi) / variance(phi).sqrt() + z
            }
        })
    };
    Interval {
        estimate,
        low,
        high,
    }
}

/// The standard normal quantile function, by Wichura's (1988) algorithm AS 241 (PPND16,
/// relative error about 1e-16; R's `qnorm`). `p` in (0, 1). The coefficients are written as
/// Wichura printed them (20 significant digits), so that they can be checked against the paper.
#[allow(clippy::excessive_precision)]
fn normal_quantile(p: f64) -> f64 {
    fn ratio(numerator: &[f64; 8], denominator: &[f64; 8], r: f64) -> f64 {
        let horner = |c: &[f64; 8]| c.iter().rev().fold(0.0, |acc, &c| acc * r + c);
        horner(numerator) / horner(denominator)
    }
    const A: [f64; 8] = [
        3.387_132_872_796_366_608,
        1.331_416_678_917_843_774_5e2,
        1.971_590_950_306_551_442_7e3,
        1.373_169_376_550_946_112_5e4,
        4.592_195_393_154_987_145_7e4,
        6.726_577_092_700_870_085_3e4,
        3.343_057_558_358_812_810_5e4,
        2.509_080_928_730_122_672_7e3,
    ];
    const B: [f64; 8] = [
        1.0,
        4.231_333_070_160_091_125_2e1,
        6.871_870_074_920_579_083e2,
        5.394_196_021_424_751_107_7e3,
        2.121_379_430_158_659_586_7e4,
        3.930_789_580_009_271_061e4,
        2.872_908_573_572_194_267_4e4,
        5.226_495_278_852_854_561e3,
    ];
    const C: [f64; 8] = [
        1.423_437_110_749_683_577_34,
        4.630_337_846_156_545_295_9,
        5.769_497_221_460_691_405_5,
        3.647_848_324_763_204_605_04,
        1.270_458_252_452_368_382_58,
        2.417_807_251_774_506_117_7e-1,
        2.272_384_498_926_918_458_33e-2,
        7.745_450_142_783_414_076_4e-4,
    ];
    const D: [f64; 8] = [
        1.0,
        2.053_191_626_637_758_821_87,
        1.676_384_830_183_803_849_4,
        6.897_673_349_851_000_045_5e-1,
        1.481_039_764_274_800_745_9e-1,
        1.519_866_656_361_645_719_66e-2,
        5.475_938_084_995_344_946e-4,
        1.050_750_071_644_416_843_24e-9,
    ];
    const E: [f64; 8] = [
        6.657_904_643_501_103_777_2,
        5.463_784_911_164_114_369_9,
        1.784_826_539_917_291_335_8,
        2.965_605_718_285_048_912_3e-1,
        2.653_218_952_657_612_309_3e-2,
        1.242_660_947_388_078_438_6e-3,
        2.711_555_568_743_487_578_15e-5,
        2.010_334_399_292_288_132_65e-7,
    ];
    const F: [f64; 8] = [
        1.0,
        5.998_322_065_558_879_376_9e-1,
        1.369_298_809_227_358_053_1e-1,
        1.487_536_129_085_061_485_25e-2,
        7.868_691_311_456_132_591e-4,
        1.846_318_317_510_054_681_8e-5,
        1.421_511_758_316_445_888_7e-7,
        2.044_263_103_389_939_785_64e-15,
    ];
    let q = p - 0.5;
    if q.abs() <= 0.425 {
        return q * ratio(&A, &B, 0.180_625 - q * q);
    }
    let r = (-(if q < 0.0 { p } else { 1.0 - p }).ln()).sqrt();
    let value = if r <= 5.0 {
        ratio(&C, &D, r - 1.6)
    } else {
        ratio(&E, &F, r - 5.0)
    };
    if q < 0.0 { -value } else { value }
}

/// A percentile bootstrap: `resamples` resamples, two-sided interval at level `confidence`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bootstrap {
    resamples: usize,
    confidence: f64,
}

impl Bootstrap {
    /// The most resamples: twenty times rliable's largest (50,000); each resample of a
    /// ten-run comparison costs about a microsecond, so this bounds one interval to seconds.
    pub const MAX_RESAMPLES: usize = 1_000_000;

    /// From 100 to [`Bootstrap::MAX_RESAMPLES`] resamples (rliable uses 2000 to 50,000) and
    /// a level in (0, 1).
    pub fn new(resamples: usize, confidence: f64) -> Result<Self, StatisticsError> {
        if resamples < 100 {
            return Err(StatisticsError::TooFewResamples { resamples });
        }
        if resamples > Self::MAX_RESAMPLES {
            return Err(StatisticsError::TooManyResamples { resamples });
        }
        if !(confidence > 0.0 && confidence < 1.0) {
            return Err(StatisticsError::InvalidConfidence { confidence });
        }
        Ok(Self {
            resamples,
            confidence,
        })
    }

    /// The number of resamples.
    pub fn resamples(&self) -> usize {
        self.resamples
    }

    /// The confidence level.
    pub fn confidence(&self) -> f64 {
        self.confidence
    }

    /// The stratified percentile bootstrap interval of `statistic` (for example [`mean`] or
    /// [`interquartile_mean`]) applied to the pooled strata: each resample draws n_k runs
    /// with replacement from every stratum k and pools them.
    pub fn interval<R: Rng + ?Sized>(
        &self,
        strata: &[&[f64]],
        statistic: impl Fn(&[f64]) -> f64,
        rng: &mut R,
    ) -> Result<Interval, StatisticsError> {
        check_strata(strata)?;
        let pooled: Vec<f64> = strata.iter().flat_map(|s| s.iter().copied()).collect();
        let estimate = statistic(&pooled);
        let mut resample = vec![0.0; pooled.len()];
        let mut values = Vec::with_capacity(self.resamples);
        for _ in 0..self.resamples {
            draw_stratified(strata, rng, &mut resample);
            values.push(statistic(&resample));
        }
        Ok(self.percentiles(estimate, values))
    }

    /// P(X > Y) ([`probability_of_improvement`]) with its stratified bootstrap interval: each
    /// resample draws the runs of X and of Y independently within every stratum.
    pub fn probability_of_improvement<R: Rng + ?Sized>(
        &self,
        x: &[&[f64]],
        y: &[&[f64]],
        rng: &mut R,
    ) -> Result<Interval, StatisticsError> {
        check_pair(x, y)?;
        let estimate = improvement(x, y);
        let mut xs: Vec<Vec<f64>> = x.iter().map(|s| s.to_vec()).collect();
        let mut ys: Vec<Vec<f64>> = y.iter().map(|s| s.to_vec()).collect();
        let mut values = Vec::with_capacity(self.resamples);
        for _ in 0..self.resamples {
            for (out, stratum) in xs.iter_mut().zip(x) {
                draw_stratified(&[stratum], rng, out);
            }
            for (out, stratum) in ys.iter_mut().zip(y) {
                draw_stratified(&[stratum], rng, out);
            }
            let xr: Vec<&[f64]> = xs.iter().map(|v| &v[..]).collect();
            let yr: Vec<&[f64]> = ys.iter().map(|v| &v[..]).collect();
            values.push(improvement(&xr, &yr));
        }
        Ok(self.percentiles(estimate, values))
    }

    /// The (1 - c) / 2 and (1 + c) / 2 empirical quantiles of the resampled statistics, by
    /// linear interpolation between order statistics (numpy's default).
    fn percentiles(&self, estimate: f64, mut values: Vec<f64>) -> Interval {
        values.sort_by(f64::total_cmp);
        let tail = (1.0 - self.confidence) / 2.0;
        Interval {
            estimate,
            low: quantile(&values, tail),
            high: quantile(&values, 1.0 - tail),
        }
    }
}

/// The q-quantile of sorted values, interpolating linearly between order statistics.
fn quantile(sorted: &[f64], q: f64) -> f64 {
    let position = q * (sorted.len() - 1) as f64;
    let below = position.floor() as usize;
    let above = (below + 1).min(sorted.len() - 1);
    let fraction = position - below as f64;
    sorted[below] + fraction * (sorted[above] - sorted[below])
}

/// Writes one stratified resample of `strata` into `out` (length: the pooled size).
fn draw_stratified<R: Rng + ?Sized>(strata: &[&[f64]], rng: &mut R, out: &mut [f64]) {
    let mut offset = 0;
    for stratum in strata {
        let n = stratum.len();
        for slot in &mut out[offset..offset + n] {
            *slot = stratum[rng.random_range(0..n)];
        }
        offset += n;
    }
}

fn improvement(x: &[&[f64]], y: &[&[f64]]) -> f64 {
    let mut sorted = Vec::new();
    let per_stratum = x.iter().zip(y).map(|(xs, ys)| {
        // Sort Y once; then each x counts the y below it and the y equal to it by two binary
        // searches: O((n + m) log m) instead of n m comparisons.
        sorted.clear();
        sorted.extend_from_slice(ys);
        sorted.sort_by(f64::total_cmp);
        let score: f64 = xs
            .iter()
            .map(|a| {
                let below = sorted.partition_point(|b| b < a);
                let not_above = sorted.partition_point(|b| b <= a);
                below as f64 + 0.5 * (not_above - below) as f64
            })
            .sum();
        score / (xs.len() * ys.len()) as f64
    });
    per_stratum.sum::<f64>() / x.len() as f64
}

fn check_strata(strata: &[&[f64]]) -> Result<(), StatisticsError> {
    if strata.is_empty() {
        return Err(StatisticsError::NoStrata);
    }
    for (stratum, values) in strata.iter().enumerate() {
        if values.is_empty() {
            return Err(StatisticsError::EmptyStratum { stratum });
        }
        if let Some(index) = values.iter().position(|v| !v.is_finite()) {
            return Err(StatisticsError::NonFinite {
                stratum,
                index,
                value: values[index],
            });
        }
    }
    Ok(())
}

fn check_pair(x: &[&[f64]], y: &[&[f64]]) -> Result<(), StatisticsError> {
    check_strata(x)?;
    check_strata(y)?;
    if x.len() != y.len() {
        return Err(StatisticsError::StrataMismatch {
            x: x.len(),
            y: y.len(),
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;
    use rand_distr::{Distribution, Exp, Normal};

    #[test]
    fn wilson_matches_newcombes_published_intervals() {
        // Newcombe (1998), "Two-sided confidence intervals for the single proportion",
        // Statistics in Medicine 17, Table I, method 3 (score interval without continuity
        // correction), printed to four decimals.
        for (k, n, low, high) in [
            (81, 263, 0.2553, 0.3662),
            (15, 148, 0.0624, 0.1605),
            (0, 20, 0.0, 0.1611),
            (1, 29, 0.0061, 0.1718),
        ] {
            let interval = wilson(k, n).unwrap();
            assert!((interval.low - low).abs() < 6e-5, "{k}/{n}: {interval:?}");
            assert!((interval.high - high).abs() < 6e-5, "{k}/{n}: {interval:?}");
            assert_eq!(interval.estimate, k as f64 / n as f64);
        }
        // Symmetry: k of n and n - k of n mirror each other about 1/2.
        let a = wilson(3, 10).unwrap();
        let b = wilson(7, 10).unwrap();
        assert!((a.low - (1.0 - b.high)).abs() < 1e-15);
        assert!((a.high - (1.0 - b.low)).abs() < 1e-15);
    }

    #[test]
    fn wilson_refuses_bad_counts() {
        assert_eq!(wilson(1, 0), Err(StatisticsError::NoTrials));
        assert_eq!(
            wilson(11, 10),
            Err(StatisticsError::SuccessesExceedTrials {
                successes: 11,
                trials: 10
            })
        );
        assert!(matches!(
            wilson_with(1, 2, f64::NAN),
            Err(StatisticsError::InvalidQuantile { .. })
        ));
    }

    #[test]
    fn the_interquartile_mean_drops_a_quarter_at_each_end() {
        // n = 8: drop 2 at each end, mean of 3, 4, 5, 6.
        assert_eq!(
            interquartile_mean(&[8.0, 1.0, 7.0, 2.0, 6.0, 3.0, 5.0, 4.0]),
            4.5
        );
        // n = 7: drop 1 at each end; the outlier does not count.
        assert_eq!(
            interquartile_mean(&[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 1e9]),
            4.0
        );
        // n = 3: nothing dropped.
        assert_eq!(interquartile_mean(&[1.0, 2.0, 6.0]), 3.0);
    }

    #[test]
    fn the_bootstrap_interval_of_a_normal_mean_is_the_t_interval() {
        // Seed 3, n = 200 draws of N(5, 2^2), 20,000 resamples. The percentile bootstrap of
        // the mean approximates mean +- t_{0.975, 199} s / sqrt(n), t = 1.97196 (tables),
        // up to the factor sqrt((n - 1) / n) and the normal against the t quantile (together
        // under 1 % of the half-width) and the Monte Carlo error of the two 2.5 % quantiles
        // (standard error about 1 % of the half-width at 20,000 resamples). The tolerance,
        // 5 % of the half-width, is four such standard errors.
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let normal = Normal::new(5.0, 2.0).unwrap();
        let sample: Vec<f64> = (0..200).map(|_| normal.sample(&mut rng)).collect();
        let n = sample.len() as f64;
        let m = mean(&sample);
        let s = (sample.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
        let half = 1.97196 * s / n.sqrt();
        let interval = Bootstrap::new(20_000, 0.95)
            .unwrap()
            .interval(&[&sample], mean, &mut rng)
            .unwrap();
        assert_eq!(interval.estimate, m);
        assert!(
            (interval.low - (m - half)).abs() < 0.05 * half,
            "{interval:?} against {m} +- {half}"
        );
        assert!(
            (interval.high - (m + half)).abs() < 0.05 * half,
            "{interval:?} against {m} +- {half}"
        );
    }

    #[test]
    fn the_stratified_bootstrap_keeps_each_stratum_apart() {
        // Two strata with constant values: every stratified resample has the same pooled
        // mean, so the interval is a point; an unstratified resample of the pool would not be.
        let a = [1.0; 5];
        let b = [11.0; 5];
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let bootstrap = Bootstrap::new(500, 0.95).unwrap();
        let interval = bootstrap.interval(&[&a, &b], mean, &mut rng).unwrap();
        assert_eq!(
            (interval.low, interval.estimate, interval.high),
            (6.0, 6.0, 6.0)
        );
        let pooled: Vec<f64> = a.iter().chain(&b).copied().collect();
        let unstratified = bootstrap.interval(&[&pooled], mean, &mut rng).unwrap();
        assert!(unstratified.high - unstratified.low > 2.0);
    }

    #[test]
    fn the_probability_of_improvement_of_known_distributions() {
        // Exact cases.
        let low = [1.0, 2.0, 3.0];
        let high = [4.0, 5.0];
        assert_eq!(probability_of_improvement(&[&high], &[&low]).unwrap(), 1.0);
        assert_eq!(probability_of_improvement(&[&low], &[&high]).unwrap(), 0.0);
        assert_eq!(probability_of_improvement(&[&low], &[&low]).unwrap(), 0.5);
        // Averaged over strata, not pooled: 1 in the first, 0 in the second.
        assert_eq!(
            probability_of_improvement(&[&high, &low], &[&low, &high]).unwrap(),
            0.5
        );
        // X ~ N(1, 1), Y ~ N(0, 1): P(X > Y) = Phi(1 / sqrt 2) = 0.76025. Seed 5, 1000 draws
        // each: the U statistic's standard error is about sqrt((1/n + 1/m) / 12) ~ 0.013
        // (less under the alternative), so the tolerance 0.04 is three of them.
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let unit = Normal::new(0.0, 1.0).unwrap();
        let x: Vec<f64> = (0..1000).map(|_| 1.0 + unit.sample(&mut rng)).collect();
        let y: Vec<f64> = (0..1000).map(|_| unit.sample(&mut rng)).collect();
        let p = probability_of_improvement(&[&x], &[&y]).unwrap();
        assert!((p - 0.76025).abs() < 0.04, "{p}");
        // X, Y ~ Exp(1) and Exp(2) (rates): P(X > Y) = 2 / (1 + 2) = 2/3.
        let slow = Exp::new(1.0).unwrap();
        let fast = Exp::new(2.0).unwrap();
        let x: Vec<f64> = (0..1000).map(|_| slow.sample(&mut rng)).collect();
        let y: Vec<f64> = (0..1000).map(|_| fast.sample(&mut rng)).collect();
        let p_exp = probability_of_improvement(&[&x], &[&y]).unwrap();
        assert!((p_exp - 2.0 / 3.0).abs() < 0.04, "{p_exp}");
        // Its bootstrap interval covers the truth and has about the width of +-1.96 standard
        // errors (0.05 at this size, for a 95 % interval: between 0.02 and 0.08).
        let interval = Bootstrap::new(2000, 0.95)
            .unwrap()
            .probability_of_improvement(&[&x], &[&y], &mut rng)
            .unwrap();
        assert_eq!(interval.estimate, p_exp);
        assert!(
            interval.low < 2.0 / 3.0 && 2.0 / 3.0 < interval.high,
            "{interval:?}"
        );
        let width = interval.high - interval.low;
        assert!(width > 0.02 && width < 0.08, "{interval:?}");
    }

    #[test]
    fn bad_samples_are_refused() {
        let bootstrap = Bootstrap::new(100, 0.9).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(6);
        assert_eq!(
            bootstrap.interval(&[], mean, &mut rng),
            Err(StatisticsError::NoStrata)
        );
        assert_eq!(
            bootstrap.interval(&[&[1.0], &[]], mean, &mut rng),
            Err(StatisticsError::EmptyStratum { stratum: 1 })
        );
        assert!(matches!(
            bootstrap.interval(&[&[1.0, f64::NAN]], mean, &mut rng),
            Err(StatisticsError::NonFinite { index: 1, .. })
        ));
        assert_eq!(
            probability_of_improvement(&[&[1.0]], &[&[1.0], &[2.0]]),
            Err(StatisticsError::StrataMismatch { x: 1, y: 2 })
        );
        assert_eq!(
            Bootstrap::new(99, 0.9),
            Err(StatisticsError::TooFewResamples { resamples: 99 })
        );
        assert!(matches!(
            Bootstrap::new(1000, 1.0),
            Err(StatisticsError::InvalidConfidence { .. })
        ));
    }

    #[test]
    fn the_normal_quantile_matches_tables() {
        // Abramowitz and Stegun (1964), Table 26.5, and Z95 to its last digit.
        assert_eq!(normal_quantile(0.5), 0.0);
        assert!((normal_quantile(0.975) - Z95).abs() < 1e-15);
        assert!((normal_quantile(0.995) - 2.575_829_303_548_901).abs() < 1e-14);
        assert!((normal_quantile(0.9) - 1.281_551_565_544_601).abs() < 1e-14);
        assert!((normal_quantile(0.025) + Z95).abs() < 1e-15);
        // The far tail (r > 5 in AS 241): the Mills ratio series, p = phi(x) / |x| (1 - 1/x^2
        // + 3/x^4 - 15/x^6 + 105/x^8), truncated before a term of relative size
        // 945 / x^10 < 3e-7 (x < -9.2).
        for p in [1e-20, 1e-30, 1e-100] {
            let x: f64 = normal_quantile(p);
            let x2 = x * x;
            let density = (-0.5 * x2).exp() / (2.0 * std::f64::consts::PI).sqrt();
            let x4 = x2 * x2;
            let series = density / x.abs()
                * (1.0 - 1.0 / x2 + 3.0 / x4 - 15.0 / (x4 * x2) + 105.0 / (x4 * x4));
            assert!((series / p - 1.0).abs() < 1e-6, "{p}: {x}");
        }
    }

    /// The ratings of Hanley and McNeil (1982, Table 1), the worked example of Newcombe
    /// (2006) and of `asht::wmwTest`: 51 abnormal and 58 normal CT images rated 1 to 5.
    fn hanley_mcneil() -> (Vec<f64>, Vec<f64>) {
        let expand = |counts: [usize; 5]| -> Vec<f64> {
            (1..=5)
                .zip(counts)
                .flat_map(|(rating, count)| std::iter::repeat_n(rating as f64, count))
                .collect()
        };
        (expand([3, 2, 2, 11, 33]), expand([33, 6, 6, 11, 2]))
    }

    #[test]
    fn the_hanley_mcneil_example_by_hand() {
        let (abnormal, normal) = hanley_mcneil();
        // By hand: the abnormal images of rating k beat the normal ones rated below k and
        // tie with those rated k: 3 * 16.5 + 2 * 36 + 2 * 42 + 11 * 50.5 + 33 * 57 = 2642 of
        // 51 * 58 = 2958 pairs, 0.8932 (Hanley and McNeil's area, 0.893).
        let interval =
            probability_of_improvement_interval(&abnormal, &normal, Pairing::Independent, 0.95)
                .unwrap();
        assert_eq!(interval.estimate, 2642.0 / 2958.0);
        // The pooled ratings 1 to 5 occur 36, 8, 8, 22 and 35 times: the tie factor is
        // 1 - (46620 + 504 + 504 + 10626 + 42840) / (109^3 - 109) = 1 - 101094 / 1294920.
        let tf = tie_factor(&abnormal, &normal);
        assert!((tf - (1.0 - 101_094.0 / 1_294_920.0)).abs() < 1e-15);
        // At 1/2 the LAPH variance is the variance of the Wilcoxon-Mann-Whitney statistic with
        // ties (Lehmann 1975, eq. 1.62): Var U = m n / 12 [(N + 1) - sum(t^3 - t) / (N (N - 1))],
        // over (m n)^2. This is what makes the interval exclude 1/2 where the test rejects.
        let (m, n, big_n) = (51.0, 58.0, 109.0);
        let var_u = m * n / 12.0 * ((big_n + 1.0) - 101_094.0 / (big_n * (big_n - 1.0)));
        let laph = laph_variance(0.5, m, n, tf);
        assert!(
            (laph / (var_u / (m * n * m * n)) - 1.0).abs() < 1e-12,
            "{laph}"
        );
        // The nonparametric variance from the 51 x 58 kernel matrix directly (not through
        // sorted placements), and the interval by a scan of phi on a grid of 1e-6: the set
        // where the corrected estimate is within z standard errors at phi.
        let kernel = |a: f64, b: f64| match a.partial_cmp(&b).unwrap() {
            std::cmp::Ordering::Greater => 1.0,
            std::cmp::Ordering::Equal => 0.5,
            std::cmp::Ordering::Less => 0.0,
        };
        let theta = interval.estimate;
        let v10: Vec<f64> = abnormal
            .iter()
            .map(|&a| normal.iter().map(|&b| kernel(a, b)).sum::<f64>() / n)
            .collect();
        let v01: Vec<f64> = normal
            .iter()
            .map(|&b| abnormal.iter().map(|&a| kernel(a, b)).sum::<f64>() / m)
            .collect();
        let s10 = v10.iter().map(|v| (v - theta).powi(2)).sum::<f64>() / (m - 1.0);
        let s01 = v01.iter().map(|v| (v - theta).powi(2)).sum::<f64>() / (n - 1.0);
        let delong = s10 / m + s01 / n;
        let from_ranks = rank_variance(&abnormal, &normal, theta, Pairing::Independent).unwrap();
        assert!((from_ranks / delong - 1.0).abs() < 1e-12);
        let c = 0.5 / (m * n);
        let inside = |phi: f64| {
            let sd = laph_variance(phi, m, n, tf)
                .max(delong / (theta * (1.0 - theta)) * phi * (1.0 - phi))
                .sqrt();
            theta - c - phi <= Z95 * sd && phi - (theta + c) <= Z95 * sd
        };
        let grid: Vec<f64> = (1..1_000_000)
            .map(|k| k as f64 * 1e-6)
            .filter(|&p| inside(p))
            .collect();
        let (low, high) = (grid[0], grid[grid.len() - 1]);
        assert!(
            (interval.low - low).abs() < 1.1e-6,
            "{interval:?} against {low}"
        );
        assert!(
            (interval.high - high).abs() < 1.1e-6,
            "{interval:?} against {high}"
        );
        // The numbers, to four decimals: 0.8932 in [0.8155, 0.9397].
        assert!((interval.low - 0.8155).abs() < 5e-5, "{interval:?}");
        assert!((interval.high - 0.9397).abs() < 5e-5, "{interval:?}");
    }

    #[test]
    fn one_run_each_by_hand() {
        // x = [1], y = [0]: estimate 1, no ties, n* = 0, so the variance is phi (1 - phi) and
        // the correction 1/2. The low end solves (1/2 - phi)^2 = z^2 phi (1 - phi):
        // phi = (1 - z / sqrt(1 + z^2)) / 2 = 0.0546.
        let interval =
            probability_of_improvement_interval(&[1.0], &[0.0], Pairing::Paired, 0.95).unwrap();
        let low = (1.0 - Z95 / (1.0 + Z95 * Z95).sqrt()) / 2.0;
        assert_eq!((interval.estimate, interval.high), (1.0, 1.0));
        assert!(
            (interval.low - low).abs() < 1e-12,
            "{interval:?} against {low}"
        );
        assert!((low - 0.0546).abs() < 1e-4);
    }

    #[test]
    fn the_interval_of_y_over_x_mirrors_that_of_x_over_y() {
        let x = [3.0, 7.0, 7.0, 9.0, 0.0, 12.0, 7.0, 5.0];
        let y = [1.0, 7.0, 2.0, 0.0, 0.0, 4.0, 6.0, 3.0];
        for pairing in [Pairing::Independent, Pairing::Paired] {
            for confidence in [0.5, 0.9, 0.95, 0.999] {
                let a = probability_of_improvement_interval(&x, &y, pairing, confidence).unwrap();
                let b = probability_of_improvement_interval(&y, &x, pairing, confidence).unwrap();
                assert!((a.estimate - (1.0 - b.estimate)).abs() < 1e-15);
                assert!((a.low - (1.0 - b.high)).abs() < 1e-12, "{a:?} {b:?}");
                assert!((a.high - (1.0 - b.low)).abs() < 1e-12, "{a:?} {b:?}");
                assert!(a.low < a.estimate && a.estimate < a.high);
            }
        }
        // Nested in the level.
        let narrow = probability_of_improvement_interval(&x, &y, Pairing::Paired, 0.8).unwrap();
        let wide = probability_of_improvement_interval(&x, &y, Pairing::Paired, 0.99).unwrap();
        assert!(wide.low < narrow.low && narrow.high < wide.high);
    }

    #[test]
    fn the_interval_keeps_a_width_at_the_boundaries() {
        // Every run of X beats every run of Y, or loses to it, or all runs tie.
        let high = [
            30.0, 40.0, 50.0, 60.0, 70.0, 80.0, 90.0, 100.0, 110.0, 120.0,
        ];
        let low = [0.0; 10];
        for pairing in [Pairing::Independent, Pairing::Paired] {
            let win = probability_of_improvement_interval(&high, &low, pairing, 0.95).unwrap();
            assert_eq!((win.estimate, win.high), (1.0, 1.0));
            assert!(win.low > 0.5 && win.low < 0.95, "{win:?}");
            let loss = probability_of_improvement_interval(&low, &high, pairing, 0.95).unwrap();
            assert_eq!((loss.estimate, loss.low), (0.0, 0.0));
            assert!((loss.high - (1.0 - win.low)).abs() < 1e-12);
            let tie = probability_of_improvement_interval(&low, &low, pairing, 0.95).unwrap();
            assert_eq!((tie.estimate, tie.low, tie.high), (0.5, 0.0, 1.0));
        }
    }

    #[test]
    fn the_pairing_moves_the_interval_with_the_correlation_of_the_pairs() {
        // Run i of X is good where run i of Y is bad: the pairs' placements move together
        // (x_i beats much of Y while y_i loses to much of X), so the U statistic varies more
        // than for independent samples, and the paired interval is the wider.
        let x: Vec<f64> = (0..20).map(f64::from).collect();
        let y: Vec<f64> = (0..20).map(|i| f64::from(19 - i) - 3.0).collect();
        let independent =
            probability_of_improvement_interval(&x, &y, Pairing::Independent, 0.95).unwrap();
        let paired = probability_of_improvement_interval(&x, &y, Pairing::Paired, 0.95).unwrap();
        assert_eq!(independent.estimate, paired.estimate);
        assert!(
            paired.low < independent.low - 0.02,
            "{paired:?} {independent:?}"
        );
        assert!(
            paired.high > independent.high + 0.02,
            "{paired:?} {independent:?}"
        );
        // Run i of X is run i of Y plus 3: a positive correlation, the paired interval is
        // within the independent one (narrower at the top here, where the nonparametric
        // variance is the larger), and never narrower than the model's (LAPH) interval,
        // which ignores the pairing.
        let same: Vec<f64> = x.iter().map(|v| v - 3.0).collect();
        let positive =
            probability_of_improvement_interval(&x, &same, Pairing::Paired, 0.95).unwrap();
        let apart =
            probability_of_improvement_interval(&x, &same, Pairing::Independent, 0.95).unwrap();
        assert!(apart.low <= positive.low && positive.high <= apart.high);
        assert!(
            positive.high - positive.low < apart.high - apart.low - 0.003,
            "{positive:?} {apart:?}"
        );
        let tf = tie_factor(&x, &same);
        let model = score_interval(positive.estimate, 0.5 / 400.0, Z95, |phi| {
            laph_variance(phi, 20.0, 20.0, tf)
        });
        assert!(positive.low <= model.low + 1e-12 && model.high <= positive.high + 1e-12);
    }

    #[test]
    fn bad_comparisons_are_refused() {
        let ok = [1.0, 2.0];
        let check = |x: &[f64], y: &[f64], pairing, confidence| {
            probability_of_improvement_interval(x, y, pairing, confidence)
        };
        assert_eq!(
            check(&[], &ok, Pairing::Independent, 0.95),
            Err(StatisticsError::EmptySample { sample: Sample::X })
        );
        assert_eq!(
            check(&ok, &[], Pairing::Paired, 0.95),
            Err(StatisticsError::EmptySample { sample: Sample::Y })
        );
        assert!(matches!(
            check(&ok, &[0.0, f64::INFINITY], Pairing::Independent, 0.95),
            Err(StatisticsError::NonFiniteSample {
                sample: Sample::Y,
                index: 1,
                ..
            })
        ));
        assert!(matches!(
            check(&[f64::NAN], &ok, Pairing::Independent, 0.95),
            Err(StatisticsError::NonFiniteSample {
                sample: Sample::X,
                index: 0,
                ..
            })
        ));
        assert_eq!(
            check(&ok, &[1.0, 2.0, 3.0], Pairing::Paired, 0.95),
            Err(StatisticsError::PairedLengths { x: 2, y: 3 })
        );
        assert!(check(&ok, &[1.0, 2.0, 3.0], Pairing::Independent, 0.95).is_ok());
        for confidence in [0.0, 1.0, -0.5, 1.5, f64::NAN] {
            assert!(matches!(
                check(&ok, &ok, Pairing::Independent, confidence),
                Err(StatisticsError::InvalidConfidence { .. })
            ));
        }
        // The largest level below 1 has a finite quantile (8.2): a wide interval, not NaN.
        let almost = check(
            &[2.0, 3.0],
            &[0.0, 1.0],
            Pairing::Paired,
            1.0 - f64::EPSILON / 2.0,
        );
        let almost = almost.unwrap();
        assert!(
            almost.low > 0.0 && almost.low < 0.05 && almost.high == 1.0,
            "{almost:?}"
        );
    }
}

/// The coverage of [`probability_of_improvement_interval`] on simulated runs like the
/// experiments': scores of [`RunResult::score`](crate::experiments::scoring::RunResult::score)
/// form, a success worth more than any earliness plus the earliness of the first pass, with
/// the ties that brings (every failure without a pass scores 0).
#[cfg(test)]
mod coverage {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    /// The learning episodes of a simulated run (the default scale's 100).
    const EPISODES: usize = 100;
    /// Replicates per cell: the Monte Carlo standard error of a coverage of 0.95 is
    /// sqrt(0.95 * 0.05 / 4000) = 0.0034.
    const REPLICATES: usize = 4000;

    /// A method's distribution of run scores: success with probability `success`, its first
    /// pass at a truncated geometric episode of mean about `mean_success`; a failure passes
    /// never with probability `no_pass`, else first at an episode of mean about
    /// `mean_failure`. The score is `RunResult::score`'s: (E + 1) [success] + E - first pass.
    struct Method {
        success: f64,
        no_pass: f64,
        mean_success: f64,
        mean_failure: f64,
    }

    impl Method {
        /// The probabilities of the scores 0 ..= 2E + 1.
        fn pmf(&self) -> Vec<f64> {
            let first_pass = |mean: f64| {
                let weights: Vec<f64> = (0..EPISODES)
                    .map(|k| (1.0 - 1.0 / mean).powi(k as i32))
                    .collect();
                let total: f64 = weights.iter().sum();
                weights.into_iter().map(move |w| w / total)
            };
            let mut p = vec![0.0; 2 * EPISODES + 2];
            // First pass at episode k + 1 (k = 0 .. E): earliness E - k - 1.
            for (k, w) in first_pass(self.mean_success).enumerate() {
                p[EPISODES + 1 + EPISODES - k - 1] += self.success * w;
            }
            for (k, w) in first_pass(self.mean_failure).enumerate() {
                p[EPISODES - k - 1] += (1.0 - self.success) * (1.0 - self.no_pass) * w;
            }
            p[0] += (1.0 - self.success) * self.no_pass;
            p
        }
    }

    /// P(X > Y) + P(X = Y) / 2 of independent X, Y with these score probabilities, exactly.
    fn exact_p(px: &[f64], py: &[f64]) -> f64 {
        let mut below = 0.0;
        let mut total = 0.0;
        for (a, b) in px.iter().zip(py) {
            total += a * (below + 0.5 * b);
            below += b;
        }
        total
    }

    /// The score at quantile u of a score distribution given by its cumulative sums.
    fn draw(cdf: &[f64], u: f64) -> f64 {
        cdf.partition_point(|c| *c < u).min(cdf.len() - 1) as f64
    }

    /// A family of comparisons: Y fixed, X's success probability s moving P from below 1/2
    /// to above 0.95. X's score distribution is linear in s, so P is too.
    struct Family {
        name: &'static str,
        y: Method,
        x: fn(f64) -> Method,
    }

    fn families() -> [Family; 2] {
        [
            // Y rarely succeeds; X's failures are Y's, its successes pass earlier.
            Family {
                name: "A",
                y: Method {
                    success: 0.1,
                    no_pass: 0.4,
                    mean_success: 30.0,
                    mean_failure: 40.0,
                },
                x: |s| Method {
                    success: s,
                    no_pass: 0.4,
                    mean_success: 20.0,
                    mean_failure: 40.0,
                },
            },
            // X's failures mostly never pass (a large tie at 0); its successes pass early.
            Family {
                name: "B",
                y: Method {
                    success: 0.2,
                    no_pass: 0.3,
                    mean_success: 40.0,
                    mean_failure: 30.0,
                },
                x: |s| Method {
                    success: s,
                    no_pass: 0.6,
                    mean_success: 10.0,
                    mean_failure: 60.0,
                },
            },
        ]
    }

    /// One cell: a family, a true P, the runs per method and the share `shared` of seeds on
    /// which the runs of X and Y have the same latent quantile (a mixture of the comonotone
    /// and the independent copula: Spearman's rho = `shared`; the marginals do not change).
    struct Cell {
        family: usize,
        target: f64,
        runs: usize,
        shared: f64,
        truth: f64,
        cdf_x: Vec<f64>,
        cdf_y: Vec<f64>,
    }

    fn cells() -> Vec<Cell> {
        let cumulative = |p: Vec<f64>| {
            let mut sum = 0.0;
            let mut c: Vec<f64> = p
                .into_iter()
                .map(|v| {
                    sum += v;
                    sum
                })
                .collect();
            *c.last_mut().unwrap() = 1.0;
            c
        };
        let mut cells = Vec::new();
        for (f, family) in families().iter().enumerate() {
            let py = family.y.pmf();
            let p0 = exact_p(&(family.x)(0.0).pmf(), &py);
            let p1 = exact_p(&(family.x)(1.0).pmf(), &py);
            for runs in [10, 20, 40] {
                for shared in [0.0, 0.5] {
                    for target in [0.5, 0.65, 0.8, 0.95] {
                        let px = (family.x)((target - p0) / (p1 - p0)).pmf();
                        let truth = exact_p(&px, &py);
                        assert!((truth - target).abs() < 1e-9, "{truth} {target}");
                        cells.push(Cell {
                            family: f,
                            target,
                            runs,
                            shared,
                            truth,
                            cdf_x: cumulative(px),
                            cdf_y: cumulative(py.clone()),
                        });
                    }
                }
            }
        }
        cells
    }

    /// An interval of P from the runs of X and of Y.
    type IntervalMethod<'a> = dyn FnMut(&[f64], &[f64]) -> Interval + 'a;

    /// Coverage and mean width of each interval method over the cell's replicates, and the
    /// mean estimate. The data of replicate r are the same for every caller.
    fn simulate(
        cell: &Cell,
        index: usize,
        methods: &mut [&mut IntervalMethod],
    ) -> (Vec<(f64, f64)>, f64) {
        let mut rng = ChaCha8Rng::seed_from_u64(20_250_000 + index as u64);
        let (mut x, mut y) = (vec![0.0; cell.runs], vec![0.0; cell.runs]);
        let mut covered = vec![0usize; methods.len()];
        let mut width = vec![0.0; methods.len()];
        let mut estimates = 0.0;
        for _ in 0..REPLICATES {
            for (a, b) in x.iter_mut().zip(&mut y) {
                let u: f64 = rng.random();
                let coin: f64 = rng.random();
                let fresh: f64 = rng.random();
                *a = draw(&cell.cdf_x, u);
                *b = draw(&cell.cdf_y, if coin < cell.shared { u } else { fresh });
            }
            estimates += improvement(&[&x], &[&y]);
            for (k, method) in methods.iter_mut().enumerate() {
                let interval = method(&x, &y);
                covered[k] +=
                    usize::from(interval.low <= cell.truth && cell.truth <= interval.high);
                width[k] += interval.high - interval.low;
            }
        }
        let r = REPLICATES as f64;
        let results = covered
            .iter()
            .zip(&width)
            .map(|(&c, &w)| (c as f64 / r, w / r))
            .collect();
        (results, estimates / r)
    }

    fn chosen(pairing: Pairing) -> impl FnMut(&[f64], &[f64]) -> Interval {
        move |x, y| probability_of_improvement_interval(x, y, pairing, 0.95).unwrap()
    }

    /// Coverage of the 95 % interval of P on tied run scores, 4000 replicates per cell, the
    /// truth exact from the score distributions: at least 0.94 in each of the 48 cells (two
    /// families, P in {0.5, 0.65, 0.8, 0.95}, 10, 20 and 40 runs, independent seeds and
    /// half the seeds shared) for both pairings. The tolerance, 0.01 under the nominal
    /// 0.95, is three Monte Carlo standard errors (0.0034); the seeds are fixed, so the
    /// numbers are too. Measured (docs/interval.md has every cell and the percentile
    /// bootstrap's coverage beside it, 0.631 in its worst cell): with [`Pairing::Paired`]
    /// from 0.952 (family B, 40 runs, independent seeds, P = 0.5) to 0.995, with
    /// [`Pairing::Independent`] from 0.953 (family B, 20 runs, independent, P = 0.5) to
    /// 0.996; at ten runs and P = 0.95, 0.965 to 0.980.
    #[test]
    fn the_interval_covers_p_on_tied_run_scores() {
        let started = std::time::Instant::now();
        let mut worst = (1.0f64, String::new());
        for (index, cell) in cells().iter().enumerate() {
            let (mut paired, mut independent) =
                (chosen(Pairing::Paired), chosen(Pairing::Independent));
            let (results, mean_estimate) =
                simulate(cell, index, &mut [&mut paired, &mut independent]);
            let name = format!(
                "family {} n = {} shared {} P = {}",
                families()[cell.family].name,
                cell.runs,
                cell.shared,
                cell.target
            );
            let bias = mean_estimate - cell.truth;
            for (pairing, (coverage, width)) in ["paired", "independent"].iter().zip(&results) {
                println!(
                    "{name}: {pairing} coverage {coverage:.4}, mean width {width:.3}, bias {bias:+.4}"
                );
                assert!(*coverage >= 0.94, "{name}, {pairing}: coverage {coverage}");
                if *coverage < worst.0 {
                    worst = (*coverage, format!("{name} {pairing}"));
                }
            }
            // The simulation itself: with independent seeds the U statistic is unbiased, so
            // its mean over the replicates is the exact P within four standard errors
            // (its standard deviation is below 0.16 at ten runs).
            if cell.shared == 0.0 {
                let se = 0.16 / (cell.runs as f64 / 10.0).sqrt() / (REPLICATES as f64).sqrt();
                assert!(
                    (mean_estimate - cell.truth).abs() < 4.0 * se,
                    "{name}: {mean_estimate}"
                );
            }
        }
        println!("worst: {worst:?}, in {:?}", started.elapsed());
    }

    /// The comparison table of docs/interval.md (run with `--ignored --nocapture`; some ten
    /// minutes in release for the bootstrap's 2000 resamples per replicate): the chosen
    /// interval with both pairings, its two variances alone (the Fay-Malinovsky interval of
    /// `asht::wmwTest`, and the paired rank variance through the effective sample size), and
    /// the percentile bootstrap of [`Bootstrap::probability_of_improvement`].
    #[test]
    #[ignore = "ten minutes: the bootstrap's table for docs/interval.md"]
    fn coverage_table_against_the_percentile_bootstrap() {
        let bootstrap = Bootstrap::new(2000, 0.95).unwrap();
        println!(
            "| family | runs | seeds | P | chosen, paired | chosen, independent | Fay-Malinovsky alone | rank variance alone | percentile bootstrap |"
        );
        println!("|---|---|---|---|---|---|---|---|---|");
        for (index, cell) in cells().iter().enumerate() {
            let (mut paired, mut independent) =
                (chosen(Pairing::Paired), chosen(Pairing::Independent));
            let mut model = |x: &[f64], y: &[f64]| {
                let (n_x, n_y) = (x.len() as f64, y.len() as f64);
                let tf = tie_factor(x, y);
                let estimate = improvement(&[x], &[y]);
                score_interval(estimate, 0.5 / (n_x * n_y), Z95, |phi| {
                    laph_variance(phi, n_x, n_y, tf)
                })
            };
            let mut ranks = |x: &[f64], y: &[f64]| {
                let (n_x, n_y) = (x.len() as f64, y.len() as f64);
                let estimate = improvement(&[x], &[y]);
                let per_unit = match rank_variance(x, y, estimate, Pairing::Paired) {
                    Some(v) if estimate > 0.0 && estimate < 1.0 => {
                        v / (estimate * (1.0 - estimate))
                    }
                    _ => 0.0,
                };
                score_interval(estimate, 0.5 / (n_x * n_y), Z95, |phi| {
                    per_unit * phi * (1.0 - phi)
                })
            };
            let mut rng = ChaCha8Rng::seed_from_u64(30_250_000 + index as u64);
            let mut percentile = |x: &[f64], y: &[f64]| {
                bootstrap
                    .probability_of_improvement(&[x], &[y], &mut rng)
                    .unwrap()
            };
            let (results, _) = simulate(
                cell,
                index,
                &mut [
                    &mut paired,
                    &mut independent,
                    &mut model,
                    &mut ranks,
                    &mut percentile,
                ],
            );
            let mut line = format!(
                "| {} | {} | {} | {} |",
                families()[cell.family].name,
                cell.runs,
                if cell.shared > 0.0 {
                    "half shared"
                } else {
                    "independent"
                },
                cell.target
            );
            for (coverage, width) in results {
                line += &format!(" {coverage:.3} ({width:.2}) |");
            }
            println!("{line}");
        }
    }
}
