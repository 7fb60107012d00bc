//! Learning works on a small task, and reuse pays: on a chain walk off-NAC improves the
//! return from a poor start within a few dozen episodes, and K = 10 stored trajectories need
//! fewer episodes than K = 1 over the same seeds.

mod common;

use common::Chain;
use nac::{
    Learner, LearningConstants, LinearSoftmax, OffNac, OffNacConfig, OnNac, OnNacConfig, StepSize,
};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// Chain of 8 positions, slip 0.1, at most 60 steps; tabular softmax with theta_0 = 1 for
/// "left" in every state (pi(right) = 0.27), so the first episodes mostly time out at -60.
/// The best policy takes 7 / 0.8 = 8.75 steps on average.
const LENGTH: usize = 8;
const THETA0: f64 = 1.0;
const THRESHOLD: f64 = -15.0;
const EPISODES: usize = 60;

fn config(capacity: usize) -> OffNacConfig {
    OffNacConfig {
        constants: LearningConstants {
            step_size: StepSize::Normalised { alpha: 1.0 },
            gamma: 0.99,
            lambda: 0.5,
            delta: 1e-2,
            max_steps: 60,
            ..LearningConstants::default()
        },
        capacity,
        initial_trajectories: 0,
        iterations: 1,
        ..OffNacConfig::default()
    }
}

fn returns(capacity: usize, seed: u64) -> Vec<f64> {
    let mut env = Chain::new(LENGTH, 0.1);
    let policy = LinearSoftmax::new(2, LENGTH - 1).unwrap();
    let mut learner = OffNac::new(
        policy,
        vec![THETA0; LENGTH - 1],
        config(capacity).validate().unwrap(),
    )
    .unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..EPISODES)
        .map(|_| {
            learner
                .run_episode(&mut env, &mut rng)
                .unwrap()
                .total_reward
        })
        .collect()
}

/// The first episode count after which the mean return of the last five episodes reaches
/// the threshold (EPISODES + 1 if never).
fn episodes_to_threshold(returns: &[f64]) -> usize {
    (4..returns.len())
        .find(|&i| returns[i - 4..=i].iter().sum::<f64>() / 5.0 >= THRESHOLD)
        .map_or(returns.len() + 1, |i| i + 1)
}

#[test]
fn off_nac_learns_the_chain_and_reuse_pays() {
    // Ten fixed seeds, the same for both K. In the trial that fixed these settings the means
    // were 22.8 episodes (K = 1) and 11.5 (K = 10); the test asserts only the ordering, a
    // poor start and success within 40 episodes for every K = 10 run.
    let mut k1 = Vec::new();
    let mut k10 = Vec::new();
    for seed in 0..10 {
        let r1 = returns(1, seed);
        let r10 = returns(10, seed);
        let start: f64 = r10[..3].iter().sum::<f64>() / 3.0;
        assert!(
            start < -35.0,
            "seed {seed}: the start is not poor ({start})"
        );
        k1.push(episodes_to_threshold(&r1));
        k10.push(episodes_to_threshold(&r10));
    }
    let mean = |v: &[usize]| v.iter().sum::<usize>() as f64 / v.len() as f64;
    println!(
        "episodes to a 5-episode mean return >= {THRESHOLD}: K = 1 {k1:?} (mean {:.1}), K = 10 {k10:?} (mean {:.1})",
        mean(&k1),
        mean(&k10)
    );
    assert!(k10.iter().all(|&e| e <= 40), "K = 10: {k10:?}");
    assert!(mean(&k10) < mean(&k1), "K = 10 {k10:?} vs K = 1 {k1:?}");
}

#[test]
fn on_nac_without_forgetting_is_off_nac_with_one_trajectory() {
    // With beta = 0, K = 1, M = 1 and sigma = 0 the two algorithms estimate from exactly the
    // same data (rho = 1 for the single, current-policy trajectory), so with the same seed
    // they must follow the same theta sequence.
    let policy = LinearSoftmax::new(2, LENGTH - 1).unwrap();
    let mut off = OffNac::new(
        policy,
        vec![THETA0; LENGTH - 1],
        config(1).validate().unwrap(),
    )
    .unwrap();
    let on_config = OnNacConfig {
        constants: LearningConstants {
            step_size: StepSize::Normalised { alpha: 1.0 },
            gamma: 0.99,
            lambda: 0.5,
            delta: 1e-2,
            max_steps: 60,
            ..LearningConstants::default()
        },
        forgetting: 0.0,
    };
    let mut on = OnNac::new(
        policy,
        vec![THETA0; LENGTH - 1],
        on_config.validate().unwrap(),
    )
    .unwrap();
    let (mut env_a, mut env_b) = (Chain::new(LENGTH, 0.1), Chain::new(LENGTH, 0.1));
    let (mut rng_a, mut rng_b) = (ChaCha8Rng::seed_from_u64(5), ChaCha8Rng::seed_from_u64(5));
    for episode in 0..30 {
        let a = off.run_episode(&mut env_a, &mut rng_a).unwrap();
        let b = on.run_episode(&mut env_b, &mut rng_b).unwrap();
        assert_eq!(a.total_reward, b.total_reward, "episode {episode}");
        for (x, y) in a.theta.iter().zip(&b.theta) {
            assert!((x - y).abs() < 1e-9, "episode {episode}: {x} vs {y}");
        }
    }
}

#[test]
fn the_split_half_diagnostic_leaves_the_learning_unchanged() {
    // Two learners from one seed, one of them asked for the split-half cosine after every
    // episode with a generator of its own: the same returns and theta throughout.
    let policy = LinearSoftmax::new(2, LENGTH - 1).unwrap();
    let make = || {
        OffNac::new(
            policy,
            vec![THETA0; LENGTH - 1],
            config(10).validate().unwrap(),
        )
    };
    let (mut plain, mut probed) = (make().unwrap(), make().unwrap());
    let (mut env_a, mut env_b) = (Chain::new(LENGTH, 0.1), Chain::new(LENGTH, 0.1));
    let (mut rng_a, mut rng_b) = (ChaCha8Rng::seed_from_u64(9), ChaCha8Rng::seed_from_u64(9));
    let mut probe_rng = ChaCha8Rng::seed_from_u64(77);
    let mut cosines = Vec::new();
    for episode in 0..25 {
        let a = plain.run_episode(&mut env_a, &mut rng_a).unwrap();
        let b = probed.run_episode(&mut env_b, &mut rng_b).unwrap();
        let before = probed.theta().to_vec();
        let c = probed
            .split_half_cosine(0..LENGTH - 1, &mut probe_rng)
            .unwrap();
        assert_eq!(probed.theta(), &before[..]);
        // One stored trajectory cannot be split.
        assert_eq!(c.is_none(), episode == 0, "episode {episode}: {c:?}");
        if let Some(c) = c {
            assert!((-1.0..=1.0).contains(&c), "{c}");
            cosines.push(c);
        }
        assert_eq!((a.total_reward, &a.theta), (b.total_reward, &b.theta));
    }
    // The halves of one store estimate roughly the same direction once it is full: on this
    // chain both push "right" in most states.
    let late = &cosines[cosines.len() - 10..];
    assert!(late.iter().sum::<f64>() / 10.0 > 0.5, "{cosines:?}");
    assert!(
        probed.split_half_cosine(0..LENGTH, &mut probe_rng).is_err(),
        "a block beyond the parameters"
    );
}
