//! How far rapier's joints let the links drift apart, and how fast the simulator runs, for a
//! given number of solver iterations per physics step (`SnakeParams::solver_iterations`).
//!
//! The robot starts in the crank walls and fires a burst of 10 impulses every 700 control
//! steps (the violent shape changes that load the joints most). After every control step the
//! gap between the two anchor points of each joint (the end midpoints of the links it joins,
//! which a rigid joint keeps together) is measured; the mean and the largest gap over all
//! joints and steps are printed, with the wall time of the steps.
//!
//! `cargo run --release -p cpg-snake --example joint_error -- [iterations] [steps]` (default: the
//! simulator's default of 1 iteration, 100000 steps)

// Only the walls and the start pose of the benchmarks' support module are used here.
#[allow(dead_code)]
#[path = "../benches/support/bare.rs"]
mod bare;

use cpg_snake::{Snake, SnakeParams};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let iterations: usize = args
        .first()
        .map(|s| s.parse())
        .transpose()?
        .unwrap_or(SnakeParams::default().solver_iterations);
    let steps: usize = args
        .get(1)
        .map(|s| s.parse())
        .transpose()?
        .unwrap_or(100_000);
    let walls = bare::crank_walls();
    let params = SnakeParams {
        solver_iterations: iterations,
        ..SnakeParams::default()
    };
    let half = 0.5 * params.link_length;
    let mut snake = Snake::new(params, &walls, bare::start())?;
    let (mut largest, mut sum, mut count) = (0.0f64, 0.0f64, 0usize);
    let mut physics = std::time::Duration::ZERO;
    for k in 0..steps {
        let action = usize::from(k % 700 < 10);
        let start = std::time::Instant::now();
        snake.step(action)?;
        physics += start.elapsed();
        for pair in snake.link_poses().windows(2) {
            let (ahead, behind) = (&pair[0], &pair[1]);
            let tail_end_of_ahead = (
                ahead.centre.x - half * ahead.angle.cos(),
                ahead.centre.y - half * ahead.angle.sin(),
            );
            let head_end_of_behind = (
                behind.centre.x + half * behind.angle.cos(),
                behind.centre.y + half * behind.angle.sin(),
            );
            let gap = (tail_end_of_ahead.0 - head_end_of_behind.0)
                .hypot(tail_end_of_ahead.1 - head_end_of_behind.1);
            largest = largest.max(gap);
            sum += gap;
            count += 1;
        }
    }
    println!(
        "solver iterations {iterations}: joint gap mean {:.2e} m, largest {:.2e} m over {steps} control steps; {:.0} control steps/s",
        sum / count as f64,
        largest,
        steps as f64 / physics.as_secs_f64()
    );
    Ok(())
}
