//! The [`Policy`] trait: a stochastic policy over discrete or continuous actions,
//! parameterised by a vector theta.

use std::ops::Range;

use rand::Rng;

use crate::{Action, NacError};

/// A parametric family of stochastic policies pi_theta(a | s), over the discrete actions
/// `0..action_count()` ([`Policy::Action`] = `usize`) or over real action vectors of length
/// `action_count()` (`Vec<f64>`, where pi is a density), together with the state features
/// psi(s) of the critic's value part.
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

    /// What the policy chooses: `usize` for discrete actions, `Vec<f64>` for continuous ones.
    type Action: Action;

    /// The number of discrete actions (actions are `0..action_count()`), or the length of a
    /// continuous action vector.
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

    /// log pi_theta(a | s) for the encoded state (a log-density for continuous actions). May
    /// be `-inf` when the action is impossible.
    fn log_probability(&self, theta: &[f64], encoding: &[f64], action: &Self::Action) -> f64;

    /// Writes the compatible features d log pi_theta(a | s) / d theta_j for j in `block`
    /// into `features` (length `block.len()`) and returns log pi_theta(a | s).
    ///
    /// These are the advantage features of off-policy LSTD-Q(lambda) (Algorithm 2, line 18);
    /// the critic's coefficients on them are the natural gradient eta (line 30).
    fn compatible_features(
        &self,
        theta: &[f64],
        encoding: &[f64],
        action: &Self::Action,
        block: Range<usize>,
        features: &mut [f64],
    ) -> f64;

    /// [`Policy::log_probability`] for inputs that come from outside a learner: theta must
    /// have [`Policy::parameter_dim`] finite entries, the encoding [`Policy::encoding_dim`]
    /// finite entries and the action must belong to the policy ([`Action::check`]); otherwise
    /// [`NacError::PolicyCall`], [`NacError::NonFiniteTheta`],
    /// [`NacError::NonFiniteFeature`] or [`NacError::PolicyAction`]. A result that is NaN,
    /// or positive for a discrete action (theta x encoding overflowed), or +inf for a density,
    /// is [`NacError::PolicyValue`]; -inf (probability zero) is returned as it is.
    /// The unchecked method is what the learners call, after checking theta once.
    fn checked_log_probability(
        &self,
        theta: &[f64],
        encoding: &[f64],
        action: &Self::Action,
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
        action: &Self::Action,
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
                action: action.describe(),
                value: f64::NAN,
            });
        }
        check_value(action, log_probability)
    }

    /// Draws an action a ~ pi_theta(. | s) (Algorithm 2, line 6). A discrete policy may
    /// implement it with [`sample_discrete`].
    fn sample<R: Rng + ?Sized>(&self, theta: &[f64], encoding: &[f64], rng: &mut R)
    -> Self::Action;

    /// log pi_theta(a_t | s_t) for a whole trajectory: `encodings` is T x
    /// [`Policy::encoding_dim`] row by row, `actions` and `log_probabilities` have length T.
    ///
    /// The default loops over [`Policy::log_probability`]; implementations with per-theta
    /// precomputation (the tree's effective coefficients, eq. 32) override it.
    fn log_probabilities(
        &self,
        theta: &[f64],
        encodings: &[f64],
        actions: &[Self::Action],
        log_probabilities: &mut [f64],
    ) {
        let e = self.encoding_dim();
        for (t, (action, out)) in actions.iter().zip(log_probabilities.iter_mut()).enumerate() {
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
        actions: &[Self::Action],
        block: Range<usize>,
        features: &mut [f64],
        log_probabilities: &mut [f64],
    ) {
        let e = self.encoding_dim();
        let m = block.len();
        for (t, (action, out)) in actions.iter().zip(log_probabilities.iter_mut()).enumerate() {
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

/// Draws a ~ pi_theta(. | s) over the discrete actions `0..policy.action_count()` by
/// inverting the cumulative distribution of [`Policy::log_probability`] with one uniform
/// draw: the [`Policy::sample`] of a discrete policy that has nothing faster.
///
/// theta and the encoding must be finite (the learners check theta once); with a NaN among
/// them the draw is not a draw from any distribution.
pub fn sample_discrete<P, R>(policy: &P, theta: &[f64], encoding: &[f64], rng: &mut R) -> usize
where
    P: Policy<Action = usize> + ?Sized,
    R: Rng + ?Sized,
{
    let u: f64 = rng.random();
    let mut cumulative = 0.0;
    let last = policy.action_count().saturating_sub(1);
    for action in 0..last {
        cumulative += policy.log_probability(theta, encoding, &action).exp();
        if u < cumulative {
            return action;
        }
    }
    last
}

/// A log-probability must be a number <= 0 for a discrete action, a number below +inf for a
/// density; -inf (probability zero) is allowed, as [`Policy::log_probability`] documents.
fn check_value<A: Action>(action: &A, value: f64) -> Result<f64, NacError> {
    let too_large = if A::DISCRETE {
        value > 0.0
    } else {
        value == f64::INFINITY
    };
    if value.is_nan() || too_large {
        Err(NacError::PolicyValue {
            action: action.describe(),
            value,
        })
    } else {
        Ok(value)
    }
}

/// The checks of [`Policy::checked_log_probability`].
fn check_call<P: Policy + ?Sized>(
    policy: &P,
    theta: &[f64],
    encoding: &[f64],
    action: &P::Action,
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
    action
        .check(policy.action_count())
        .map_err(|reason| NacError::PolicyAction { reason })?;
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
