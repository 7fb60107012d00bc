//! One off-NAC policy-improvement iteration (Algorithm 2, lines 14-30) over K = 50 stored
//! trajectories of 3000 steps for the paper's CPG policies: the flat four-parameter policy
//! (q = 4 + 4 = 8) and the hierarchical policy training its leaf layer (q = 32 + 32 = 64).
//! Before the timed runs it prints the split between recomputing rho and the compatible
//! features and the critic (build A and b, solve). `libm_floor_3_calls_per_step` times the
//! three libm calls per stored step the iteration cannot avoid, alone, as its baseline.

// criterion_group! generates an undocumented public function.
#![allow(missing_docs)]

use std::time::Duration;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use hier_policy::{CpgObservation, FlatCpgPolicy, HierarchicalCpgPolicy, THETA_AFTER};
use nac::{
    EpisodeEnd, LearningConstants, OffNac, OffNacConfig, Par, Policy, RecordedTrajectory,
    Trajectory,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const K: usize = 50;
const T: usize = 3000;

fn learner<P: Policy<Observation = CpgObservation, Action = usize> + Clone>(
    policy: P,
    theta: Vec<f64>,
    par: Par,
) -> OffNac<P> {
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let config = OffNacConfig {
        constants: LearningConstants {
            max_steps: T,
            delta: 1e-3,
            ..LearningConstants::default()
        },
        capacity: K,
        critic_parallelism: par,
        ..OffNacConfig::default()
    };
    let mut learner =
        OffNac::new(policy.clone(), theta.clone(), config.validate().unwrap()).unwrap();
    let (e, p) = (policy.encoding_dim(), policy.value_dim());
    for episode in 0..K {
        let xi: Vec<f64> = theta
            .iter()
            .map(|t| t + rng.random_range(-0.05..0.05))
            .collect();
        let mut encodings = vec![0.0; T * e];
        let mut values = vec![0.0; (T + 1) * p];
        let mut lambda: f64 = rng.random_range(0.0..std::f64::consts::TAU);
        for t in 0..=T {
            let observation = CpgObservation {
                lambda,
                d: rng.random_range(0.1..1.1),
                nu: rng.random_range(0.0..std::f64::consts::TAU),
            };
            lambda += 2.0 * std::f64::consts::PI / 1000.0;
            if t < T {
                policy.encode(&observation, &mut encodings[t * e..(t + 1) * e]);
            }
            policy.value_features(&observation, &mut values[t * p..(t + 1) * p]);
        }
        let actions: Vec<usize> = encodings
            .chunks(e)
            .map(|x| policy.sample(&xi, x, &mut rng))
            .collect();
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
            sigma: 0.05,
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

fn report<P: Policy>(name: &str, learner: &mut OffNac<P>, block: std::ops::Range<usize>) {
    // One iteration first, untimed: it allocates the builder and the buffers and touches
    // their pages, which the steady state that criterion measures does not pay.
    learner.natural_gradient(block.clone()).unwrap();
    let (mut recompute, mut critic) = (Duration::ZERO, Duration::ZERO);
    for _ in 0..10 {
        let g = learner.natural_gradient(block.clone()).unwrap();
        recompute += g.recompute_time;
        critic += g.critic_time;
    }
    println!(
        "{name}: recompute {:.2} ms, critic {:.2} ms per iteration (mean of 10 after one untimed)",
        recompute.as_secs_f64() * 100.0,
        critic.as_secs_f64() * 100.0
    );
}

fn iteration(c: &mut Criterion) {
    let mut group = c.benchmark_group("cpg_off_nac_iteration_k50_t3000");
    group
        .sample_size(20)
        .measurement_time(Duration::from_secs(8));

    let mut flat = learner(FlatCpgPolicy::four(), THETA_AFTER.to_vec(), Par::Seq);
    report("flat-4, q = 8", &mut flat, 0..4);
    // The floor of the recomputation under the system's libm: the three calls per step the
    // iteration makes (exp and ln_1p for pi_theta and its score, exp for rho), back to back
    // over K x T arguments of the sizes they take, with nothing else.
    let arguments: Vec<f64> = {
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        (0..K * T).map(|_| rng.random_range(-12.0..0.0)).collect()
    };
    group.bench_function("libm_floor_3_calls_per_step", |b| {
        b.iter(|| {
            let mut total = 0.0;
            for &x in &arguments {
                let e = x.exp();
                total += e.ln_1p() + (0.5 * x).exp();
            }
            std::hint::black_box(total)
        })
    });
    group.bench_with_input(BenchmarkId::new("flat4", 8), &8, |b, _| {
        b.iter(|| flat.natural_gradient(0..4).unwrap())
    });

    let policy = HierarchicalCpgPolicy::new();
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut theta = policy.initial_theta([-12.0, -8.0]);
    for x in theta[2..].iter_mut() {
        *x += rng.random_range(-0.3..0.3);
    }
    let leaf_layer = policy.tree().layer_range(5);
    let mut tree = learner(policy, theta.clone(), Par::Seq);
    report(
        "hierarchical layer 5, q = 64",
        &mut tree,
        leaf_layer.clone(),
    );
    group.bench_with_input(BenchmarkId::new("hierarchical_layer5", 64), &64, |b, _| {
        b.iter(|| tree.natural_gradient(leaf_layer.clone()).unwrap())
    });
    // The same iteration with the critic's products on both cores of this machine.
    let threads = std::num::NonZeroUsize::new(2).unwrap();
    let mut tree2 = learner(policy, theta, Par::Rayon(threads));
    report(
        "hierarchical layer 5, q = 64, critic on 2 threads",
        &mut tree2,
        leaf_layer.clone(),
    );
    group.bench_with_input(
        BenchmarkId::new("hierarchical_layer5_critic_2_threads", 64),
        &64,
        |b, _| b.iter(|| tree2.natural_gradient(leaf_layer.clone()).unwrap()),
    );
    group.finish();
}

criterion_group!(benches, iteration);
criterion_main!(benches);
