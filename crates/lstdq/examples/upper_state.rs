//! The cost of scalar code right after a faer product, with and without the clearing that the
//! builder does after each of its products (`docs/critics.md`, "The upper register state").
//!
//! Three cases, each timing the same scalar loop (an `exp` and an `ln_1p` per element, 3000
//! elements, as in the recomputation of rho) after:
//! - nothing: no product at all;
//! - a bare faer product (q x 256 times 256 x (q + 1), the builder's block shape at q = 8);
//! - one block pushed through a `StatisticsBuilder` and `finish()`, which multiplies the same
//!   shapes with faer and then clears the registers' upper halves.
//!
//! `cargo run --release -p lstdq --example upper_state -- [repetitions]` prints the mean
//! nanoseconds per element of each case, alternating them so that other work on the machine
//! disturbs all three alike.

use faer::linalg::matmul::matmul;
use faer::{Accum, Mat, MatRef, Par};
use lstdq::{EpisodeEnd, LstdParams, QTrajectory, StatisticsBuilder};
use std::hint::black_box;
use std::time::Instant;

const Q: usize = 8;
const COLUMNS: usize = 256;
const ELEMENTS: usize = 3000;

fn scalar(x: &[f64]) -> f64 {
    x.iter()
        .map(|&v| (v * 1e-3).exp() + (v * 1e-3).ln_1p())
        .sum()
}

fn main() {
    let repetitions: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(200);
    let z = vec![0.5; Q * COLUMNS];
    let d = vec![0.25; (Q + 1) * COLUMNS];
    let mut a = Mat::<f64>::zeros(Q, Q + 1);
    let x: Vec<f64> = (0..ELEMENTS).map(|i| i as f64 * 0.37).collect();
    // One trajectory that fills exactly one block of the builder.
    let features: Vec<f64> = (0..(COLUMNS + 1) * Q)
        .map(|i| (i % 7) as f64 * 0.1)
        .collect();
    let rewards = vec![0.0; COLUMNS];
    let params = LstdParams::new(0.99, 0.9, 1e-6).expect("valid constants");
    let mut builder = StatisticsBuilder::new(Q, params)
        .expect("q = 8")
        .with_block_columns(COLUMNS)
        .expect("small blocks");
    let mut seconds = [0.0; 3];
    let mut total = 0.0;
    for _ in 0..repetitions {
        for (case, slot) in seconds.iter_mut().enumerate() {
            match case {
                1 => {
                    let zm = MatRef::from_column_major_slice(&z, Q, COLUMNS);
                    let dm = MatRef::from_column_major_slice(&d, Q + 1, COLUMNS);
                    matmul(a.as_mut(), Accum::Add, zm, dm.transpose(), 1.0, Par::Seq);
                }
                2 => {
                    let trajectory =
                        QTrajectory::new(Q, &features, &rewards, EpisodeEnd::Truncated);
                    builder.add(&trajectory).expect("valid trajectory");
                    total += builder.finish().b()[0];
                }
                _ => {}
            }
            let clock = Instant::now();
            total += scalar(black_box(&x));
            *slot += clock.elapsed().as_secs_f64();
        }
    }
    let per_element = |s: f64| s / (repetitions * ELEMENTS) as f64 * 1e9;
    println!(
        "ns per element: no product {:.1}, after a bare faer product {:.1}, after the builder's product {:.1} (checksum {total:.3e})",
        per_element(seconds[0]),
        per_element(seconds[1]),
        per_element(seconds[2])
    );
}
