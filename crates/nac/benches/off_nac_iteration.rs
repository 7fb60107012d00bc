//! One off-NAC policy-improvement iteration (Algorithm 2, lines 14-30: recompute rho and the
//! compatible features of every stored trajectory, build the statistics, solve) over K = 50
//! stored trajectories of 3000 steps, for a linear softmax policy with p = m = q / 2 at
//! q = 8 and q = 64. The CPG policies themselves are benchmarked in hier-policy.

// criterion_group! generates an undocumented public function.
#![allow(missing_docs)]

use std::time::Duration;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use nac::{
    EpisodeEnd, LearningConstants, LinearSoftmax, OffNac, OffNacConfig, Policy, RecordedTrajectory,
    Trajectory,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const K: usize = 50;
const T: usize = 3000;

fn learner(features: usize) -> OffNac<LinearSoftmax> {
    let policy = LinearSoftmax::new(2, features).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let theta: Vec<f64> = (0..features).map(|_| rng.random_range(-0.5..0.5)).collect();
    let config = OffNacConfig {
        constants: LearningConstants {
            max_steps: T,
            delta: 1e-3,
            ..LearningConstants::default()
        },
        capacity: K,
        ..OffNacConfig::default()
    };
    let mut learner = OffNac::new(policy, theta.clone(), config.validate().unwrap()).unwrap();
    for episode in 0..K {
        // Behaviour parameters near theta, random normalised-Gaussian-like features.
        let xi: Vec<f64> = theta
            .iter()
            .map(|t| t + rng.random_range(-0.1..0.1))
            .collect();
        let mut encodings = vec![0.0; T * features];
        for row in encodings.chunks_mut(features) {
            let total: f64 = row
                .iter_mut()
                .map(|x| {
                    *x = rng.random::<f64>();
                    *x
                })
                .sum();
            row.iter_mut().for_each(|x| *x /= total);
        }
        let actions: Vec<usize> = encodings
            .chunks(features)
            .map(|e| policy.sample(&xi, e, &mut rng))
            .collect();
        let mut values = encodings.clone();
        values.extend_from_slice(&encodings[..features]);
        let rewards: Vec<f64> = (0..T)
            .map(|_| {
                if rng.random::<f64>() < 0.01 {
                    -1.0
                } else {
                    0.0
                }
            })
            .collect();
        let recorded = RecordedTrajectory {
            episode,
            behaviour_theta: &xi,
            sigma: 0.1,
            encodings: &encodings,
            actions: &actions,
            behaviour_log_probabilities: None,
            value_features: &values,
            rewards: &rewards,
            info: None,
            end: EpisodeEnd::Truncated,
        };
        learner
            .push_trajectory(Trajectory::from_recorded(&recorded, &policy).unwrap())
            .unwrap();
    }
    learner
}

fn iteration(c: &mut Criterion) {
    let mut group = c.benchmark_group("off_nac_iteration_linear_softmax_k50_t3000");
    group
        .sample_size(20)
        .measurement_time(Duration::from_secs(6));
    for q in [8usize, 64] {
        let mut learner = learner(q / 2);
        // The split between recomputation and critic, averaged over 10 iterations.
        let (mut recompute, mut critic) = (Duration::ZERO, Duration::ZERO);
        for _ in 0..10 {
            let g = learner.natural_gradient(0..q / 2).unwrap();
            recompute += g.recompute_time;
            critic += g.critic_time;
        }
        println!(
            "q = {q}: recompute {:.2} ms, critic {:.2} ms per iteration",
            recompute.as_secs_f64() * 100.0,
            critic.as_secs_f64() * 100.0
        );
        group.bench_with_input(BenchmarkId::from_parameter(q), &q, |b, &q| {
            b.iter(|| learner.natural_gradient(0..q / 2).unwrap())
        });
    }
    group.finish();
}

criterion_group!(benches, iteration);
criterion_main!(benches);
