//! The [`Policy`] trait: a stochastic policy over a discrete action set, parameterised by a
//! vector theta.

use std::ops::Range;

use rand::Rng;

/// A parametric family of stochastic policies pi_theta(a | s) over the actions
/// `0..action_count()`, together with the state features psi(s) of the critic's value part.
///
/// The policy does not own its parameters: every method takes theta, so the same family
/// evaluates the target policy pi_theta and a behaviour policy b = pi_Xi (eq. 21).
///
/// Observations are first *encoded* into a fixed-length vector of theta-independent numbers
/// (for the CPG policy: cos(Lambda - 1.5) and the Gaussian basis values). The trajectory store
/// keeps encodings, so recomputing rho and the compatible features at a new theta (Algorithm 2,
/// lines 15-18) costs no basis evaluations.
///
/// Methods are called with slices of the documented lengths; a wrong length is a programmer
/// error inside the learner and may panic. The learner checks theta's length once, at
/// construction.
pub trait Policy {
    /// What the environment hands the policy at each step.
    type Observation;

    /// The number of discrete actions; actions are `0..action_count()`.
    fn action_count(&self) -> usize;

    /// The length of theta.
    fn parameter_dim(&self) -> usize;

    /// The length of an encoded observation.
    fn encoding_dim(&self) -> usize;

    /// The number p of state features psi(s) in the critic's value part.
    fn value_dim(&self) -> usize;

    /// Writes the theta-independent encoding of `observation` into `encoding`
    /// (length [`Policy::encoding_dim`]).
    fn encode(&self, observation: &Self::Observation, encoding: &mut [f64]);

    /// Writes the value features psi(s) (length [`Policy::value_dim`]); the critic approximates
    /// V(s) by psi(s)' v (section 2.4).
    fn value_features(&self, observation: &Self::Observation, features: &mut [f64]);

    /// log pi_theta(a | s) for the encoded state. May be `-inf` when the action is impossible.
    fn log_probability(&self, theta: &[f64], encoding: &[f64], action: usize) -> f64;

    /// Writes the compatible features d log pi_theta(a | s) / d theta_j for j in `block`
    /// into `features` (length `block.len()`) and returns log pi_theta(a | s).
    ///
    /// These are the advantage features of off-policy LSTD-Q(lambda) (Algorithm 2, line 18);
    /// the critic's coefficients on them are the natural gradient eta (line 30).
    fn compatible_features(
        &self,
        theta: &[f64],
        encoding: &[f64],
        action: usize,
        block: Range<usize>,
        features: &mut [f64],
    ) -> f64;

    /// Draws an action a ~ pi_theta(. | s) (Algorithm 2, line 6). The default inverts the
    /// cumulative distribution of [`Policy::log_probability`] with one uniform draw.
    fn sample<R: Rng + ?Sized>(&self, theta: &[f64], encoding: &[f64], rng: &mut R) -> usize {
        let u: f64 = rng.random();
        let mut cumulative = 0.0;
        let last = self.action_count().saturating_sub(1);
        for action in 0..last {
            cumulative += self.log_probability(theta, encoding, action).exp();
            if u < cumulative {
                return action;
            }
        }
        last
    }

    /// log pi_theta(a_t | s_t) for a whole trajectory: `encodings` is T x
    /// [`Policy::encoding_dim`] row by row, `actions` and `log_probabilities` have length T.
    ///
    /// The default loops over [`Policy::log_probability`]; implementations with per-theta
    /// precomputation (the tree's effective coefficients, eq. 32) override it.
    fn log_probabilities(
        &self,
        theta: &[f64],
        encodings: &[f64],
        actions: &[usize],
        log_probabilities: &mut [f64],
    ) {
        let e = self.encoding_dim();
        for (t, (&action, out)) in actions.iter().zip(log_probabilities.iter_mut()).enumerate() {
            *out = self.log_probability(theta, &encodings[t * e..(t + 1) * e], action);
        }
    }

    /// Compatible features for a whole trajectory: writes T x `block.len()` features row by
    /// row into `features` and log pi_theta(a_t | s_t) into `log_probabilities`.
    /// This is the recomputation of Algorithm 2, lines 15-18.
    fn compatible_features_batch(
        &self,
        theta: &[f64],
        encodings: &[f64],
        actions: &[usize],
        block: Range<usize>,
        features: &mut [f64],
        log_probabilities: &mut [f64],
    ) {
        let e = self.encoding_dim();
        let m = block.len();
        for (t, (&action, out)) in actions.iter().zip(log_probabilities.iter_mut()).enumerate() {
            *out = self.compatible_features(
                theta,
                &encodings[t * e..(t + 1) * e],
                action,
                block.clone(),
                &mut features[t * m..(t + 1) * m],
            );
        }
    }
}

/// ln(1 + e^x) without overflow or loss of precision for large |x|.
pub fn softplus(x: f64) -> f64 {
    if x > 0.0 {
        x + (-x).exp().ln_1p()
    } else {
        x.exp().ln_1p()
    }
}

/// The logistic function 1 / (1 + e^-x), computed without overflow.
pub fn logistic(x: f64) -> f64 {
    if x >= 0.0 {
        1.0 / (1.0 + (-x).exp())
    } else {
        let e = x.exp();
        e / (1.0 + e)
    }
}
