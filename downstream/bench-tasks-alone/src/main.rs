//! A short crank-course episode with bench-tasks alone: the robot in the course of figure 3,
//! driven by the paper's learned impulse policy (eq. 28-30 with theta_after), for one episode
//! of the paper's rules (3000 control steps unless the robot runs into a wall first).

use bench_tasks::calibration::{THETA_AFTER, impulse_probability};
use bench_tasks::{CrankConfig, CrankTask};

/// Uniform numbers in [0, 1) from a seeded splitmix64, so that the example needs no crate
/// beyond bench-tasks.
struct Uniform(u64);

impl Uniform {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        (z ^ (z >> 31)) as f64 / 2f64.powi(64)
    }
}

fn main() -> Result<(), bench_tasks::TaskError> {
    let mut task = CrankTask::new(CrankConfig::default(), 7)?;
    let mut uniform = Uniform(8);
    let mut obs = task.begin_episode()?.observation;
    let (mut steps, mut impulses, mut passes, mut reward) = (0, 0, 0, 0.0);
    let mut best = 0.0_f64;
    loop {
        // eq. 28: a ~ Bernoulli(p).
        let action = usize::from(uniform.next() < impulse_probability(&THETA_AFTER, &obs));
        let out = task.step(action)?;
        steps += 1;
        impulses += action;
        passes += usize::from(out.passed);
        reward += out.reward;
        best = best.max(out.progress);
        obs = out.observation;
        if let Some(end) = out.end {
            println!(
                "bench-tasks alone: the episode ended ({end:?}) after {steps} control steps, \
                 {impulses} impulses, {passes} passes, reward {reward}, {best:.2} m along the \
                 centre line at most"
            );
            break;
        }
    }
    assert!(best > 1.0, "the robot went up the course");
    Ok(())
}
