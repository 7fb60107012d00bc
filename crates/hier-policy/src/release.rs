//! The layer release schedule of section 3.2 (eq. 25): which tree layer a policy-improvement
//! iteration trains.

use std::ops::Range;

use nac::BlockSchedule;
use rand::{Rng, RngCore};

use crate::BinaryTree;

/// An invalid release schedule.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ReleaseError {
    /// There must be one mu_n per layer.
    #[error("{found} release means mu_n were given for a tree of height {height}")]
    MeanCount {
        /// The tree height N.
        height: usize,
        /// The number of means given.
        found: usize,
    },
    /// A mean mu_n is not finite.
    #[error("release mean mu_{layer} = {value} is not finite")]
    NonFiniteMean {
        /// The layer n.
        layer: usize,
        /// mu_n.
        value: f64,
    },
    /// sigma_H is not positive and finite.
    #[error("the release spread sigma_H = {sigma:?} must be positive and finite")]
    InvalidSpread {
        /// sigma_H.
        sigma: f64,
    },
    /// An exponent -(l - K0 - mu_n)^2 / (2 sigma_H^2) of eq. 25 is not a finite number for
    /// some episode l: 2 sigma_H^2 underflows to 0, or the squared distance overflows, and
    /// every probability of that episode would be NaN.
    #[error(
        "release mean mu_{layer} = {mean:?} with sigma_H = {sigma:?} and K0 = {initial_trajectories}: the exponent -(l - K0 - mu)^2 / (2 sigma_H^2) of eq. 25 is {exponent:?} at episode l = {episode}, not a finite number; sigma_H is too small or mu too large for f64"
    )]
    ExponentOutOfRange {
        /// The layer n.
        layer: usize,
        /// mu_n.
        mean: f64,
        /// sigma_H.
        sigma: f64,
        /// K0.
        initial_trajectories: usize,
        /// The episode l at which the exponent is not finite (0 or `usize::MAX`).
        episode: usize,
        /// The exponent there.
        exponent: f64,
    },
}

/// p(n | l) proportional to N(l; K0 + mu_n, sigma_H^2) over the layers n = 1..N (eq. 25),
/// drawn afresh for each of the M policy-improvement iterations of episode l.
///
/// With mu_1 <= mu_2 <= ... <= mu_N the upper layers (few parameters) are trained first and
/// the lower ones (many parameters) as data accumulate. Section 4.3 uses N = 5,
/// mu = {10, 30, 50, 70, 90}, sigma_H = 20 ([`LayerRelease::paper`]).
#[derive(Debug, Clone, PartialEq)]
pub struct LayerRelease {
    tree: BinaryTree,
    initial_trajectories: usize,
    means: Vec<f64>,
    spread: f64,
}

impl LayerRelease {
    /// A schedule for `tree` with K0 = `initial_trajectories`, one mean mu_n per layer and
    /// spread sigma_H.
    ///
    /// Besides the count and finiteness of the means and a positive finite spread, every
    /// exponent -(l - K0 - mu_n)^2 / (2 sigma_H^2) of eq. 25 must be a finite number for every
    /// episode l in `0..=usize::MAX` ([`ReleaseError::ExponentOutOfRange`]): then the
    /// probabilities of every episode are finite and sum to one. In f64 the squared distance
    /// grows with |l - K0 - mu_n| (the rounding of each operation is monotone), so it is
    /// largest at l = 0 or l = `usize::MAX`, and the check evaluates the exponents, as
    /// [`LayerRelease::probabilities`] computes them, there. With K0 and the means below 1e6
    /// this accepts sigma_H >= 1e-134 or so; a huge sigma_H (whose square overflows) gives
    /// the flat distribution, which is the limit of eq. 25, and is accepted.
    pub fn new(
        tree: BinaryTree,
        initial_trajectories: usize,
        means: Vec<f64>,
        spread: f64,
    ) -> Result<Self, ReleaseError> {
        if means.len() != tree.height() {
            return Err(ReleaseError::MeanCount {
                height: tree.height(),
                found: means.len(),
            });
        }
        if let Some(i) = means.iter().position(|m| !m.is_finite()) {
            return Err(ReleaseError::NonFiniteMean {
                layer: i + 1,
                value: means[i],
            });
        }
        if !(spread.is_finite() && spread > 0.0) {
            return Err(ReleaseError::InvalidSpread { sigma: spread });
        }
        let schedule = Self {
            tree,
            initial_trajectories,
            means,
            spread,
        };
        for episode in [0, usize::MAX] {
            let exponents = schedule.exponents(episode);
            if let Some(i) = exponents.iter().position(|e| !e.is_finite()) {
                return Err(ReleaseError::ExponentOutOfRange {
                    layer: i + 1,
                    mean: schedule.means[i],
                    sigma: spread,
                    initial_trajectories,
                    episode,
                    exponent: exponents[i],
                });
            }
        }
        Ok(schedule)
    }

    /// The schedule of section 4.3: N = 5, mu = {10, 30, 50, 70, 90}, sigma_H = 20, with the
    /// given K0 (9 in the paper).
    pub fn paper(initial_trajectories: usize) -> Self {
        Self {
            tree: BinaryTree::new(5).expect("height 5 is valid"),
            initial_trajectories,
            means: vec![10.0, 30.0, 50.0, 70.0, 90.0],
            spread: 20.0,
        }
    }

    /// The tree.
    pub fn tree(&self) -> BinaryTree {
        self.tree
    }

    /// p(n | l) for n = 1..N (entry n - 1), eq. 25, normalised. The Gaussian exponents are
    /// shifted by their maximum, so an episode far from every mean still gets a distribution.
    pub fn probabilities(&self, episode: usize) -> Vec<f64> {
        let exponents = self.exponents(episode);
        let max = exponents.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let weights: Vec<f64> = exponents.iter().map(|e| (e - max).exp()).collect();
        let total: f64 = weights.iter().sum();
        weights.into_iter().map(|w| w / total).collect()
    }

    /// The exponents -(l - K0 - mu_n)^2 / (2 sigma_H^2) of eq. 25, n = 1..N.
    fn exponents(&self, episode: usize) -> Vec<f64> {
        let l = episode as f64;
        let k0 = self.initial_trajectories as f64;
        self.means
            .iter()
            .map(|mu| -(l - k0 - mu).powi(2) / (2.0 * self.spread * self.spread))
            .collect()
    }

    /// Draws a layer n in 1..=N from p(n | l).
    pub fn draw<R: Rng + ?Sized>(&self, episode: usize, rng: &mut R) -> usize {
        let u: f64 = rng.random();
        let mut cumulative = 0.0;
        let probabilities = self.probabilities(episode);
        for (i, p) in probabilities.iter().enumerate() {
            cumulative += p;
            if u < cumulative {
                return i + 1;
            }
        }
        self.tree.height()
    }
}

impl BlockSchedule for LayerRelease {
    fn block(
        &mut self,
        episode: usize,
        _iteration: usize,
        _parameter_dim: usize,
        rng: &mut dyn RngCore,
    ) -> Range<usize> {
        let layer = self.draw(episode, rng);
        self.tree.layer_range(layer)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn probabilities_follow_eq_25() {
        let schedule = LayerRelease::paper(9);
        // At l = K0 + mu_3 = 59 the third layer is the mode, and the neighbours get
        // exp(-20^2 / (2 20^2)) = exp(-1/2) of its weight, the outer ones exp(-2).
        let p = schedule.probabilities(59);
        let z = 1.0 + 2.0 * (-0.5f64).exp() + 2.0 * (-2.0f64).exp();
        let expected = [
            (-2.0f64).exp() / z,
            (-0.5f64).exp() / z,
            1.0 / z,
            (-0.5f64).exp() / z,
            (-2.0f64).exp() / z,
        ];
        for (a, b) in p.iter().zip(expected) {
            assert!((a - b).abs() < 1e-12);
        }
        // Early on layer 1 dominates, late layer 5; far away the shift avoids 0 / 0.
        assert!(schedule.probabilities(9)[0] > 0.6);
        // At l = 99, l - K0 = mu_5: p_5 = 1 / (1 + e^-0.5 + e^-2 + e^-4.5 + e^-8) = 0.5703.
        assert!((schedule.probabilities(99)[4] - 0.5703).abs() < 1e-3);
        let far = schedule.probabilities(100_000);
        assert!((far.iter().sum::<f64>() - 1.0).abs() < 1e-12 && far[4] > 0.999);
    }

    #[test]
    fn draws_match_the_probabilities() {
        // 50,000 draws: each frequency has standard error below 0.0023; tolerance 0.012.
        let mut schedule = LayerRelease::paper(9);
        let mut rng = ChaCha8Rng::seed_from_u64(21);
        let mut counts = [0usize; 5];
        let n = 50_000;
        for _ in 0..n {
            let block = schedule.block(40, 0, 62, &mut rng);
            counts[schedule.tree().layer_of(&block).unwrap() - 1] += 1;
        }
        for (count, p) in counts.iter().zip(schedule.probabilities(40)) {
            assert!((*count as f64 / n as f64 - p).abs() < 0.012);
        }
    }

    #[test]
    fn invalid_schedules_are_refused() {
        let tree = BinaryTree::new(3).unwrap();
        assert!(matches!(
            LayerRelease::new(tree, 0, vec![1.0, 2.0], 1.0),
            Err(ReleaseError::MeanCount {
                height: 3,
                found: 2
            })
        ));
        assert!(matches!(
            LayerRelease::new(tree, 0, vec![1.0, f64::NAN, 2.0], 1.0),
            Err(ReleaseError::NonFiniteMean { layer: 2, .. })
        ));
        assert!(matches!(
            LayerRelease::new(tree, 0, vec![1.0, 2.0, 3.0], 0.0),
            Err(ReleaseError::InvalidSpread { .. })
        ));
        assert!(LayerRelease::new(tree, 0, vec![1.0, 2.0, 3.0], 5.0).is_ok());
    }
}
