//! The [`Policy`] trait: a stochastic policy over a discrete action set, parameterised by a
//! vector theta.

use std::ops::Range;

use rand::Rng;

use crate::NacError;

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

    /// Checks that `observation` can be encoded (for example, that it is long enough); the
    /// learners call it on every observation before [`Policy::encode`] and
    /// [`Policy::value_features`], and turn an `Err(reason)` into
    /// [`NacError::InvalidObservation`](crate::NacError::InvalidObservation). The default
    /// accepts everything, which is right when the observation type fixes its own shape.
    fn check_observation(&self, observation: &Self::Observation) -> Result<(), String> {
        let _ = observation;
        Ok(())
    }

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

    /// [`Policy::log_probability`] for inputs that come from outside a learner: theta must
    /// have [`Policy::parameter_dim`] finite entries, the encoding [`Policy::encoding_dim`]
    /// finite entries and the action must be below [`Policy::action_count`]; otherwise
    /// [`NacError::PolicyCall`], [`NacError::NonFiniteTheta`] or
    /// [`NacError::NonFiniteFeature`]. A result that is NaN or positive (theta x encoding
    /// overflowed) is [`NacError::PolicyValue`]; -inf (probability zero) is returned as it is.
    /// The unchecked method is what the learners call, after checking theta once.
    fn checked_log_probability(
        &self,
        theta: &[f64],
        encoding: &[f64],
        action: usize,
    ) -> Result<f64, NacError> {
        check_call(self, theta, encoding, action)?;
        check_value(action, self.log_probability(theta, encoding, action))
    }

    /// [`Policy::compatible_features`] with the checks of [`Policy::checked_log_probability`],
    /// and `block` inside the parameters with `features` of its length.
    fn checked_compatible_features(
        &self,
        theta: &[f64],
        encoding: &[f64],
        action: usize,
        block: Range<usize>,
        features: &mut [f64],
    ) -> Result<f64, NacError> {
        check_call(self, theta, encoding, action)?;
        let n = self.parameter_dim();
        if block.start >= block.end || block.end > n {
            return Err(NacError::InvalidBlock {
                start: block.start,
                end: block.end,
                parameter_dim: n,
            });
        }
        if features.len() != block.len() {
            return Err(NacError::PolicyCall {
                what: "the length of the feature buffer",
                expected: block.len(),
                found: features.len(),
            });
        }
        let log_probability = self.compatible_features(theta, encoding, action, block, features);
        if features.iter().any(|f| !f.is_finite()) {
            return Err(NacError::PolicyValue {
                action,
                value: f64::NAN,
            });
        }
        check_value(action, log_probability)
    }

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

/// A log-probability must be a number <= 0; -inf (probability zero) is allowed, as
/// [`Policy::log_probability`] documents.
fn check_value(action: usize, value: f64) -> Result<f64, NacError> {
    if value.is_nan() || value > 0.0 {
        Err(NacError::PolicyValue { action, value })
    } else {
        Ok(value)
    }
}

/// The checks of [`Policy::checked_log_probability`].
fn check_call<P: Policy + ?Sized>(
    policy: &P,
    theta: &[f64],
    encoding: &[f64],
    action: usize,
) -> Result<(), NacError> {
    let expect = |what, expected: usize, found: usize| {
        if expected == found {
            Ok(())
        } else {
            Err(NacError::PolicyCall {
                what,
                expected,
                found,
            })
        }
    };
    expect("the length of theta", policy.parameter_dim(), theta.len())?;
    expect(
        "the length of the encoding",
        policy.encoding_dim(),
        encoding.len(),
    )?;
    if action >= policy.action_count() {
        return Err(NacError::PolicyCall {
            what: "an action (the bound is the action count)",
            expected: policy.action_count(),
            found: action,
        });
    }
    if let Some(index) = theta.iter().position(|t| !t.is_finite()) {
        return Err(NacError::NonFiniteTheta {
            index,
            value: theta[index],
        });
    }
    if encoding.iter().any(|v| !v.is_finite()) {
        return Err(NacError::NonFiniteFeature {
            episode: 0,
            step: 0,
            what: "encoding handed to the policy",
        });
    }
    Ok(())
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
