//! The natural gradient is right: on a random finite MDP the off-NAC estimate eta
//! (lambda = 1, gamma = 1, many episodes) converges to the exact F^{-1} grad J computed by
//! dynamic programming, from on-policy data and from behaviour policies with sigma > 0.
//! Compatible function approximation makes the limit exact (docs/actor.md derives it).

mod common;

use common::FiniteMdp;
use nac::{
    Exploration, Learner, LearningConstants, LinearSoftmax, OffNac, OffNacConfig, OnNac,
    OnNacConfig, Policy, StepSize,
};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn relative_error(estimate: &[f64], exact: &[f64]) -> f64 {
    let diff: f64 = estimate
        .iter()
        .zip(exact)
        .map(|(a, b)| (a - b).powi(2))
        .sum::<f64>()
        .sqrt();
    diff / exact.iter().map(|b| b * b).sum::<f64>().sqrt()
}

fn setup() -> (FiniteMdp, LinearSoftmax, Vec<f64>) {
    // Four states, three actions, features [1, x1, x2]: the policy has 2 x 3 = 6 parameters and
    // is not tabular, the value basis (the same three features) is not exact either.
    let mdp = FiniteMdp::random(2024, 4, 3, 2);
    let policy = LinearSoftmax::new(3, 3).unwrap();
    let theta = vec![0.3, -0.5, 0.8, -0.2, 0.6, 0.1];
    (mdp, policy, theta)
}

fn off_nac_estimate(episodes: usize, sigma: f64, seed: u64) -> (Vec<f64>, Vec<f64>) {
    let (mut mdp, policy, theta) = setup();
    let (exact, _, _) = mdp.exact_natural_gradient(&policy, &theta);
    let config = OffNacConfig {
        constants: LearningConstants {
            gamma: 1.0,
            lambda: 1.0,
            delta: 0.0,
            max_steps: 10_000,
            ..LearningConstants::default()
        },
        capacity: episodes,
        // l >= K0 never holds while collecting: theta stays fixed.
        initial_trajectories: episodes,
        exploration: Exploration::Constant { sigma },
        ..OffNacConfig::default()
    }
    .validate()
    .unwrap();
    let mut learner = OffNac::new(policy, theta, config).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    for _ in 0..episodes {
        let record = learner.run_episode(&mut mdp, &mut rng).unwrap();
        assert!(record.terminal && record.iterations.is_empty());
    }
    let estimate = learner.natural_gradient(0..policy.parameter_dim()).unwrap();
    (estimate.eta, exact)
}

#[test]
fn on_policy_off_nac_converges_to_the_exact_natural_gradient() {
    // Seed fixed. The Monte Carlo error falls like 1/sqrt(N); at N = 40,000 episodes it
    // measured 0.9% at this seed (0.29 at N = 400), so the tolerance 0.05 leaves a wide
    // margin while failing for any systematic bias above 5%. The exact natural gradient is
    // far from the plain gradient here (checked below), so the test tells them apart.
    let (eta, exact) = off_nac_estimate(40_000, 0.0, 1);
    let (mdp, policy, theta) = setup();
    let (_, plain, _) = mdp.exact_natural_gradient(&policy, &theta);
    assert!(relative_error(&plain, &exact) > 0.3);
    let error = relative_error(&eta, &exact);
    println!("on-policy: eta {eta:?}\nexact {exact:?}\nrelative error {error:.4}");
    assert!(error < 0.05, "relative error {error}");
}

#[test]
fn off_policy_off_nac_converges_to_the_exact_natural_gradient() {
    // Behaviour parameters Xi ~ N(theta, 0.2^2 I) drawn per episode. The importance weights
    // raise the variance: over eight trial seeds at 40,000 episodes the error was 0.7% to
    // 4.4% (and the error of their mean 1.3%, so no bias shows), hence 160,000 episodes here,
    // which halves the spread; tolerance as above. At sigma = 0.5 the weights of this
    // six-parameter policy are heavy-tailed (one trial seed kept an effective sample of
    // under 1,000 of 140,000 steps), which is the paper's own caveat in section 5, so that
    // level is not used for a convergence test.
    let (eta, exact) = off_nac_estimate(160_000, 0.2, 2);
    let error = relative_error(&eta, &exact);
    println!("sigma 0.2: eta {eta:?}\nexact {exact:?}\nrelative error {error:.4}");
    assert!(error < 0.05, "relative error {error}");
}

#[test]
fn the_error_shrinks_with_more_data() {
    // Not a rate test, only the direction: 100 times more data must give a smaller error.
    let small: f64 = (0..4)
        .map(|s| {
            let (eta, exact) = off_nac_estimate(400, 0.2, 10 + s);
            relative_error(&eta, &exact)
        })
        .sum::<f64>()
        / 4.0;
    let (eta, exact) = off_nac_estimate(40_000, 0.2, 3);
    let large = relative_error(&eta, &exact);
    println!("mean error at 400 episodes {small:.4}, at 40,000 {large:.4}");
    assert!(large < small / 3.0);
}

#[test]
fn on_nac_without_forgetting_converges_to_the_exact_natural_gradient() {
    // With beta = 1 on-NAC keeps every episode's statistics; a step size of 1e-12 keeps theta
    // fixed to within rounding, so its last eta is the LSTD-Q(1) estimate over all episodes.
    let (mut mdp, policy, theta) = setup();
    let (exact, _, _) = mdp.exact_natural_gradient(&policy, &theta);
    let config = OnNacConfig {
        constants: LearningConstants {
            step_size: StepSize::Plain { alpha: 1e-12 },
            gamma: 1.0,
            lambda: 1.0,
            delta: 0.0,
            max_steps: 10_000,
            ..LearningConstants::default()
        },
        forgetting: 1.0,
    }
    .validate()
    .unwrap();
    let mut learner = OnNac::new(policy, theta, config).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let mut last = None;
    for _ in 0..40_000 {
        // The first few episodes may leave A singular; only the end matters.
        if let Ok(record) = learner.run_episode(&mut mdp, &mut rng) {
            last = Some(record);
        }
    }
    let eta = last.unwrap().eta().unwrap().to_vec();
    let error = relative_error(&eta, &exact);
    println!("on-NAC beta = 1: relative error {error:.4}");
    assert!(error < 0.05, "relative error {error}");
}
