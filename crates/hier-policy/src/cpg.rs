//! The CPG impulse policy of section 4 (eq. 28-30, 33): a Bernoulli choice between the
//! constant CPG input omega_0 (action [`NO_IMPULSE`]) and the impulse omega_0 + Delta omega
//! (action [`IMPULSE`]), with
//!
//! p = 1 / (1 + exp(-Psi^0 cos(Lambda - 1.5) + 10))                                  (eq. 29)
//!
//! and three parameterisations of Psi^0: the flat four-parameter form of eq. 30
//! ([`FlatCpgPolicy::four`]), the flat 32-parameter form of eq. 33
//! ([`FlatCpgPolicy::thirty_two`]) and the hierarchical binary tree of eq. 31-32
//! ([`HierarchicalCpgPolicy`](crate::HierarchicalCpgPolicy)).

use std::f64::consts::TAU;
use std::ops::Range;

use nac::{Policy, logistic, softplus};
use rand::Rng;

use crate::PolicyError;
use crate::error::{check_finite, check_length, finite_result};
use crate::gaussians::{EIGHT, LEAVES, write_eight_basis, write_leaf_basis};

/// The paper's initial example parameters theta^b of section 4.2 (eq. 30 form): the robot soon
/// hits the wall and gets stuck (Fig. 3a).
pub const THETA_BEFORE: [f64; 4] = [-7.52, -4.75, -1.68, -5.46];
/// The paper's learned parameters theta^a of section 4.2 (eq. 30 form): the robot passes
/// through the crank course repeatedly (Fig. 3b).
pub const THETA_AFTER: [f64; 4] = [-33.52, -5.64, -18.45, -6.06];

/// The action "no impulse": the CPG input is omega_0 (a = 0 in eq. 28).
pub const NO_IMPULSE: usize = 0;
/// The action "impulse": the CPG input is omega_0 + Delta omega (a = 1 in eq. 28).
pub const IMPULSE: usize = 1;
/// The CPG phase at which an impulse has most effect, 1.5 in eq. 29.
pub const PHASE_OFFSET: f64 = 1.5;
/// The bias 10 in eq. 29 that keeps impulses rare unless |Psi^0| is large.
pub const LOGIT_BIAS: f64 = 10.0;
/// The largest |Lambda| and |nu| the policies accept, 2 pi 1e9 rad (a billion turns). Below it
/// f64 keeps the sum Lambda - 1.5 of eq. 29 to 5e-7 rad, and the reduction of nu into
/// [0, 2 pi) against f64's 2 pi (short of the true 2 pi by 2.4e-16) drifts by at most 2.4e-7
/// rad; beyond it both are rounding noise (at Lambda = 1e300 the offset 1.5 is lost entirely).
pub const MAX_ANGLE: f64 = TAU * 1e9;

/// What the CPG policy observes: the state s = [Lambda, d, nu]' of the CPG-coupled system
/// (section 4.1).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CpgObservation {
    /// The CPG phase Lambda (radians, any real number; only cos(Lambda - 1.5) is used).
    pub lambda: f64,
    /// The distance d from the sensor point to the nearest wall (metres).
    pub d: f64,
    /// The angle nu from the direction of travel to the nearest wall, anticlockwise, in
    /// [0, 2 pi); values outside are reduced into that range.
    pub nu: f64,
}

impl CpgObservation {
    /// `Ok` when Lambda, d and nu are finite and |Lambda|, |nu| are at most [`MAX_ANGLE`];
    /// [`PolicyError::InvalidObservation`] names the first number that is not.
    pub fn validate(&self) -> Result<(), PolicyError> {
        for (name, value) in [("Lambda", self.lambda), ("d", self.d), ("nu", self.nu)] {
            if !value.is_finite() {
                return Err(PolicyError::InvalidObservation {
                    name,
                    value,
                    reason: "is not finite",
                });
            }
        }
        for (name, value) in [("Lambda", self.lambda), ("nu", self.nu)] {
            if value.abs() > MAX_ANGLE {
                return Err(PolicyError::InvalidObservation {
                    name,
                    value,
                    reason: "exceeds MAX_ANGLE (2 pi 1e9 rad) in magnitude, where f64 rounds the angles of eq. 29 and the Gaussian basis away",
                });
            }
        }
        Ok(())
    }

    /// [`CpgObservation::validate`] with the reason as text: the form
    /// `nac::Policy::check_observation` returns, so that the policies refuse through it what
    /// they cannot encode instead of encoding it as NaN.
    pub fn check(&self) -> Result<(), String> {
        self.validate().map_err(|e| e.to_string())
    }
}

/// The logit u = Psi^0 cos(Lambda - 1.5) - 10 of eq. 29, so that p = 1 / (1 + e^-u).
///
/// Unchecked, for the per-step paths: a non-finite Psi^0 or Lambda gives NaN (an infinite
/// Psi^0 where cos(Lambda - 1.5) = 0 too); [`checked_impulse_probability`] refuses them.
pub fn impulse_logit(psi0: f64, lambda: f64) -> f64 {
    psi0 * (lambda - PHASE_OFFSET).cos() - LOGIT_BIAS
}

/// The impulse probability p of eq. 29.
///
/// Unchecked, for the per-step paths (a replay draws from it at every control step): NaN for
/// the inputs [`impulse_logit`] turns into NaN; [`checked_impulse_probability`] refuses them.
pub fn impulse_probability(psi0: f64, lambda: f64) -> f64 {
    logistic(impulse_logit(psi0, lambda))
}

/// [`impulse_probability`] with its inputs checked: Psi^0 finite
/// ([`PolicyError::NonFinite`]), Lambda finite and at most [`MAX_ANGLE`] in magnitude
/// ([`PolicyError::InvalidObservation`]). Then p is a number in [0, 1].
pub fn checked_impulse_probability(psi0: f64, lambda: f64) -> Result<f64, PolicyError> {
    check_finite("Psi^0", &[psi0])?;
    CpgObservation {
        lambda,
        ..CpgObservation::default()
    }
    .validate()?;
    Ok(impulse_probability(psi0, lambda))
}

/// log of eq. 28, Bi(1, p) at `action`, from the logit u: log p = -softplus(-u) and
/// log(1 - p) = -softplus(u), both exact for large |u|.
pub(crate) fn bernoulli_log_probability(logit: f64, action: usize) -> f64 {
    match action {
        IMPULSE => -softplus(-logit),
        NO_IMPULSE => -softplus(logit),
        // Outside the action set {0, 1}: probability zero, as the `Policy` trait asks.
        _ => f64::NEG_INFINITY,
    }
}

/// (d log Bi(1, p)(a) / d u, log Bi(1, p)(a)) = (a - p, log p or log(1 - p)) with one
/// exponential: bit for bit the values of [`bernoulli_score`] and
/// [`bernoulli_log_probability`], which use two.
pub(crate) fn bernoulli_score_and_log_probability(logit: f64, action: usize) -> (f64, f64) {
    // e = exp(-|u|); p = 1 / (1 + e) for u >= 0 and e / (1 + e) for u < 0, as `logistic`;
    // softplus(-u) and softplus(u) as `softplus` computes them.
    let (p, softplus_minus, softplus_plus) = if logit >= 0.0 {
        let e = (-logit).exp();
        let l = e.ln_1p();
        (1.0 / (1.0 + e), l, logit + l)
    } else {
        let e = logit.exp();
        let l = e.ln_1p();
        (e / (1.0 + e), -logit + l, l)
    };
    if action == IMPULSE {
        (1.0 - p, -softplus_minus)
    } else {
        (-p, -softplus_plus)
    }
}

/// Steps per chunk of the hierarchical batch path: their logits first, then the exponentials
/// and logarithms of all of them in one tight loop (the calls of neighbouring steps overlap
/// there, where between two steps' 32 features each would wait for the last), then their
/// features. (The flat policy's four features leave no such wait: chunking it measured no
/// faster.)
pub(crate) const CHUNK: usize = 64;

/// [`bernoulli_score_and_log_probability`] for a chunk of steps: the scores into `scores`,
/// log pi into `log_probabilities` (all three slices as long as `logits`).
pub(crate) fn bernoulli_chunk(
    logits: &[f64],
    actions: &[usize],
    scores: &mut [f64],
    log_probabilities: &mut [f64],
) {
    for (((&logit, &action), score), log_probability) in logits
        .iter()
        .zip(actions)
        .zip(scores.iter_mut())
        .zip(log_probabilities.iter_mut())
    {
        (*score, *log_probability) = bernoulli_score_and_log_probability(logit, action);
    }
}

/// d log Bi(1, p)(a) / d u = a - p (the reference for the combined function).
#[cfg(test)]
pub(crate) fn bernoulli_score(logit: f64, action: usize) -> f64 {
    let a = if action == IMPULSE { 1.0 } else { 0.0 };
    a - logistic(logit)
}

/// Which flat basis a [`FlatCpgPolicy`] uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FlatBasis {
    /// Eq. 30: Psi^0 = sum_{i=1}^4 theta_i (psi_i - psi_{i+4}) over the eight Gaussians of
    /// section 4.1; value basis f_i = psi_i + psi_{i+4}, i = 1..4.
    Four,
    /// Eq. 33: Psi^0 = sum_{i=1}^{32} theta_i Psi^5_i over the 32 leaf Gaussians of Table 3;
    /// value basis the same 32 leaves.
    ThirtyTwo,
}

/// The CPG impulse policy with Psi^0 linear in theta (eq. 30 or eq. 33).
///
/// Encoding: `[cos(Lambda - 1.5), x_1, ..., x_m]` where x = d Psi^0 / d theta
/// (x_i = psi_i - psi_{i+4} for eq. 30, x_i = Psi^5_i for eq. 33). Compatible features:
/// d log pi / d theta_i = (a - p) x_i cos(Lambda - 1.5) (section 4.1).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FlatCpgPolicy {
    basis: FlatBasis,
}

impl FlatCpgPolicy {
    /// The four-parameter policy of eq. 30 with the eight Gaussians of section 4.1.
    pub fn four() -> Self {
        Self {
            basis: FlatBasis::Four,
        }
    }

    /// The 32-parameter policy of eq. 33 with the leaf Gaussians of Table 3.
    pub fn thirty_two() -> Self {
        Self {
            basis: FlatBasis::ThirtyTwo,
        }
    }

    /// Which basis this policy uses.
    pub fn basis(&self) -> FlatBasis {
        self.basis
    }

    /// Psi^0 at `observation` (eq. 30 or eq. 33).
    ///
    /// Unchecked beyond theta's length, for callers that checked theta once (a replay calls
    /// it at every control step): a non-finite theta or observation gives NaN.
    /// [`FlatCpgPolicy::checked_psi0`] refuses those.
    ///
    /// # Panics
    ///
    /// When theta does not have the policy's 4 or 32 parameters (it read part of theta).
    pub fn psi0(&self, theta: &[f64], observation: &CpgObservation) -> f64 {
        self.check_theta_length(theta);
        self.psi0_unchecked(theta, observation)
    }

    /// [`FlatCpgPolicy::psi0`] with every check: theta's length ([`PolicyError::Length`]),
    /// finite parameters ([`PolicyError::NonFinite`]), the observation
    /// ([`CpgObservation::validate`]) and a finite result ([`PolicyError::Overflow`]). The
    /// basis values are at most 1 in magnitude and sum to at most 1, so |Psi^0| <= max
    /// |theta_i| up to rounding, and only parameters within rounding of `f64::MAX` overflow.
    pub fn checked_psi0(
        &self,
        theta: &[f64],
        observation: &CpgObservation,
    ) -> Result<f64, PolicyError> {
        check_length("theta", self.dim(), theta.len())?;
        check_finite("theta", theta)?;
        observation.validate()?;
        finite_result("Psi^0", self.psi0_unchecked(theta, observation))
    }

    fn psi0_unchecked(&self, theta: &[f64], observation: &CpgObservation) -> f64 {
        let mut encoding = [0.0; 1 + LEAVES];
        let e = self.encoding_dim();
        self.encode(observation, &mut encoding[..e]);
        dot(theta, &encoding[1..e])
    }

    /// The impulse probability p of eq. 29 at `observation`.
    ///
    /// Unchecked as [`FlatCpgPolicy::psi0`] is; [`FlatCpgPolicy::checked_impulse_probability`]
    /// is the checked twin.
    ///
    /// # Panics
    ///
    /// When theta does not have the policy's 4 or 32 parameters.
    pub fn impulse_probability(&self, theta: &[f64], observation: &CpgObservation) -> f64 {
        impulse_probability(self.psi0(theta, observation), observation.lambda)
    }

    /// [`FlatCpgPolicy::impulse_probability`] with the checks of
    /// [`FlatCpgPolicy::checked_psi0`]: then p is a number in [0, 1].
    pub fn checked_impulse_probability(
        &self,
        theta: &[f64],
        observation: &CpgObservation,
    ) -> Result<f64, PolicyError> {
        let psi0 = self.checked_psi0(theta, observation)?;
        Ok(impulse_probability(psi0, observation.lambda))
    }

    fn check_theta_length(&self, theta: &[f64]) {
        assert!(
            theta.len() == self.dim(),
            "FlatCpgPolicy called with theta of length {}, but it has {} parameters",
            theta.len(),
            self.dim()
        );
    }

    /// The unchecked trait methods' contract: a theta or an encoding of another length is a
    /// programmer error (the learners check theta once; outside callers use
    /// `Policy::checked_log_probability`), refused loudly instead of read partially.
    fn check_lengths(&self, theta: &[f64], encoding: &[f64]) {
        assert!(
            theta.len() == self.dim() && encoding.len() == 1 + self.dim(),
            "FlatCpgPolicy called with theta of length {} and an encoding of length {}, but it has {} parameters and encodings of length {}",
            theta.len(),
            encoding.len(),
            self.dim(),
            1 + self.dim()
        );
    }

    /// The buffer of [`Policy::encode`] or [`Policy::value_features`]: exactly as long as the
    /// trait says, so that nothing of it is left as it was.
    fn check_buffer(&self, what: &str, expected: usize, found: usize) {
        assert!(
            expected == found,
            "FlatCpgPolicy::{what} called with a buffer of length {found}, but it writes {expected} numbers"
        );
    }

    /// A block of parameters and its feature buffer, for the compatible features.
    fn check_block(&self, block: &Range<usize>, features: usize) {
        assert!(
            block.start <= block.end && block.end <= self.dim() && features == block.len(),
            "FlatCpgPolicy::compatible_features called with block {block:?} and {features} feature slots, but it has {} parameters",
            self.dim()
        );
    }

    fn dim(&self) -> usize {
        match self.basis {
            FlatBasis::Four => 4,
            FlatBasis::ThirtyTwo => LEAVES,
        }
    }
}

/// The `nac::Policy` methods are the learners' unchecked fast path: they are called with the
/// lengths the learner checked once, at construction.
///
/// # Panics
///
/// Every method that takes theta, an encoding or a buffer panics with a message when one of
/// them does not have the length the trait documents (parameter_dim, encoding_dim,
/// value_dim, `block.len()`), or when `block` is not inside the parameters, instead of
/// reading or writing part of it. The checked twins, `Policy::checked_log_probability` and
/// `Policy::checked_compatible_features`, return `nac::NacError` instead; a non-finite
/// observation, which [`Policy::check_observation`] refuses, encodes to NaN.
impl Policy for FlatCpgPolicy {
    type Observation = CpgObservation;
    type Action = usize;

    fn action_count(&self) -> usize {
        2
    }

    fn parameter_dim(&self) -> usize {
        self.dim()
    }

    fn encoding_dim(&self) -> usize {
        1 + self.dim()
    }

    fn value_dim(&self) -> usize {
        self.dim()
    }

    fn check_observation(&self, observation: &CpgObservation) -> Result<(), String> {
        observation.check()
    }

    fn encode(&self, observation: &CpgObservation, encoding: &mut [f64]) {
        self.check_buffer("encode", 1 + self.dim(), encoding.len());
        encoding[0] = (observation.lambda - PHASE_OFFSET).cos();
        match self.basis {
            FlatBasis::Four => {
                let mut psi = [0.0; EIGHT];
                write_eight_basis(observation.d, observation.nu, &mut psi);
                for i in 0..4 {
                    encoding[1 + i] = psi[i] - psi[i + 4];
                }
            }
            FlatBasis::ThirtyTwo => {
                let mut psi = [0.0; LEAVES];
                write_leaf_basis(observation.d, observation.nu, &mut psi);
                encoding[1..1 + LEAVES].copy_from_slice(&psi);
            }
        }
    }

    fn value_features(&self, observation: &CpgObservation, features: &mut [f64]) {
        self.check_buffer("value_features", self.dim(), features.len());
        match self.basis {
            FlatBasis::Four => {
                let mut psi = [0.0; EIGHT];
                write_eight_basis(observation.d, observation.nu, &mut psi);
                for i in 0..4 {
                    features[i] = psi[i] + psi[i + 4];
                }
            }
            FlatBasis::ThirtyTwo => {
                let mut psi = [0.0; LEAVES];
                write_leaf_basis(observation.d, observation.nu, &mut psi);
                features[..LEAVES].copy_from_slice(&psi);
            }
        }
    }

    fn log_probability(&self, theta: &[f64], encoding: &[f64], action: &usize) -> f64 {
        let action = *action;
        self.check_lengths(theta, encoding);
        let logit = encoding[0] * dot(theta, &encoding[1..]) - LOGIT_BIAS;
        bernoulli_log_probability(logit, action)
    }

    fn compatible_features(
        &self,
        theta: &[f64],
        encoding: &[f64],
        action: &usize,
        block: Range<usize>,
        features: &mut [f64],
    ) -> f64 {
        let action = *action;
        self.check_lengths(theta, encoding);
        self.check_block(&block, features.len());
        let cos_phase = encoding[0];
        let logit = cos_phase * dot(theta, &encoding[1..]) - LOGIT_BIAS;
        let (score, log_probability) = bernoulli_score_and_log_probability(logit, action);
        let scale = score * cos_phase;
        for (out, x) in features
            .iter_mut()
            .zip(&encoding[1 + block.start..1 + block.end])
        {
            *out = scale * x;
        }
        log_probability
    }

    /// The per-step [`Policy::compatible_features`] over a whole trajectory, with the length
    /// checks done once and the same arithmetic per step (bit for bit the same values).
    fn compatible_features_batch(
        &self,
        theta: &[f64],
        encodings: &[f64],
        actions: &[usize],
        block: Range<usize>,
        features: &mut [f64],
        log_probabilities: &mut [f64],
    ) {
        let n = self.dim();
        let e = 1 + n;
        let m = block.len();
        assert!(
            theta.len() == n
                && encodings.len() == actions.len() * e
                && features.len() == actions.len() * m
                && log_probabilities.len() == actions.len()
                && block.start <= block.end
                && block.end <= n,
            "FlatCpgPolicy::compatible_features_batch called with inconsistent lengths"
        );
        for (t, (&action, out)) in actions.iter().zip(log_probabilities.iter_mut()).enumerate() {
            let encoding = &encodings[t * e..(t + 1) * e];
            let cos_phase = encoding[0];
            let logit = cos_phase * dot(theta, &encoding[1..]) - LOGIT_BIAS;
            let (score, log_probability) = bernoulli_score_and_log_probability(logit, action);
            let scale = score * cos_phase;
            let row = &mut features[t * m..(t + 1) * m];
            for (slot, x) in row
                .iter_mut()
                .zip(&encoding[1 + block.start..1 + block.end])
            {
                *slot = scale * x;
            }
            *out = log_probability;
        }
    }

    fn sample<R: Rng + ?Sized>(&self, theta: &[f64], encoding: &[f64], rng: &mut R) -> usize {
        self.check_lengths(theta, encoding);
        let logit = encoding[0] * dot(theta, &encoding[1..]) - LOGIT_BIAS;
        if rng.random::<f64>() < logistic(logit) {
            IMPULSE
        } else {
            NO_IMPULSE
        }
    }
}

pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    #[test]
    fn combined_score_and_log_probability_are_bit_identical() {
        let mut logits: Vec<f64> = (-4000..=4000).map(|k| k as f64 * 0.01).collect();
        logits.extend([0.0, -0.0, -745.0, 745.0, -1e-300, 1e-300, f64::MIN_POSITIVE]);
        for u in logits {
            for a in [IMPULSE, NO_IMPULSE] {
                let (score, log_p) = bernoulli_score_and_log_probability(u, a);
                assert_eq!(
                    score.to_bits(),
                    bernoulli_score(u, a).to_bits(),
                    "score at {u}, {a}"
                );
                assert_eq!(
                    log_p.to_bits(),
                    bernoulli_log_probability(u, a).to_bits(),
                    "log p at {u}, {a}"
                );
            }
        }
    }
    use crate::gaussians::write_eight_basis as eight_basis;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    /// Central differences of log pi against the analytic compatible features.
    pub(crate) fn check_compatible_features<P: Policy<Action = usize>>(
        policy: &P,
        theta: &[f64],
        observation: &P::Observation,
        step: f64,
        tolerance: f64,
    ) {
        let n = policy.parameter_dim();
        let mut encoding = vec![0.0; policy.encoding_dim()];
        policy.encode(observation, &mut encoding);
        for action in 0..policy.action_count() {
            let mut analytic = vec![0.0; n];
            let log_p = policy.compatible_features(theta, &encoding, &action, 0..n, &mut analytic);
            assert!((log_p - policy.log_probability(theta, &encoding, &action)).abs() < 1e-12);
            for j in 0..n {
                let mut plus = theta.to_vec();
                let mut minus = theta.to_vec();
                plus[j] += step;
                minus[j] -= step;
                let numeric = (policy.log_probability(&plus, &encoding, &action)
                    - policy.log_probability(&minus, &encoding, &action))
                    / (2.0 * step);
                assert!(
                    (numeric - analytic[j]).abs() <= tolerance * (1.0 + numeric.abs()),
                    "action {action}, parameter {j}: numeric {numeric}, analytic {}",
                    analytic[j]
                );
            }
            // A sub-block gives the same entries.
            if n > 2 {
                let mut part = vec![0.0; n - 2];
                policy.compatible_features(theta, &encoding, &action, 1..n - 1, &mut part);
                assert_eq!(&part[..], &analytic[1..n - 1]);
            }
        }
    }

    fn observations() -> Vec<CpgObservation> {
        vec![
            CpgObservation {
                lambda: 0.3,
                d: 0.4,
                nu: 0.2,
            },
            CpgObservation {
                lambda: 1.5,
                d: 0.9,
                nu: 5.9,
            },
            CpgObservation {
                lambda: 4.6,
                d: 0.1,
                nu: 2.5,
            },
            CpgObservation {
                lambda: -7.0,
                d: 1.3,
                nu: 4.0,
            },
        ]
    }

    #[test]
    fn flat_compatible_features_are_finite_differences_of_log_pi() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        for policy in [FlatCpgPolicy::four(), FlatCpgPolicy::thirty_two()] {
            for observation in observations() {
                let theta: Vec<f64> = (0..policy.parameter_dim())
                    .map(|_| rng.random_range(-40.0..40.0))
                    .collect();
                check_compatible_features(&policy, &theta, &observation, 1e-5, 1e-6);
                check_compatible_features(
                    &policy,
                    &THETA_AFTER[..policy.parameter_dim().min(4)]
                        .iter()
                        .copied()
                        .chain(std::iter::repeat(-3.0))
                        .take(policy.parameter_dim())
                        .collect::<Vec<_>>(),
                    &observation,
                    1e-5,
                    1e-6,
                );
            }
        }
    }

    #[test]
    fn flat_batch_features_equal_per_step_features_bit_for_bit() {
        let mut rng = ChaCha8Rng::seed_from_u64(31);
        // Several lengths, shorter and longer than the hierarchical batch's chunk of steps.
        let cases = [FlatCpgPolicy::four(), FlatCpgPolicy::thirty_two()]
            .into_iter()
            .flat_map(|policy| [50, CHUNK, 2 * CHUNK + 3].map(|steps| (policy, steps)));
        for (policy, steps) in cases {
            let (n, e) = (policy.parameter_dim(), policy.encoding_dim());
            let theta: Vec<f64> = (0..n).map(|_| rng.random_range(-40.0..40.0)).collect();
            let mut encodings = vec![0.0; steps * e];
            let mut actions = vec![0; steps];
            for t in 0..steps {
                let observation = CpgObservation {
                    lambda: rng.random_range(0.0..std::f64::consts::TAU),
                    d: rng.random_range(0.0..1.2),
                    nu: rng.random_range(0.0..std::f64::consts::TAU),
                };
                policy.encode(&observation, &mut encodings[t * e..(t + 1) * e]);
                actions[t] = usize::from(rng.random_bool(0.5));
            }
            // The empty block still gives every log pi.
            for block in [0..n, 1..n - 1, n - 1..n, 0..0] {
                let m = block.len();
                let mut batch = vec![0.0; steps * m];
                let mut batch_log = vec![0.0; steps];
                policy.compatible_features_batch(
                    &theta,
                    &encodings,
                    &actions,
                    block.clone(),
                    &mut batch,
                    &mut batch_log,
                );
                for t in 0..steps {
                    let mut single = vec![0.0; m];
                    let log = policy.compatible_features(
                        &theta,
                        &encodings[t * e..(t + 1) * e],
                        &actions[t],
                        block.clone(),
                        &mut single,
                    );
                    assert_eq!(log.to_bits(), batch_log[t].to_bits(), "step {t}");
                    for i in 0..m {
                        assert_eq!(single[i].to_bits(), batch[t * m + i].to_bits(), "step {t}");
                    }
                }
            }
        }
    }

    #[test]
    fn flat_four_matches_eq_29_and_30_by_hand() {
        let policy = FlatCpgPolicy::four();
        let observation = CpgObservation {
            lambda: 2.0,
            d: 0.35,
            nu: 1.0,
        };
        let mut psi = [0.0; EIGHT];
        eight_basis(observation.d, observation.nu, &mut psi);
        let psi0: f64 = (0..4).map(|i| THETA_AFTER[i] * (psi[i] - psi[i + 4])).sum();
        assert!((policy.psi0(&THETA_AFTER, &observation) - psi0).abs() < 1e-12);
        let p = 1.0 / (1.0 + (-psi0 * (2.0f64 - 1.5).cos() + 10.0).exp());
        assert!((policy.impulse_probability(&THETA_AFTER, &observation) - p).abs() < 1e-12);
        let mut encoding = [0.0; 5];
        policy.encode(&observation, &mut encoding);
        let lp1 = policy.log_probability(&THETA_AFTER, &encoding, &IMPULSE);
        let lp0 = policy.log_probability(&THETA_AFTER, &encoding, &NO_IMPULSE);
        assert!((lp1.exp() - p).abs() < 1e-12 && (lp0.exp() - (1.0 - p)).abs() < 1e-12);
        let mut f = [0.0; 4];
        policy.value_features(&observation, &mut f);
        for i in 0..4 {
            assert!((f[i] - (psi[i] + psi[i + 4])).abs() < 1e-15);
        }
    }

    #[test]
    fn extreme_logits_keep_finite_log_probabilities() {
        // |Psi^0| in the thousands: p rounds to 0 or 1 but log p stays finite and exact.
        let policy = FlatCpgPolicy::four();
        let encoding = [1.0, 1.0, 0.0, 0.0, 0.0];
        let lp = policy.log_probability(&[-5000.0, 0.0, 0.0, 0.0], &encoding, &IMPULSE);
        assert!((lp - (-5010.0)).abs() < 1e-9);
        let lp = policy.log_probability(&[5000.0, 0.0, 0.0, 0.0], &encoding, &NO_IMPULSE);
        assert!((lp - (-4990.0)).abs() < 1e-9);
    }

    #[test]
    fn sampling_frequency_matches_p() {
        // 200,000 draws at p ~ 0.3: the standard error is 0.001, the tolerance 0.005 (5 s.e.).
        let policy = FlatCpgPolicy::four();
        let encoding = [1.0, 1.0, 0.0, 0.0, 0.0];
        let theta = [10.0 + (0.3f64 / 0.7).ln(), 0.0, 0.0, 0.0];
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let n = 200_000;
        let hits = (0..n)
            .filter(|_| policy.sample(&theta, &encoding, &mut rng) == IMPULSE)
            .count();
        assert!(((hits as f64 / n as f64) - 0.3).abs() < 0.005);
    }
}
