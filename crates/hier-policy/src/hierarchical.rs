//! The hierarchical CPG impulse policy of section 4.3: eq. 29 with Psi^0 given by a binary
//! tree of height 5 over the 32 leaf Gaussians of Table 3 (eq. 31-32).

use std::ops::Range;

use nac::{Policy, logistic};
use rand::Rng;

use crate::cpg::{
    CHUNK, CpgObservation, IMPULSE, LOGIT_BIAS, NO_IMPULSE, PHASE_OFFSET, bernoulli_chunk,
    bernoulli_log_probability, bernoulli_score_and_log_probability,
};
use crate::error::{check_finite, check_length, finite_result};
use crate::gaussians::{LEAVES, write_leaf_basis};
use crate::{BinaryTree, PolicyError};

const HEIGHT: usize = 5;
const PARAMETERS: usize = 62;
const NODES: usize = 63;

/// The CPG impulse policy with the tree parameterisation of section 4.3: 62 parameters
/// theta^n_i on five layers (layout of [`BinaryTree`]), Psi^0 = sum_i Theta_i Psi^5_i.
///
/// Encoding: `[cos(Lambda - 1.5), Psi^5_1, ..., Psi^5_32]`; value basis: the 32 leaves
/// (section 4.3). The compatible feature of theta^n_i is (a - p) psi^n_i cos(Lambda - 1.5)
/// (section 4.3), for any block of coordinates; training a layer means using
/// [`BinaryTree::layer_range`] as the block (see [`LayerRelease`](crate::LayerRelease)).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct HierarchicalCpgPolicy {
    tree: BinaryTree,
}

impl Default for HierarchicalCpgPolicy {
    fn default() -> Self {
        Self::new()
    }
}

impl HierarchicalCpgPolicy {
    /// The policy of section 4.3 (N = 5).
    pub fn new() -> Self {
        Self {
            tree: BinaryTree::new(HEIGHT).expect("height 5 is valid"),
        }
    }

    /// The tree.
    pub fn tree(&self) -> BinaryTree {
        self.tree
    }

    /// Initial parameters: layer 1 = `top` (wall on the left, wall on the right), every lower
    /// layer one; see [`BinaryTree::initial_parameters`].
    pub fn initial_theta(&self, top: [f64; 2]) -> Vec<f64> {
        self.tree.initial_parameters(top)
    }

    /// Psi^0 at `observation` (eq. 31).
    ///
    /// Unchecked beyond theta's length, for callers that checked theta once (a replay calls
    /// it at every control step): a non-finite theta or observation gives NaN, and parameters
    /// whose products along a path (eq. 32) overflow give an infinite or NaN Psi^0.
    /// [`HierarchicalCpgPolicy::checked_psi0`] refuses those.
    ///
    /// # Panics
    ///
    /// When theta does not have the tree's 62 parameters.
    pub fn psi0(&self, theta: &[f64], observation: &CpgObservation) -> f64 {
        self.check_theta_length(theta);
        self.psi0_unchecked(theta, observation)
    }

    /// [`HierarchicalCpgPolicy::psi0`] with every check: theta's length
    /// ([`PolicyError::Length`]), finite parameters ([`PolicyError::NonFinite`]), the
    /// observation ([`CpgObservation::validate`]) and a finite result
    /// ([`PolicyError::Overflow`]).
    pub fn checked_psi0(
        &self,
        theta: &[f64],
        observation: &CpgObservation,
    ) -> Result<f64, PolicyError> {
        check_length("theta", PARAMETERS, theta.len())?;
        check_finite("theta", theta)?;
        observation.validate()?;
        finite_result("Psi^0", self.psi0_unchecked(theta, observation))
    }

    fn psi0_unchecked(&self, theta: &[f64], observation: &CpgObservation) -> f64 {
        let mut leaves = [0.0; LEAVES];
        write_leaf_basis(observation.d, observation.nu, &mut leaves);
        let coefficients = self.coefficients(theta);
        coefficients.iter().zip(&leaves).map(|(c, x)| c * x).sum()
    }

    /// The unchecked methods' contract on theta (the learners check it once, outside callers
    /// use the checked twins), refused loudly instead of read partially.
    fn check_theta_length(&self, theta: &[f64]) {
        assert!(
            theta.len() == PARAMETERS,
            "HierarchicalCpgPolicy called with theta of length {}, but it has {PARAMETERS} parameters",
            theta.len()
        );
    }

    /// The contract on theta and one encoding.
    fn check_lengths(&self, theta: &[f64], encoding: &[f64]) {
        assert!(
            theta.len() == PARAMETERS && encoding.len() == 1 + LEAVES,
            "HierarchicalCpgPolicy called with theta of length {} and an encoding of length {}, but it has {PARAMETERS} parameters and encodings of length {}",
            theta.len(),
            encoding.len(),
            1 + LEAVES
        );
    }

    /// The contract of a batch: theta, T encodings, T actions, T log-probabilities and, for
    /// `features`, T rows of `block.len()` inside the parameters.
    fn check_batch(
        &self,
        theta: &[f64],
        encodings: &[f64],
        actions: &[usize],
        block: Option<(&Range<usize>, usize)>,
        log_probabilities: usize,
    ) {
        let steps = actions.len();
        let block_ok = block.is_none_or(|(block, features)| {
            block.start <= block.end && block.end <= PARAMETERS && features == steps * block.len()
        });
        assert!(
            theta.len() == PARAMETERS
                && encodings.len() == steps * (1 + LEAVES)
                && log_probabilities == steps
                && block_ok,
            "HierarchicalCpgPolicy batch called with inconsistent lengths: theta {}, encodings {}, actions {steps}, log-probabilities {log_probabilities}, block and features {block:?} (it has {PARAMETERS} parameters and encodings of length {})",
            theta.len(),
            encodings.len(),
            1 + LEAVES
        );
    }

    fn coefficients(&self, theta: &[f64]) -> [f64; LEAVES] {
        let mut coefficients = [0.0; LEAVES];
        self.tree
            .write_effective_coefficients(theta, &mut coefficients);
        coefficients
    }

    fn logit(coefficients: &[f64; LEAVES], encoding: &[f64]) -> f64 {
        let psi0: f64 = coefficients
            .iter()
            .zip(&encoding[1..1 + LEAVES])
            .map(|(c, x)| c * x)
            .sum();
        encoding[0] * psi0 - LOGIT_BIAS
    }
}

impl HierarchicalCpgPolicy {
    /// The weights w_l of eq. 23 unrolled: for each leaf l the product of the parameters on
    /// its path below layer n (all one for the leaf layer).
    fn below(&self, theta: &[f64], n: usize) -> [f64; LEAVES] {
        let height = self.tree.height();
        let mut below = [1.0; LEAVES];
        for layer in n + 1..=height {
            let base = self.tree.layer_range(layer).start;
            for (l, w) in below.iter_mut().enumerate() {
                *w *= theta[base + (l >> (height - layer))];
            }
        }
        below
    }

    /// The compatible features of one whole layer n for a trajectory, without the full tree
    /// per step: Psi^0 = sum_l Theta_l Psi^N_l (eq. 31) with Theta from eq. 32, and each layer-n
    /// node output Psi^n_i = sum over its leaves l of w_l Psi^N_l, where w_l is the product of
    /// the parameters between leaf l and layer n (eq. 23 unrolled). Both sets of weights are
    /// computed once per theta; per step the cost is two passes over the 32 leaves.
    fn layer_features_batch(
        &self,
        theta: &[f64],
        ancestors: &[f64; PARAMETERS],
        n: usize,
        encodings: &[f64],
        actions: &[usize],
        features: &mut [f64],
        log_probabilities: &mut [f64],
    ) {
        let coefficients = self.coefficients(theta);
        let below = self.below(theta, n);
        let layer = self.tree.layer_range(n);
        let m = layer.len();
        let weights = LayerWeights {
            coefficients: &coefficients,
            below: &below,
            ancestors: &ancestors[layer.clone()],
        };
        // Each layer-n node sums LEAVES / m leaves; the sum's length as a constant unrolls it.
        match LEAVES / m {
            1 => weights.batch::<1>(encodings, actions, features, log_probabilities),
            2 => weights.batch::<2>(encodings, actions, features, log_probabilities),
            4 => weights.batch::<4>(encodings, actions, features, log_probabilities),
            8 => weights.batch::<8>(encodings, actions, features, log_probabilities),
            16 => weights.batch::<16>(encodings, actions, features, log_probabilities),
            width => {
                unreachable!("a layer of the height-5 tree has nodes of 1-16 leaves, not {width}")
            }
        }
    }
}

/// Steps whose Psi^0 are summed side by side, one per lane. Each lane adds its step's products
/// in the order of the one-step sum, so every value is the same to the bit; the independent
/// sums keep the adder busy where one sum would wait for each addition in turn.
const LANES: usize = 4;

/// What one layer's compatible features need of theta, computed once per batch: the effective
/// leaf coefficients Theta (eq. 32), the weights w_l from each leaf up to the layer, and the
/// layer's ancestor products.
struct LayerWeights<'a> {
    coefficients: &'a [f64; LEAVES],
    below: &'a [f64; LEAVES],
    ancestors: &'a [f64],
}

impl LayerWeights<'_> {
    /// The batch for a layer whose nodes sum `W` leaves each, a chunk of steps at a time:
    /// their logits, then their exponentials and logarithms, then their features.
    fn batch<const W: usize>(
        &self,
        encodings: &[f64],
        actions: &[usize],
        features: &mut [f64],
        log_probabilities: &mut [f64],
    ) {
        let e = 1 + LEAVES;
        let m = self.ancestors.len();
        // A layer has at least two nodes, so the feature rows are never empty.
        let chunks = encodings
            .chunks(CHUNK * e)
            .zip(actions.chunks(CHUNK))
            .zip(log_probabilities.chunks_mut(CHUNK))
            .zip(features.chunks_mut(CHUNK * m));
        for (((encodings, actions), log_probabilities), features) in chunks {
            let steps = actions.len();
            let mut logits = [0.0; CHUNK];
            self.logits(encodings, &mut logits[..steps]);
            let mut scores = [0.0; CHUNK];
            bernoulli_chunk(
                &logits[..steps],
                actions,
                &mut scores[..steps],
                log_probabilities,
            );
            let rows = encodings
                .chunks_exact(e)
                .zip(&scores)
                .zip(features.chunks_exact_mut(m));
            for ((encoding, score), row) in rows {
                self.features::<W>(encoding, *score, row);
            }
        }
    }

    /// The logits of eq. 29 of the steps of `encodings` (one per entry of `logits`), the sums
    /// of eq. 31 `LANES` steps at a time, each lane in the order of
    /// `HierarchicalCpgPolicy::logit`.
    fn logits(&self, encodings: &[f64], logits: &mut [f64]) {
        let e = 1 + LEAVES;
        let mut groups = encodings.chunks_exact(LANES * e);
        let mut out = logits.chunks_exact_mut(LANES);
        for (group, out) in (&mut groups).zip(&mut out) {
            let rows: [&[f64; 1 + LEAVES]; LANES] = std::array::from_fn(|lane| {
                group[lane * e..(lane + 1) * e]
                    .first_chunk()
                    .expect("an encoding of 1 + LEAVES numbers")
            });
            let mut psi0 = [-0.0; LANES];
            for (i, c) in self.coefficients.iter().enumerate() {
                for (sum, row) in psi0.iter_mut().zip(&rows) {
                    *sum += c * row[1 + i];
                }
            }
            for ((logit, row), psi0) in out.iter_mut().zip(&rows).zip(psi0) {
                *logit = row[0] * psi0 - LOGIT_BIAS;
            }
        }
        let rest = groups.remainder().chunks_exact(e);
        for (logit, encoding) in out.into_remainder().iter_mut().zip(rest) {
            *logit = HierarchicalCpgPolicy::logit(self.coefficients, encoding);
        }
    }

    /// One step's features from its score a - p: (a - p) cos(Lambda - 1.5) times the ancestor
    /// product times the node output (the leaves' weighted sum, in leaf order).
    #[inline(always)]
    fn features<const W: usize>(&self, encoding: &[f64], score: f64, row: &mut [f64]) {
        let scale = score * encoding[0];
        let leaves = &encoding[1..];
        for (i, (slot, ancestor)) in row.iter_mut().zip(self.ancestors).enumerate() {
            // As `Iterator::sum` adds: from -0.0, one product after the other.
            let mut node = -0.0;
            for k in i * W..(i + 1) * W {
                node += self.below[k] * leaves[k];
            }
            *slot = scale * ancestor * node;
        }
    }
}

/// The `nac::Policy` methods are the learners' unchecked fast path, called with the lengths
/// the learner checked once, at construction; the batch methods check their lengths once per
/// call, never per step.
///
/// # Panics
///
/// Every method that takes theta, an encoding or a buffer panics with a message when one of
/// them does not have the length the trait documents (62 parameters, encodings of 33, 32
/// value features, `block.len()` features per step), or when `block` is not inside the
/// parameters, instead of reading or writing part of it. The checked twins,
/// `Policy::checked_log_probability` and `Policy::checked_compatible_features`, return
/// `nac::NacError` instead; a non-finite observation, which [`Policy::check_observation`]
/// refuses, encodes to NaN.
impl Policy for HierarchicalCpgPolicy {
    type Observation = CpgObservation;
    type Action = usize;

    fn action_count(&self) -> usize {
        2
    }

    fn parameter_dim(&self) -> usize {
        PARAMETERS
    }

    fn encoding_dim(&self) -> usize {
        1 + LEAVES
    }

    fn value_dim(&self) -> usize {
        LEAVES
    }

    fn check_observation(&self, observation: &CpgObservation) -> Result<(), String> {
        observation.check()
    }

    fn encode(&self, observation: &CpgObservation, encoding: &mut [f64]) {
        assert!(
            encoding.len() == 1 + LEAVES,
            "HierarchicalCpgPolicy::encode called with a buffer of length {}, but it writes {}",
            encoding.len(),
            1 + LEAVES
        );
        encoding[0] = (observation.lambda - PHASE_OFFSET).cos();
        let mut leaves = [0.0; LEAVES];
        write_leaf_basis(observation.d, observation.nu, &mut leaves);
        encoding[1..1 + LEAVES].copy_from_slice(&leaves);
    }

    fn value_features(&self, observation: &CpgObservation, features: &mut [f64]) {
        assert!(
            features.len() == LEAVES,
            "HierarchicalCpgPolicy::value_features called with a buffer of length {}, but it writes {LEAVES}",
            features.len()
        );
        let mut leaves = [0.0; LEAVES];
        write_leaf_basis(observation.d, observation.nu, &mut leaves);
        features[..LEAVES].copy_from_slice(&leaves);
    }

    fn log_probability(&self, theta: &[f64], encoding: &[f64], action: &usize) -> f64 {
        self.check_lengths(theta, encoding);
        bernoulli_log_probability(Self::logit(&self.coefficients(theta), encoding), *action)
    }

    fn compatible_features(
        &self,
        theta: &[f64],
        encoding: &[f64],
        action: &usize,
        block: Range<usize>,
        features: &mut [f64],
    ) -> f64 {
        let mut log_p = [0.0];
        self.compatible_features_batch(theta, encoding, &[*action], block, features, &mut log_p);
        log_p[0]
    }

    fn sample<R: Rng + ?Sized>(&self, theta: &[f64], encoding: &[f64], rng: &mut R) -> usize {
        self.check_lengths(theta, encoding);
        let logit = Self::logit(&self.coefficients(theta), encoding);
        if rng.random::<f64>() < logistic(logit) {
            IMPULSE
        } else {
            NO_IMPULSE
        }
    }

    fn log_probabilities(
        &self,
        theta: &[f64],
        encodings: &[f64],
        actions: &[usize],
        log_probabilities: &mut [f64],
    ) {
        self.check_batch(theta, encodings, actions, None, log_probabilities.len());
        let coefficients = self.coefficients(theta);
        let e = 1 + LEAVES;
        for (t, (&action, out)) in actions.iter().zip(log_probabilities.iter_mut()).enumerate() {
            let logit = Self::logit(&coefficients, &encodings[t * e..(t + 1) * e]);
            *out = bernoulli_log_probability(logit, action);
        }
    }

    /// The ancestor products of eq. 24 are computed once per call; per step the node outputs
    /// are built bottom-up (eq. 23, 62 multiply-adds), Psi^0 is the root, and the compatible
    /// feature of parameter j is (a - p) cos(Lambda - 1.5) psi_j.
    fn compatible_features_batch(
        &self,
        theta: &[f64],
        encodings: &[f64],
        actions: &[usize],
        block: Range<usize>,
        features: &mut [f64],
        log_probabilities: &mut [f64],
    ) {
        self.check_batch(
            theta,
            encodings,
            actions,
            Some((&block, features.len())),
            log_probabilities.len(),
        );
        let mut ancestors = [0.0; PARAMETERS];
        self.tree.write_ancestor_products(theta, &mut ancestors);
        let e = 1 + LEAVES;
        let m = block.len();
        if let Some(n) = self.tree.layer_of(&block) {
            self.layer_features_batch(
                theta,
                &ancestors,
                n,
                encodings,
                actions,
                features,
                log_probabilities,
            );
            return;
        }
        let mut nodes = [0.0; NODES];
        for (t, (&action, out)) in actions.iter().zip(log_probabilities.iter_mut()).enumerate() {
            let encoding = &encodings[t * e..(t + 1) * e];
            self.tree
                .write_node_outputs(theta, &encoding[1..], &mut nodes);
            let cos_phase = encoding[0];
            let logit = cos_phase * nodes[0] - LOGIT_BIAS;
            let (score, log_probability) = bernoulli_score_and_log_probability(logit, action);
            let scale = score * cos_phase;
            let row = &mut features[t * m..(t + 1) * m];
            for (slot, j) in row.iter_mut().zip(block.clone()) {
                *slot = scale * ancestors[j] * nodes[j + 1];
            }
            *out = log_probability;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::FlatCpgPolicy;
    use crate::cpg::tests::check_compatible_features;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    /// `steps` encodings of random observations and random actions, drawn in that order
    /// step by step.
    fn random_trajectory(
        policy: &HierarchicalCpgPolicy,
        rng: &mut ChaCha8Rng,
        steps: usize,
    ) -> (Vec<f64>, Vec<usize>) {
        let e = policy.encoding_dim();
        let mut encodings = vec![0.0; steps * e];
        let mut actions = vec![0; steps];
        for t in 0..steps {
            policy.encode(&random_observation(rng), &mut encodings[t * e..(t + 1) * e]);
            actions[t] = usize::from(rng.random_bool(0.5));
        }
        (encodings, actions)
    }

    fn random_observation(rng: &mut ChaCha8Rng) -> CpgObservation {
        CpgObservation {
            lambda: rng.random_range(0.0..std::f64::consts::TAU),
            d: rng.random_range(0.0..1.2),
            nu: rng.random_range(0.0..std::f64::consts::TAU),
        }
    }

    /// The batch path (one whole layer, without the full tree per step) equals the
    /// per-step compatible features, for every layer and for a block that is not a layer.
    #[test]
    fn batch_features_equal_per_step_features() {
        let policy = HierarchicalCpgPolicy::new();
        let mut rng = ChaCha8Rng::seed_from_u64(29);
        let theta: Vec<f64> = (0..62).map(|_| rng.random_range(-2.0..2.0)).collect();
        let steps = 40;
        let e = policy.encoding_dim();
        let (encodings, actions) = random_trajectory(&policy, &mut rng, steps);
        let blocks: Vec<Range<usize>> = (1..=5)
            .map(|n| policy.tree().layer_range(n))
            .chain(std::iter::once(3..11))
            .collect();
        for block in blocks {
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
                assert!(
                    (log - batch_log[t]).abs() <= 1e-12 * (1.0 + log.abs()),
                    "block {block:?} step {t}"
                );
                for i in 0..m {
                    let (a, b) = (batch[t * m + i], single[i]);
                    assert!(
                        (a - b).abs() <= 1e-10 * (1.0 + b.abs()),
                        "block {block:?} step {t} feature {i}: {a} vs {b}"
                    );
                }
            }
        }
    }

    /// The layer batch as one step after the other, with the sums written as iterator sums:
    /// the arithmetic the lanes of `LayerWeights::batch` must repeat to the bit, so that
    /// learning runs stay the same.
    fn one_step_layer_batch(
        policy: &HierarchicalCpgPolicy,
        theta: &[f64],
        n: usize,
        encodings: &[f64],
        actions: &[usize],
    ) -> (Vec<f64>, Vec<f64>) {
        let tree = policy.tree();
        let mut ancestors = [0.0; PARAMETERS];
        tree.ancestor_products(theta, &mut ancestors).unwrap();
        let coefficients = policy.coefficients(theta);
        let below = policy.below(theta, n);
        let layer = tree.layer_range(n);
        let (m, e) = (layer.len(), 1 + LEAVES);
        let width = LEAVES / m;
        let mut features = vec![0.0; actions.len() * m];
        let mut logs = vec![0.0; actions.len()];
        for (t, &action) in actions.iter().enumerate() {
            let encoding = &encodings[t * e..(t + 1) * e];
            let logit = HierarchicalCpgPolicy::logit(&coefficients, encoding);
            let (score, log_probability) = bernoulli_score_and_log_probability(logit, action);
            let scale = score * encoding[0];
            for (i, j) in layer.clone().enumerate() {
                let span = i * width..(i + 1) * width;
                let node: f64 = below[span.clone()]
                    .iter()
                    .zip(&encoding[1..][span])
                    .map(|(w, x)| w * x)
                    .sum();
                features[t * m + i] = scale * ancestors[j] * node;
            }
            logs[t] = log_probability;
        }
        (features, logs)
    }

    /// Four steps side by side give the bits of one step after the other, for every layer,
    /// trajectory lengths around multiples of the lane count, signed zeros among the leaves
    /// and parameters large enough to saturate the impulse probability.
    #[test]
    fn lanes_repeat_the_one_step_arithmetic_bit_for_bit() {
        let policy = HierarchicalCpgPolicy::new();
        let mut rng = ChaCha8Rng::seed_from_u64(31);
        let e = policy.encoding_dim();
        for (case, steps) in [0, 1, 3, 4, 5, 8, 11, 64, 67, 131].into_iter().enumerate() {
            let spread = if case % 2 == 0 { 2.0 } else { 40.0 };
            let theta: Vec<f64> = (0..62).map(|_| rng.random_range(-spread..spread)).collect();
            let (mut encodings, actions) = random_trajectory(&policy, &mut rng, steps);
            for t in (2..steps).step_by(5) {
                encodings[t * e + 1 + t % LEAVES] = -0.0;
            }
            for n in 1..=5 {
                let block = policy.tree().layer_range(n);
                let m = block.len();
                let mut features = vec![f64::NAN; steps * m];
                let mut logs = vec![f64::NAN; steps];
                policy.compatible_features_batch(
                    &theta,
                    &encodings,
                    &actions,
                    block,
                    &mut features,
                    &mut logs,
                );
                let (want_features, want_logs) =
                    one_step_layer_batch(&policy, &theta, n, &encodings, &actions);
                let bits = |x: &[f64]| x.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&logs), bits(&want_logs), "steps {steps} layer {n}");
                assert_eq!(
                    bits(&features),
                    bits(&want_features),
                    "steps {steps} layer {n}"
                );
            }
        }
    }

    #[test]
    fn compatible_features_are_finite_differences_of_log_pi() {
        let policy = HierarchicalCpgPolicy::new();
        let mut rng = ChaCha8Rng::seed_from_u64(13);
        for _ in 0..6 {
            // Parameters around +-1.5 keep |Psi^0| in the tens, where both actions have
            // non-negligible probability and differences are well conditioned.
            let theta: Vec<f64> = (0..62)
                .map(|j| {
                    let scale = if j < 2 { 20.0 } else { 1.5 };
                    rng.random_range(-scale..scale)
                })
                .collect();
            let observation = random_observation(&mut rng);
            check_compatible_features(&policy, &theta, &observation, 1e-6, 1e-5);
        }
    }

    #[test]
    fn layer_blocks_match_the_full_gradient_and_the_per_step_path() {
        let policy = HierarchicalCpgPolicy::new();
        let tree = policy.tree();
        let mut rng = ChaCha8Rng::seed_from_u64(14);
        let theta: Vec<f64> = (0..62).map(|_| rng.random_range(-2.0..2.0)).collect();
        let t_len = 7;
        let mut encodings = vec![0.0; t_len * 33];
        let mut actions = vec![0; t_len];
        for t in 0..t_len {
            let observation = random_observation(&mut rng);
            policy.encode(&observation, &mut encodings[t * 33..(t + 1) * 33]);
            actions[t] = t % 2;
        }
        let mut full = vec![0.0; t_len * 62];
        let mut log_p = vec![0.0; t_len];
        policy.compatible_features_batch(
            &theta,
            &encodings,
            &actions,
            0..62,
            &mut full,
            &mut log_p,
        );
        let mut log_p2 = vec![0.0; t_len];
        policy.log_probabilities(&theta, &encodings, &actions, &mut log_p2);
        for n in 1..=5 {
            let block = tree.layer_range(n);
            let m = block.len();
            let mut layer = vec![0.0; t_len * m];
            let mut lp = vec![0.0; t_len];
            policy.compatible_features_batch(
                &theta,
                &encodings,
                &actions,
                block.clone(),
                &mut layer,
                &mut lp,
            );
            for t in 0..t_len {
                assert!((lp[t] - log_p[t]).abs() < 1e-12 && (lp[t] - log_p2[t]).abs() < 1e-10);
                // A whole layer takes the two-pass path, which sums in another order than
                // the full tree: equal to rounding.
                for (i, j) in block.clone().enumerate() {
                    let (a, b) = (layer[t * m + i], full[t * 62 + j]);
                    assert!((a - b).abs() <= 1e-12 * b.abs() + 1e-300, "{a} vs {b}");
                }
                // The section 4.3 formula: (a - p) psi^n_i cos(Lambda - 1.5).
                let encoding = &encodings[t * 33..(t + 1) * 33];
                let mut basis = vec![0.0; m];
                tree.layer_basis(&theta, &encoding[1..], n, &mut basis)
                    .unwrap();
                let p = log_p[t].exp();
                let p_impulse = if actions[t] == IMPULSE { p } else { 1.0 - p };
                let a = actions[t] as f64;
                for i in 0..m {
                    let expected = (a - p_impulse) * basis[i] * encoding[0];
                    assert!((layer[t * m + i] - expected).abs() < 1e-9 * (1.0 + expected.abs()));
                }
            }
        }
    }

    #[test]
    fn the_tree_with_effective_coefficients_is_the_flat_32_policy() {
        // Eq. 31 vs eq. 33: the hierarchical policy at theta and the flat one at Theta(theta)
        // assign the same probabilities.
        let hierarchical = HierarchicalCpgPolicy::new();
        let flat = FlatCpgPolicy::thirty_two();
        let mut rng = ChaCha8Rng::seed_from_u64(15);
        let theta: Vec<f64> = (0..62).map(|_| rng.random_range(-3.0..3.0)).collect();
        let mut coefficients = vec![0.0; 32];
        hierarchical
            .tree()
            .effective_coefficients(&theta, &mut coefficients);
        for _ in 0..20 {
            let observation = random_observation(&mut rng);
            let mut e = vec![0.0; 33];
            hierarchical.encode(&observation, &mut e);
            for action in 0..2 {
                let a = hierarchical.log_probability(&theta, &e, &action);
                let b = flat.log_probability(&coefficients, &e, &action);
                assert!((a - b).abs() < 1e-10);
            }
            assert!(
                (hierarchical.psi0(&theta, &observation) - flat.psi0(&coefficients, &observation))
                    .abs()
                    < 1e-10
            );
        }
    }
}
