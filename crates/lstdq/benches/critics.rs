//! Building and solving off-policy LSTD-Q(lambda) for K = 50 trajectories of T = 3000
//! (N = 150,000 samples), against one bare faer product of the same shapes (q x N times N x q)
//! measured in the same run; and one Sherman-Morrison update.

#![allow(missing_docs)] // criterion_group! defines an undocumented function.

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use faer::linalg::matmul::matmul;
use faer::{Accum, Mat, Par};
use lstdq::{AdvantageTrajectory, EpisodeEnd, LstdParams, RecursiveInverse, StatisticsBuilder};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::hint::black_box;

const K: usize = 50;
const T: usize = 3000;

struct Data {
    psi: Vec<f64>,
    adv: Vec<f64>,
    rewards: Vec<f64>,
    rho: Vec<f64>,
}

fn data(p: usize, m: usize, seed: u64) -> Vec<Data> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..K)
        .map(|_| Data {
            psi: (0..(T + 1) * p)
                .map(|_| rng.random_range(0.0..1.0))
                .collect(),
            adv: (0..T * m).map(|_| rng.random_range(-1.0..1.0)).collect(),
            rewards: (0..T)
                .map(|_| if rng.random_bool(0.01) { -1.0 } else { 0.0 })
                .collect(),
            rho: (0..T).map(|_| rng.random_range(0.9..1.1)).collect(),
        })
        .collect()
}

fn build_and_solve(c: &mut Criterion) {
    let mut group = c.benchmark_group("lstdq_build_solve_K50_T3000");
    group.sample_size(10);
    group.throughput(Throughput::Elements((K * T) as u64));
    for q in [8usize, 32, 64] {
        let (p, m) = (q / 2, q - q / 2);
        let trajectories = data(p, m, q as u64);
        let params = LstdParams::new(0.999, 0.999, 1e-6).unwrap();
        let mut builder = StatisticsBuilder::new(q, params).unwrap();
        group.bench_with_input(BenchmarkId::new("off_policy_lstd_q", q), &q, |b, _| {
            b.iter(|| {
                for d in &trajectories {
                    let traj = AdvantageTrajectory::new(
                        p,
                        &d.psi,
                        m,
                        &d.adv,
                        &d.rewards,
                        EpisodeEnd::Truncated,
                    )
                    .with_rho(&d.rho);
                    builder.add_advantage(&traj).unwrap();
                }
                let stats = builder.finish();
                black_box(stats.solve(params.delta()).unwrap())
            })
        });
        // The baseline: one bare product q x N times N x q of the same shapes.
        let n = K * T;
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let z = Mat::<f64>::from_fn(q, n, |_, _| rng.random_range(-1.0..1.0));
        let d = Mat::<f64>::from_fn(q, n, |_, _| rng.random_range(-1.0..1.0));
        let mut a = Mat::<f64>::zeros(q, q);
        group.bench_with_input(BenchmarkId::new("bare_faer_product", q), &q, |b, _| {
            b.iter(|| {
                matmul(
                    a.as_mut(),
                    Accum::Replace,
                    z.as_ref(),
                    d.as_ref().transpose(),
                    1.0,
                    Par::Seq,
                );
                black_box(a[(0, 0)])
            })
        });
    }
    group.finish();
}

/// One iteration applies B <- B + x y' and then B <- B - x y': two updates that return B to
/// where it was, so that the inverse neither grows nor decays into subnormal numbers over
/// millions of iterations. The time per update is half the time per iteration.
fn sherman_morrison(c: &mut Criterion) {
    let mut group = c.benchmark_group("sherman_morrison_update_pair");
    for q in [8usize, 64] {
        let mut rng = ChaCha8Rng::seed_from_u64(q as u64);
        let x: Vec<f64> = (0..q).map(|_| rng.random_range(-0.1..0.1)).collect();
        let y: Vec<f64> = (0..q).map(|_| rng.random_range(-0.1..0.1)).collect();
        let minus_y: Vec<f64> = y.iter().map(|v| -v).collect();
        let mut inv = RecursiveInverse::new(q, 1.0).unwrap();
        group.throughput(Throughput::Elements(2));
        group.bench_with_input(BenchmarkId::from_parameter(q), &q, |b, _| {
            b.iter(|| {
                inv.rank_one_update(&x, &y).unwrap();
                inv.rank_one_update(&x, &minus_y).unwrap();
            })
        });
        black_box(inv.inverse()[0]);
    }
    group.finish();
}

criterion_group!(benches, build_and_solve, sherman_morrison);
criterion_main!(benches);
