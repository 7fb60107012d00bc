//! The statistics of the comparisons: Wilson score intervals for success rates, a stratified
//! percentile bootstrap of the mean and of the interquartile mean, and the probability of
//! improvement P(X > Y) with its bootstrap interval (the quantities of rliable: Agarwal et
//! al. 2021, "Deep reinforcement learning at the edge of the statistical precipice").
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
    /// sizes, and the pairs may be correlated.
    Paired,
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
/// groups of t equal values: the ratio of the variance of the Wilcoxon-Mann-Whitney
/// statistic with these ties (mid-ranks) to its variance without ties, under the null.
/// 0 when all the values are equal.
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

/// The variance of U / (n m) as a function of the parameter phi, in the "LAPH" form of
/// Fay and Malinovsky (2018, eq. 9): Newcombe's (2006) Method 5, the Hanley-McNeil (1982)
/// variance with its exponential-model Q1 = phi / (2 - phi), Q2 = 2 phi^2 / (1 + phi) and
/// both sample sizes replaced by their mean, times the tie factor.
fn laph_variance(phi: f64, n_x: f64, n_y: f64, tie_factor: f64) -> f64 {
    let n_star = (n_x + n_y - 2.0) / 2.0;
    tie_factor * phi * (1.0 - phi) / (n_x * n_y)
        * (1.0 + n_star * ((1.0 - phi) / (2.0 - phi) + phi / (1.0 + phi)))
}

/// The root in (below, above) of a function positive at `below` and negative at `above`
/// (or the reverse), by bisection to the last bit.
fn bisect(mut below: f64, mut above: f64, f: impl Fn(f64) -> f64) -> f64 {
    let sign = f(below) > 0.0;
    for _ in 0..200 {
        let middle = 0.5 * (below + above);
        if middle <= below || middle >= above {
            break;
        }
        if (f(middle) > 0.0) == sign {
            below = middle;
        } else {
            above = middle;
        }
    }
    0.5 * (below + above)
}

/// The score-type interval of Fay and Malinovsky with variance `variance(phi)`: the phi
/// where the continuity-corrected statistic is z standard errors from phi.
fn score_interval(estimate: f64, correction: f64, z: f64, variance: impl Fn(f64) -> f64) -> Interval {
    let low = if estimate - correction <= 0.0 {
        0.0
    } else {
        // (estimate - correction - phi) / sd(phi) falls from +inf at 0 to -z at the
        // corrected estimate.
        let a = estimate - correction;
        bisect(0.0, a, |phi| {
            if phi <= 0.0 {
                f64::INFINITY
            } else {
                (a - phi) / variance(phi).sqrt() - z
            }
        })
    };
    let high = if estimate + correction >= 1.0 {
        1.0
    } else {
        let b = estimate + correction;
        bisect(b, 1.0, |phi| {
            if phi >= 1.0 {
                f64::NEG_INFINITY
            } else {
                (b - phi) / variance(phi).sqrt() + z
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
/// relative error about 1e-16; R's `qnorm`). `p` in (0, 1).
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

/// The interval of P(X better than Y) at level `confidence`, with a design effect on the
/// variance (1 for independent samples).
fn fay_malinovsky(x: &[f64], y: &[f64], z: f64, design_effect: f64) -> Interval {
    let estimate = improvement(&[x], &[y]);
    let tie_factor = tie_factor(x, y);
    if tie_factor <= 0.0 {
        return Interval {
            estimate,
            low: 0.0,
            high: 1.0,
        };
    }
    let (n_x, n_y) = (x.len() as f64, y.len() as f64);
    let correction = 0.5 / (n_x * n_y);
    score_interval(estimate, correction, z, |phi| {
        design_effect * laph_variance(phi, n_x, n_y, tie_factor)
    })
}

/// DeLong's (1988) structural components of U / (n m) with mid-ranks: for each x_i the share
/// of Y it beats (ties half), for each y_j the share of X that beats it.
fn structural_components(x: &[f64], y: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let share = |value: f64, sorted: &[f64]| {
        let below = sorted.partition_point(|b| *b < value);
        let not_above = sorted.partition_point(|b| *b <= value);
        (below as f64 + 0.5 * (not_above - below) as f64) / sorted.len() as f64
    };
    let mut xs = x.to_vec();
    xs.sort_by(f64::total_cmp);
    let mut ys = y.to_vec();
    ys.sort_by(f64::total_cmp);
    let v10 = x.iter().map(|&a| share(a, &ys)).collect();
    let v01 = y.iter().map(|&b| 1.0 - share(b, &xs)).collect();
    (v10, v01)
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
}

#[cfg(test)]
mod scratch {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    const EPISODES: usize = 100;

    struct Method {
        success: f64,
        no_pass: f64,
        mean_success: f64,
        mean_failure: f64,
    }

    fn first_pass(mean: f64) -> Vec<f64> {
        let r = 1.0 / mean;
        let w: Vec<f64> = (1..=EPISODES).map(|k| (1.0 - r).powi(k as i32 - 1)).collect();
        let total: f64 = w.iter().sum();
        w.iter().map(|v| v / total).collect()
    }

    fn pmf(m: &Method) -> Vec<f64> {
        let mut p = vec![0.0; 2 * EPISODES + 2];
        for (k, w) in first_pass(m.mean_success).iter().enumerate() {
            let f = k + 1;
            p[EPISODES + 1 + EPISODES - f] += m.success * w;
        }
        for (k, w) in first_pass(m.mean_failure).iter().enumerate() {
            let f = k + 1;
            p[EPISODES - f] += (1.0 - m.success) * (1.0 - m.no_pass) * w;
        }
        p[0] += (1.0 - m.success) * m.no_pass;
        p
    }

    fn exact_p(px: &[f64], py: &[f64]) -> f64 {
        let mut below = 0.0;
        let mut total = 0.0;
        for (a, b) in px.iter().zip(py) {
            total += a * (below + 0.5 * b);
            below += b;
        }
        total
    }

    fn cdf(p: &[f64]) -> Vec<f64> {
        let mut c = 0.0;
        let mut out: Vec<f64> = p
            .iter()
            .map(|v| {
                c += v;
                c
            })
            .collect();
        *out.last_mut().unwrap() = 1.0;
        out
    }

    fn draw(cdf: &[f64], u: f64) -> f64 {
        cdf.partition_point(|c| *c < u).min(cdf.len() - 1) as f64
    }

    fn delong_logit(x: &[f64], y: &[f64], z: f64, paired: bool) -> Interval {
        let est = improvement(&[x], &[y]);
        let (v10, v01) = structural_components(x, y);
        let var = |v: &[f64]| {
            let m = mean(v);
            v.iter().map(|a| (a - m).powi(2)).sum::<f64>() / (v.len() as f64 - 1.0)
        };
        let variance = if paired {
            let d: Vec<f64> = v10.iter().zip(&v01).map(|(a, b)| a + b).collect();
            var(&d) / x.len() as f64
        } else {
            var(&v10) / x.len() as f64 + var(&v01) / y.len() as f64
        };
        if est <= 0.0 || est >= 1.0 || variance <= 0.0 {
            return Interval { estimate: est, low: est, high: est };
        }
        let l = (est / (1.0 - est)).ln();
        let h = z * variance.sqrt() / (est * (1.0 - est));
        let inv = |t: f64| 1.0 / (1.0 + (-t).exp());
        Interval { estimate: est, low: inv(l - h), high: inv(l + h) }
    }

    fn delong_var(x: &[f64], y: &[f64], paired: bool) -> f64 {
        let (v10, v01) = structural_components(x, y);
        let var = |v: &[f64]| {
            let m = mean(v);
            v.iter().map(|a| (a - m).powi(2)).sum::<f64>() / (v.len() as f64 - 1.0)
        };
        if paired {
            let d: Vec<f64> = v10.iter().zip(&v01).map(|(a, b)| a + b).collect();
            var(&d) / x.len() as f64
        } else {
            var(&v10) / x.len() as f64 + var(&v01) / y.len() as f64
        }
    }

    fn wilson_eff(x: &[f64], y: &[f64], z: f64, paired: bool, cc: bool, fallback_full: bool) -> Interval {
        let est = improvement(&[x], &[y]);
        let v = delong_var(x, y, paired);
        let nmin = x.len().min(y.len()) as f64;
        let n_eff = if est <= 0.0 || est >= 1.0 || v <= 0.0 {
            if fallback_full { (x.len() * y.len()) as f64 } else { nmin }
        } else {
            est * (1.0 - est) / v
        };
        let c = if cc { 0.5 / (x.len() * y.len()) as f64 } else { 0.0 };
        score_interval(est, c, z, |phi| phi * (1.0 - phi) / n_eff)
    }

    fn max_rule(x: &[f64], y: &[f64], z: f64, paired: bool, tf_on: bool) -> Interval {
        let est = improvement(&[x], &[y]);
        let v = delong_var(x, y, paired);
        let ratio = if est <= 0.0 || est >= 1.0 || v <= 0.0 { 0.0 } else { v / (est * (1.0 - est)) };
        let tf = if tf_on { tie_factor(x, y) } else { 1.0 };
        let (nx, ny) = (x.len() as f64, y.len() as f64);
        let c = 0.5 / (nx * ny);
        score_interval(est, c, z, |phi| {
            laph_variance(phi, nx, ny, tf).max(ratio * phi * (1.0 - phi))
        })
    }

    fn design_effect(x: &[f64], y: &[f64]) -> f64 {
        let (v10, v01) = structural_components(x, y);
        let var = |v: &[f64]| {
            let m = mean(v);
            v.iter().map(|a| (a - m).powi(2)).sum::<f64>()
        };
        let d: Vec<f64> = v10.iter().zip(&v01).map(|(a, b)| a + b).collect();
        let ind = var(&v10) + var(&v01);
        if ind <= 0.0 { 1.0 } else { var(&d) / ind }
    }

    #[test]
    #[ignore]
    fn scratch_candidates() {
        let z = normal_quantile(0.975);
        let with_boot = std::env::var("BOOT").is_ok();
        let families: Vec<(Method, Box<dyn Fn(f64) -> Method>)> = vec![
            (
                Method { success: 0.1, no_pass: 0.4, mean_success: 30.0, mean_failure: 40.0 },
                Box::new(|s| Method { success: s, no_pass: 0.4, mean_success: 20.0, mean_failure: 40.0 }),
            ),
            (
                Method { success: 0.2, no_pass: 0.3, mean_success: 40.0, mean_failure: 30.0 },
                Box::new(|s| Method { success: s, no_pass: 0.6, mean_success: 10.0, mean_failure: 60.0 }),
            ),
        ];
        let reps = 4000;
        let names = ["FM", "WilP", "MaxI", "MaxP", "MaxPnoTF", "boot"];
        for (f, (y_method, x_of)) in families.iter().enumerate() {
            let py = pmf(y_method);
            let p0 = exact_p(&pmf(&x_of(0.0)), &py);
            let p1 = exact_p(&pmf(&x_of(1.0)), &py);
            println!("family {f}: P range {p0} {p1}");
            for &n in &[10usize, 20, 40] {
                for &lambda in &[0.0, 0.5] {
                    for &target in &[0.5, 0.65, 0.8, 0.95] {
                        let s = (target - p0) / (p1 - p0);
                        let px = pmf(&x_of(s));
                        let truth = exact_p(&px, &py);
                        let (cx, cy) = (cdf(&px), cdf(&py));
                        let mut rng = ChaCha8Rng::seed_from_u64(11);
                        let mut cover = [0usize; 6];
                        let mut width = [0.0f64; 6];
                        let boot = Bootstrap::new(1000, 0.95).unwrap();
                        let mut x = vec![0.0; n];
                        let mut y = vec![0.0; n];
                        let mut bias = 0.0;
                        for _ in 0..reps {
                            for i in 0..n {
                                let u: f64 = rng.random();
                                let v: f64 = if rng.random::<f64>() < lambda { u } else { rng.random() };
                                x[i] = draw(&cx, u);
                                y[i] = draw(&cy, v);
                            }
                            let ints = [
                                fay_malinovsky(&x, &y, z, 1.0),
                                wilson_eff(&x, &y, z, true, false, false),
                                max_rule(&x, &y, z, false, true),
                                max_rule(&x, &y, z, true, true),
                                max_rule(&x, &y, z, true, false),
                                if with_boot {
                                    boot.probability_of_improvement(&[&x], &[&y], &mut rng).unwrap()
                                } else {
                                    Interval { estimate: 0.0, low: 0.0, high: 0.0 }
                                },
                            ];
                            bias += ints[0].estimate - truth;
                            for (k, i) in ints.iter().enumerate() {
                                if i.low <= truth && truth <= i.high {
                                    cover[k] += 1;
                                }
                                width[k] += i.high - i.low;
                            }
                        }
                        let mut line = format!("f{f} n={n:2} lam={lambda} P={truth:.4} s={s:.3} bias={:+.4} |", bias / reps as f64);
                        for k in 0..6 {
                            line += &format!(" {}={:.3}/{:.2}", names[k], cover[k] as f64 / reps as f64, width[k] / reps as f64);
                        }
                        println!("{line}");
                    }
                }
            }
        }
    }
}
