//! Control steps per second of the whole simulator (servos, wheels, physics, blow-up checks,
//! contact test and sensor) against the same bodies stepped by a bare rapier2d loop, alone
//! and with every link's velocity written each step through `&mut RigidBody` (touched) or
//! through the velocity-only access (written).
//!
//! Each iteration runs 1000 control steps from the same start state in the crank course's
//! walls (rebuilt outside the timed part), so every iteration simulates the same motion.

#![allow(missing_docs)] // criterion_group! defines an undocumented function.

use cpg_snake::{Snake, SnakeParams};
use criterion::{BatchSize, BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use std::hint::black_box;

const STEPS: u64 = 1000;

#[path = "support/bare.rs"]
mod bare;
use bare::{bare, crank_walls, start};

fn control_steps(c: &mut Criterion) {
    let walls = crank_walls();
    let mut group = c.benchmark_group("control_steps");
    group.throughput(Throughput::Elements(STEPS));
    for substeps in [1usize, 4] {
        let params = SnakeParams {
            substeps,
            ..SnakeParams::default()
        };
        group.bench_with_input(
            BenchmarkId::new("environment", substeps),
            &params,
            |b, p| {
                b.iter_batched(
                    || Snake::new(p.clone(), &walls, start()).unwrap(),
                    |mut snake| {
                        let mut acc = 0.0;
                        for _ in 0..STEPS {
                            let r = snake.step(0).unwrap();
                            let obs = snake.observe();
                            acc += obs.d + obs.nu + f64::from(u8::from(r.contact));
                        }
                        black_box(acc)
                    },
                    BatchSize::LargeInput,
                )
            },
        );
        group.bench_with_input(
            BenchmarkId::new("bare_rapier", substeps),
            &params,
            |b, p| {
                b.iter_batched(
                    || bare(p, &walls),
                    |mut w| {
                        for _ in 0..STEPS * p.substeps as u64 {
                            w.step();
                        }
                        black_box(w.bodies.len())
                    },
                    BatchSize::LargeInput,
                )
            },
        );
        // The velocity-only access exists only in the patched rapier2d (`patched-rapier`).
        let loops: &[(&str, bool)] = if cfg!(feature = "patched-rapier") {
            &[
                ("bare_rapier_touched", false),
                ("bare_rapier_written", true),
            ]
        } else {
            &[("bare_rapier_touched", false)]
        };
        for &(name, written) in loops {
            group.bench_with_input(BenchmarkId::new(name, substeps), &params, |b, p| {
                b.iter_batched(
                    || bare(p, &walls),
                    |mut w| {
                        let links = w.links();
                        for _ in 0..STEPS * p.substeps as u64 {
                            // Write every link's velocity as the servos and wheels do, through
                            // `&mut RigidBody` (touched) or the velocity-only access (written).
                            if written {
                                #[cfg(feature = "patched-rapier")]
                                w.write(&links);
                            } else {
                                w.touch(&links);
                            }
                            w.step();
                        }
                        black_box(w.bodies.len())
                    },
                    BatchSize::LargeInput,
                )
            });
        }
    }
    group.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default();
    targets = control_steps
}
criterion_main!(benches);
