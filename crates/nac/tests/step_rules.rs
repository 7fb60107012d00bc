//! The step rules and critic options of Algorithm 2, line 29-31: the Fisher-normalised step
//! against a direct computation of F on a small store, its invariance to rescaling one
//! coordinate of theta, delta per sample, and rho = 1 giving on-policy statistics.

mod common;

use std::ops::Range;

use common::FiniteMdp;
use lstdq::{AdvantageTrajectory, LstdParams, StatisticsBuilder};
use nac::{
    DeltaScale, Exploration, ImportanceWeights, Learner, LearningConstants, LinearSoftmax,
    NaturalGradient, OffNac, OffNacConfig, Policy, StepSize,
};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

const EPISODES: usize = 6;
const THETA0: [f64; 6] = [0.3, -0.5, 0.8, -0.2, 0.6, 0.1];
/// The theta the gradients are taken at, away from the behaviour parameters.
const THETA1: [f64; 6] = [0.9, -0.1, 0.2, 0.4, -0.3, 0.7];

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / a.abs().max(b.abs()).max(f64::MIN_POSITIVE)
}

fn config(sigma: f64, delta: f64, weights: ImportanceWeights) -> OffNacConfig {
    OffNacConfig {
        constants: LearningConstants {
            gamma: 0.95,
            lambda: 0.8,
            delta,
            max_steps: 200,
            ..LearningConstants::default()
        },
        capacity: EPISODES,
        // No learning while collecting: theta stays at theta_0.
        initial_trajectories: EPISODES,
        exploration: Exploration::Constant { sigma },
        importance_weights: weights,
        ..OffNacConfig::default()
    }
}

/// A learner of `policy` that has stored `EPISODES` episodes of a random four-state MDP
/// (behaviour parameters drawn around theta_0 with `sigma`), its theta then set to `theta`.
fn stored<P: Policy<Observation = Vec<f64>, Action = usize>>(
    policy: P,
    theta0: &[f64],
    theta: &[f64],
    config: OffNacConfig,
) -> OffNac<P> {
    let mut mdp = FiniteMdp::random(11, 4, 3, 2);
    let mut learner = OffNac::new(policy, theta0.to_vec(), config.validate().unwrap()).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    for _ in 0..EPISODES {
        let record = learner.run_episode(&mut mdp, &mut rng).unwrap();
        assert!(record.iterations.is_empty());
    }
    learner.set_theta(theta).unwrap();
    learner
}

/// F = sum_t w_t phi_t phi_t' / sum_t w_t over the store, built entry by entry, with w_t the
/// recomputed rho_t (or 1).
fn direct_fisher<P: Policy>(learner: &OffNac<P>, block: Range<usize>, unit: bool) -> Vec<f64> {
    let policy = learner.policy();
    let theta = learner.theta();
    let m = block.len();
    let mut fisher = vec![0.0; m * m];
    let mut weight_sum = 0.0;
    let mut phi = vec![0.0; m];
    for trajectory in learner.store().iter() {
        for t in 0..trajectory.len() {
            let action = &trajectory.actions()[t];
            let log_pi = policy.compatible_features(
                theta,
                trajectory.encoding(t),
                action,
                block.clone(),
                &mut phi,
            );
            let rho = if unit {
                1.0
            } else {
                (log_pi - trajectory.behaviour_log_probabilities()[t]).exp()
            };
            weight_sum += rho;
            for i in 0..m {
                for j in 0..m {
                    fisher[i * m + j] += rho * phi[i] * phi[j];
                }
            }
        }
    }
    fisher.iter().map(|f| f / weight_sum).collect()
}

fn quadratic(matrix: &[f64], x: &[f64]) -> f64 {
    let m = x.len();
    (0..m)
        .map(|i| (0..m).map(|j| x[i] * matrix[i * m + j] * x[j]).sum::<f64>())
        .sum()
}

#[test]
fn the_fisher_normalised_step_matches_a_direct_computation_of_f() {
    // Behaviour parameters drawn with sigma = 0.4, gradient taken at another theta: the
    // weights rho_t are far from one, so an unweighted F would not match.
    let policy = LinearSoftmax::new(3, 3).unwrap();
    for (block, weights) in [
        (0..6, ImportanceWeights::Recomputed),
        (2..5, ImportanceWeights::Recomputed),
        (0..6, ImportanceWeights::Unit),
    ] {
        let mut learner = stored(policy, &THETA0, &THETA1, config(0.4, 1e-3, weights));
        let gradient = learner.natural_gradient(block.clone()).unwrap();
        let fisher = direct_fisher(&learner, block.clone(), weights == ImportanceWeights::Unit);
        let exact = quadratic(&fisher, &gradient.eta);
        // Both are sums of the same few hundred positive terms in a different order.
        assert!(
            rel(gradient.fisher_quadratic, exact) < 1e-12,
            "{block:?} {weights:?}: {} against {exact}",
            gradient.fisher_quadratic
        );
        let (alpha, damping) = (0.7, 0.05);
        let rule = StepSize::FisherNormalised { alpha, damping };
        let norm_sq: f64 = gradient.eta.iter().map(|x| x * x).sum();
        let expected = alpha / (exact + damping * norm_sq).sqrt();
        assert!(rel(rule.factor(&gradient), expected) < 1e-12);
        // The step has Fisher length alpha when eps = 0.
        let undamped = StepSize::FisherNormalised {
            alpha,
            damping: 0.0,
        };
        let step: Vec<f64> = gradient
            .eta
            .iter()
            .map(|e| undamped.factor(&gradient) * e)
            .collect();
        assert!(rel(quadratic(&fisher, &step).sqrt(), alpha) < 1e-12);
    }
    // The rho-weighted and the unweighted F differ on this store, so the first check can fail.
    let learner = stored(
        policy,
        &THETA0,
        &THETA1,
        config(0.4, 1e-3, ImportanceWeights::Recomputed),
    );
    let weighted = direct_fisher(&learner, 0..6, false);
    let unweighted = direct_fisher(&learner, 0..6, true);
    assert!(rel(weighted[0], unweighted[0]) > 1e-2);
}

/// The softmax with coordinate `coordinate` of theta measured in units of 1 / `scale`:
/// theta = D theta' with D = diag(1, .., scale, .., 1), a linear reparameterisation.
#[derive(Debug, Clone, Copy)]
struct Rescaled {
    inner: LinearSoftmax,
    coordinate: usize,
    scale: f64,
}

impl Rescaled {
    fn original(&self, theta: &[f64]) -> Vec<f64> {
        let mut t = theta.to_vec();
        t[self.coordinate] *= self.scale;
        t
    }
}

impl Policy for Rescaled {
    type Observation = Vec<f64>;
    type Action = usize;
    fn action_count(&self) -> usize {
        self.inner.action_count()
    }
    fn parameter_dim(&self) -> usize {
        self.inner.parameter_dim()
    }
    fn encoding_dim(&self) -> usize {
        self.inner.encoding_dim()
    }
    fn value_dim(&self) -> usize {
        self.inner.value_dim()
    }
    fn encode(&self, observation: &Vec<f64>, encoding: &mut [f64]) {
        self.inner.encode(observation, encoding);
    }
    fn value_features(&self, observation: &Vec<f64>, features: &mut [f64]) {
        self.inner.value_features(observation, features);
    }
    fn log_probability(&self, theta: &[f64], encoding: &[f64], action: &usize) -> f64 {
        self.inner
            .log_probability(&self.original(theta), encoding, action)
    }
    fn sample<R: rand::Rng + ?Sized>(&self, theta: &[f64], encoding: &[f64], rng: &mut R) -> usize {
        nac::sample_discrete(self, theta, encoding, rng)
    }
    fn compatible_features(
        &self,
        theta: &[f64],
        encoding: &[f64],
        action: &usize,
        block: Range<usize>,
        features: &mut [f64],
    ) -> f64 {
        let log_pi = self.inner.compatible_features(
            &self.original(theta),
            encoding,
            action,
            block.clone(),
            features,
        );
        // d log pi / d theta'_j = scale * d log pi / d theta_j.
        for (slot, j) in features.iter_mut().zip(block) {
            if j == self.coordinate {
                *slot *= self.scale;
            }
        }
        log_pi
    }
}

/// The step theta takes in the original coordinates under `rule`.
fn original_step(
    gradient: &NaturalGradient,
    rule: StepSize,
    rescaled: Option<&Rescaled>,
) -> Vec<f64> {
    let factor = rule.factor(gradient);
    let step: Vec<f64> = gradient.eta.iter().map(|e| factor * e).collect();
    match rescaled {
        Some(r) => r.original(&step),
        None => step,
    }
}

#[test]
fn the_fisher_normalised_step_is_invariant_to_rescaling_one_coordinate() {
    // delta = 0 and eps = 0: the critic's solution transforms exactly (eta' = D^-1 eta), so
    // the Fisher-normalised step in the original coordinates is the same; the Euclidean-
    // normalised step is not (the rescaled coordinate's share of |eta| changes). The scale
    // is a power of two, so theta' maps back to theta without rounding and both learners
    // draw the same episodes from the same seed. sigma = 0 (a drawn Xi' would be rescaled
    // too); the gradient is taken at theta_1 != theta_0, so rho_t != 1 all the same.
    let inner = LinearSoftmax::new(3, 3).unwrap();
    let rescaled = Rescaled {
        inner,
        coordinate: 1,
        scale: 8.0,
    };
    let mut theta0_prime = THETA0.to_vec();
    theta0_prime[1] /= 8.0;
    let mut theta1_prime = THETA1.to_vec();
    theta1_prime[1] /= 8.0;
    let c = config(0.0, 0.0, ImportanceWeights::Recomputed);
    let mut plain = stored(inner, &THETA0, &THETA1, c.clone());
    let mut prime = stored(rescaled, &theta0_prime, &theta1_prime, c);
    let g = plain.natural_gradient(0..6).unwrap();
    let g_prime = prime.natural_gradient(0..6).unwrap();
    assert!(rel(g.fisher_quadratic, g_prime.fisher_quadratic) < 1e-9);

    let fisher = StepSize::FisherNormalised {
        alpha: 0.5,
        damping: 0.0,
    };
    let a = original_step(&g, fisher, None);
    let b = original_step(&g_prime, fisher, Some(&rescaled));
    for (x, y) in a.iter().zip(&b) {
        assert!(rel(*x, *y) < 1e-8, "Fisher step {a:?} against {b:?}");
    }
    let euclid = StepSize::Normalised { alpha: 0.5 };
    let a = original_step(&g, euclid, None);
    let b = original_step(&g_prime, euclid, Some(&rescaled));
    let largest = a
        .iter()
        .zip(&b)
        .map(|(x, y)| rel(*x, *y))
        .fold(0.0, f64::max);
    assert!(largest > 0.1, "the Euclidean step should change: {largest}");
}

/// lstdq's solution from the stored trajectories with rho_t = 1, the features recomputed at
/// the learner's theta: what an on-policy critic would compute from the same data.
fn on_policy_solution<P: Policy>(learner: &OffNac<P>, delta: f64) -> Vec<f64> {
    let policy = learner.policy();
    let (p, n) = (policy.value_dim(), policy.parameter_dim());
    let constants = learner.constants();
    let params = LstdParams::new(constants.gamma, constants.lambda, delta).unwrap();
    let mut builder = StatisticsBuilder::new(p + n, params).unwrap();
    for trajectory in learner.store().iter() {
        let t_len = trajectory.len();
        let mut features = vec![0.0; t_len * n];
        let mut log_pi = vec![0.0; t_len];
        policy.compatible_features_batch(
            learner.theta(),
            trajectory.encodings(),
            trajectory.actions(),
            0..n,
            &mut features,
            &mut log_pi,
        );
        let view = AdvantageTrajectory::new(
            p,
            trajectory.value_features(),
            n,
            &features,
            trajectory.rewards(),
            trajectory.end(),
        )
        .with_start_weights(trajectory.start_weights());
        builder.add_advantage(&view).unwrap();
    }
    let w = builder.finish().solve(delta).unwrap().w;
    w[p..].to_vec()
}

#[test]
fn unit_importance_weights_give_the_on_policy_statistics() {
    let policy = LinearSoftmax::new(3, 3).unwrap();
    let mut unit = stored(
        policy,
        &THETA0,
        &THETA1,
        config(0.5, 1e-3, ImportanceWeights::Unit),
    );
    let g = unit.natural_gradient(0..6).unwrap();
    let reference = on_policy_solution(&unit, 1e-3);
    for (x, y) in g.eta.iter().zip(&reference) {
        assert!(rel(*x, *y) < 1e-9, "{:?} against {reference:?}", g.eta);
    }
    // Every trajectory counts fully.
    assert!(rel(g.effective_trajectories, EPISODES as f64) < 1e-12);
    // With the recomputed weights the same store gives another eta, so the check can fail.
    let mut weighted = stored(
        policy,
        &THETA0,
        &THETA1,
        config(0.5, 1e-3, ImportanceWeights::Recomputed),
    );
    let h = weighted.natural_gradient(0..6).unwrap();
    assert!(h.eta.iter().zip(&g.eta).any(|(x, y)| rel(*x, *y) > 1e-2));
    assert!(h.effective_trajectories < EPISODES as f64 - 0.5);
}

#[test]
fn delta_per_sample_is_delta_times_the_stored_steps() {
    let policy = LinearSoftmax::new(3, 3).unwrap();
    let mut per_sample_config = config(0.3, 2e-3, ImportanceWeights::Recomputed);
    per_sample_config.constants.delta_scale = DeltaScale::PerSample;
    let mut per_sample = stored(policy, &THETA0, &THETA1, per_sample_config);
    let g = per_sample.natural_gradient(0..6).unwrap();
    let steps: usize = per_sample.store().iter().map(|t| t.len()).sum();
    assert_eq!(g.samples, steps as f64);
    assert!(steps > 10);
    let mut absolute = stored(
        policy,
        &THETA0,
        &THETA1,
        config(0.3, 2e-3 * steps as f64, ImportanceWeights::Recomputed),
    );
    let h = absolute.natural_gradient(0..6).unwrap();
    for (x, y) in g.eta.iter().zip(&h.eta) {
        assert!(rel(*x, *y) < 1e-12);
    }
}

#[test]
fn the_capped_step_is_plain_below_the_cap_and_fisher_normalised_above() {
    let policy = LinearSoftmax::new(3, 3).unwrap();
    let mut learner = stored(
        policy,
        &THETA0,
        &THETA1,
        config(0.4, 1e-3, ImportanceWeights::Recomputed),
    );
    let gradient = learner.natural_gradient(0..6).unwrap();
    let fisher = direct_fisher(&learner, 0..6, false);
    let damping = 0.05;
    let norm_sq: f64 = gradient.eta.iter().map(|x| x * x).sum();
    // The Fisher length of eta itself, from the directly computed F.
    let length = (quadratic(&fisher, &gradient.eta) + damping * norm_sq).sqrt();
    assert!(length > 0.0 && length.is_finite());
    let cap = 0.2;
    // alpha whose plain step is half the cap: the plain factor alpha.
    let small = 0.5 * cap / length;
    let below = StepSize::Capped {
        alpha: small,
        cap,
        damping,
    };
    assert_eq!(below.factor(&gradient), small);
    // alpha whose plain step is ten times the cap: the Fisher-normalised factor of length cap.
    let large = 10.0 * cap / length;
    let above = StepSize::Capped {
        alpha: large,
        cap,
        damping,
    };
    let normalised = StepSize::FisherNormalised {
        alpha: cap,
        damping,
    };
    assert!(rel(above.factor(&gradient), cap / length) < 1e-12);
    assert_eq!(above.factor(&gradient), normalised.factor(&gradient));
    // The step taken is never longer than the cap in the damped Fisher metric.
    for alpha in [small, 2.0 * small, large] {
        let rule = StepSize::Capped {
            alpha,
            cap,
            damping,
        };
        let f = rule.factor(&gradient);
        assert!(f <= alpha);
        assert!(f * length <= cap * (1.0 + 1e-12));
    }
    // A zero eta: no step (the factor multiplies a zero vector), and no NaN.
    let zero = NaturalGradient {
        eta: vec![0.0; 6],
        fisher_quadratic: 0.0,
        ..gradient.clone()
    };
    assert_eq!(above.factor(&zero), large);
    let nan = NaturalGradient {
        fisher_quadratic: f64::NAN,
        ..gradient.clone()
    };
    assert_eq!(above.factor(&nan), 0.0);
}

#[test]
fn the_fisher_rule_refuses_a_bad_alpha_or_damping() {
    let with = |step_size| {
        OffNacConfig {
            constants: LearningConstants {
                step_size,
                ..LearningConstants::default()
            },
            ..OffNacConfig::default()
        }
        .validate()
    };
    assert!(
        with(StepSize::FisherNormalised {
            alpha: 0.1,
            damping: 0.0
        })
        .is_ok()
    );
    for damping in [-1e-9, f64::NAN, f64::INFINITY] {
        assert!(matches!(
            with(StepSize::FisherNormalised {
                alpha: 0.1,
                damping
            }),
            Err(nac::ConfigError::InvalidFisherDamping { .. })
        ));
    }
    for alpha in [0.0, -1.0, f64::NAN] {
        assert!(matches!(
            with(StepSize::FisherNormalised {
                alpha,
                damping: 0.1
            }),
            Err(nac::ConfigError::InvalidStepSize { .. })
        ));
    }
    let capped = |alpha, cap, damping| {
        with(StepSize::Capped {
            alpha,
            cap,
            damping,
        })
    };
    assert!(capped(100.0, 0.3, 1e-4).is_ok());
    for cap in [0.0, -0.3, f64::NAN, f64::INFINITY] {
        assert!(matches!(
            capped(100.0, cap, 1e-4),
            Err(nac::ConfigError::InvalidStepCap { .. })
        ));
    }
    assert!(matches!(
        capped(100.0, 0.3, -1.0),
        Err(nac::ConfigError::InvalidFisherDamping { .. })
    ));
    assert!(matches!(
        capped(f64::INFINITY, 0.3, 1e-4),
        Err(nac::ConfigError::InvalidStepSize { .. })
    ));
}

#[test]
fn the_saturated_share_counts_near_deterministic_steps() {
    // At theta = 0 every action of three has probability 1/3: nothing is saturated. With
    // logits of +-60 on the constant feature, action 0 has probability e^-60 or more than
    // 1 - 1e-3, depending on the sign, and action 2 below 1e-3: every stored step is
    // saturated.
    let policy = LinearSoftmax::new(3, 3).unwrap();
    let zero = [0.0; 6];
    let mut learner = stored(
        policy,
        &zero,
        &zero,
        config(0.0, 1e-3, ImportanceWeights::Recomputed),
    );
    assert_eq!(learner.natural_gradient(0..6).unwrap().saturated_share, 0.0);
    let extreme = [60.0, 0.0, 0.0, -60.0, 0.0, 0.0];
    learner.set_theta(&extreme).unwrap();
    let g = learner.natural_gradient(0..6);
    // The features vanish at saturation, so the critic may refuse; the share is recorded
    // when it solves, and a second check at a half-saturated theta always solves.
    if let Ok(g) = g {
        assert_eq!(g.saturated_share, 1.0);
    }
    // Action 1's logit 12 x_1 on the state's random feature x_1 in [-1, 1]: the taken
    // action is saturated in the states where |x_1| is large and not where it is small, so
    // the share lies strictly between 0 and 1 on this MDP.
    let half = [0.0, 0.0, 0.0, 0.0, 12.0, 0.0];
    learner.set_theta(&half).unwrap();
    let g = learner.natural_gradient(0..6).unwrap();
    let steps: usize = learner.store().iter().map(|t| t.len()).sum();
    let probability = |t: &nac::Trajectory, s: usize| {
        policy
            .log_probability(&half, t.encoding(s), &t.actions()[s])
            .exp()
    };
    let expected = learner
        .store()
        .iter()
        .map(|t| {
            (0..t.len())
                .filter(|&s| !(1e-3..=1.0 - 1e-3).contains(&probability(t, s)))
                .count()
        })
        .sum::<usize>() as f64
        / steps as f64;
    assert_eq!(g.saturated_share, expected);
    assert!(expected > 0.0 && expected < 1.0, "share {expected}");
}
