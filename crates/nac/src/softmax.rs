//! A linear softmax policy over discrete actions, for tasks with feature-vector observations.

use std::ops::Range;

use crate::Policy;

/// pi_theta(a | x) = exp(theta_a' x) / sum_b exp(theta_b' x) over `actions` actions and
/// observations x in R^`features`, with the last action as reference (theta_{A-1} = 0), so
/// that theta has (A - 1) x features entries, action a's row at `a * features`. Fixing the
/// reference removes the direction along which all logits shift together, which would make
/// the Fisher matrix (and the critic's A) singular.
///
/// Compatible features: d log pi(b | x) / d theta_{a,j} = (1[a = b] - pi(a | x)) x_j.
/// The value features psi(s) are the observation x itself.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LinearSoftmax {
    actions: usize,
    features: usize,
}

impl LinearSoftmax {
    /// A softmax over `actions` >= 2 actions of `features` >= 1 features; smaller values are
    /// raised to these minimums.
    pub fn new(actions: usize, features: usize) -> Self {
        Self {
            actions: actions.max(2),
            features: features.max(1),
        }
    }

    fn logit(&self, theta: &[f64], x: &[f64], action: usize) -> f64 {
        if action + 1 == self.actions {
            return 0.0;
        }
        let row = &theta[action * self.features..(action + 1) * self.features];
        row.iter().zip(x).map(|(t, v)| t * v).sum()
    }

    /// log sum_b exp(logit_b), shifted by the largest logit.
    fn log_normaliser(&self, theta: &[f64], x: &[f64]) -> f64 {
        let max = (0..self.actions)
            .map(|a| self.logit(theta, x, a))
            .fold(f64::NEG_INFINITY, f64::max);
        let sum: f64 = (0..self.actions)
            .map(|a| (self.logit(theta, x, a) - max).exp())
            .sum();
        max + sum.ln()
    }
}

impl Policy for LinearSoftmax {
    type Observation = Vec<f64>;

    fn action_count(&self) -> usize {
        self.actions
    }

    fn parameter_dim(&self) -> usize {
        (self.actions - 1) * self.features
    }

    fn encoding_dim(&self) -> usize {
        self.features
    }

    fn value_dim(&self) -> usize {
        self.features
    }

    fn encode(&self, observation: &Vec<f64>, encoding: &mut [f64]) {
        encoding.copy_from_slice(&observation[..self.features]);
    }

    fn value_features(&self, observation: &Vec<f64>, features: &mut [f64]) {
        features.copy_from_slice(&observation[..self.features]);
    }

    fn log_probability(&self, theta: &[f64], encoding: &[f64], action: usize) -> f64 {
        self.logit(theta, encoding, action) - self.log_normaliser(theta, encoding)
    }

    fn compatible_features(
        &self,
        theta: &[f64],
        encoding: &[f64],
        action: usize,
        block: Range<usize>,
        out: &mut [f64],
    ) -> f64 {
        let log_z = self.log_normaliser(theta, encoding);
        for (slot, j) in out.iter_mut().zip(block) {
            let (a, feature) = (j / self.features, j % self.features);
            let pi_a = (self.logit(theta, encoding, a) - log_z).exp();
            let indicator = if a == action { 1.0 } else { 0.0 };
            *slot = (indicator - pi_a) * encoding[feature];
        }
        self.logit(theta, encoding, action) - log_z
    }
}
