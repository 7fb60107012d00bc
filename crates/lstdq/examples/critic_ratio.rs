//! The critic build + solve against the bare faer product, as the fastest of many alternating
//! repetitions (the minimum is the figure least disturbed by other work on a shared machine).
//! `cargo run --release -p lstdq --example critic_ratio -- [repetitions] [block columns] [q]`
//! (block columns 0: the default; q: one dimension instead of 8, 32 and 64).

use faer::linalg::matmul::matmul;
use faer::{Accum, Mat, Par};
use lstdq::{AdvantageTrajectory, EpisodeEnd, LstdParams, StatisticsBuilder};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::hint::black_box;
use std::time::Instant;

const K: usize = 50;
const T: usize = 3000;

/// State features, advantage features, rewards and rho of one episode.
type Episode = (Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>);

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let reps: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(30);
    let cols: Option<usize> = args.get(2).and_then(|s| s.parse().ok()).filter(|&c| c > 0);
    let dims: Vec<usize> = match args.get(3).and_then(|s| s.parse().ok()) {
        Some(q) => vec![q],
        None => vec![8, 32, 64],
    };
    for q in dims {
        let (p, m) = (q / 2, q - q / 2);
        let mut rng = ChaCha8Rng::seed_from_u64(q as u64);
        let data: Vec<Episode> = (0..K)
            .map(|_| {
                (
                    (0..(T + 1) * p)
                        .map(|_| rng.random_range(0.0..1.0))
                        .collect(),
                    (0..T * m).map(|_| rng.random_range(-1.0..1.0)).collect(),
                    (0..T)
                        .map(|_| if rng.random_bool(0.01) { -1.0 } else { 0.0 })
                        .collect(),
                    (0..T).map(|_| rng.random_range(0.9..1.1)).collect(),
                )
            })
            .collect();
        let params = LstdParams::new(0.999, 0.999, 1e-6).unwrap();
        let mut builder = StatisticsBuilder::new(q, params).unwrap();
        if let Some(c) = cols {
            builder = builder.with_block_columns(c).unwrap();
        }
        let n = K * T;
        let z = Mat::<f64>::from_fn(q, n, |_, _| rng.random_range(-1.0..1.0));
        let d = Mat::<f64>::from_fn(q, n, |_, _| rng.random_range(-1.0..1.0));
        let mut a = Mat::<f64>::zeros(q, q);
        let (mut best_build, mut best_bare) = (f64::INFINITY, f64::INFINITY);
        for _ in 0..reps {
            let start = Instant::now();
            for (psi, adv, r, rho) in &data {
                let traj = AdvantageTrajectory::new(p, psi, m, adv, r, EpisodeEnd::Truncated)
                    .with_rho(rho);
                builder.add_advantage(&traj).unwrap();
            }
            black_box(builder.finish().solve(params.delta()).unwrap());
            best_build = best_build.min(start.elapsed().as_secs_f64());
            let start = Instant::now();
            matmul(
                a.as_mut(),
                Accum::Replace,
                z.as_ref(),
                d.as_ref().transpose(),
                1.0,
                Par::Seq,
            );
            black_box(a[(0, 0)]);
            best_bare = best_bare.min(start.elapsed().as_secs_f64());
        }
        println!(
            "q = {q:2}: build + solve {:7.3} ms, bare product {:7.3} ms, ratio {:.2} (block {})",
            best_build * 1e3,
            best_bare * 1e3,
            best_build / best_bare,
            builder.block_columns()
        );
    }
}
