//! Prints the calibration numbers of `docs/simulator.md`: ten seeded rollouts of each
//! controller in the crank course.
//!
//! `cargo run --release -p bench-tasks --example calibrate -- [steps] [seeds] [which]`
use bench_tasks::CrankConfig;
use bench_tasks::calibration::{
    Controller, NeverTurn, PaperPolicy, RolloutSummary, THETA_AFTER, THETA_BEFORE, WallAvoider,
    rollout,
};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let steps: usize = args
        .first()
        .map(|s| s.parse())
        .transpose()?
        .unwrap_or(20_000);
    let seeds: u64 = args.get(1).map(|s| s.parse()).transpose()?.unwrap_or(10);
    let which = args.get(2).cloned().unwrap_or_else(|| "all".into());
    let mut config = CrankConfig::default();
    for kv in args.iter().skip(3) {
        let (k, v) = kv.split_once('=').ok_or("expected key=value")?;
        let x: f64 = v.parse()?;
        let p = &mut config.snake;
        match k {
            "mu" => p.lateral_friction = x,
            "roll" => p.rolling_friction = x,
            "kp" => p.servo_stiffness = x,
            "kd" => p.servo_damping = x,
            "tmax" => p.max_torque = x,
            "mass" => p.link_mass = x,
            "omega0" => p.omega0 = x,
            "xi3" => p.xi3 = x,
            "iters" => p.solver_iterations = x as usize,
            _ => return Err(format!("unknown key {k}").into()),
        }
    }
    let run = |name: &str,
               c: &mut dyn FnMut(u64) -> Result<RolloutSummary, bench_tasks::TaskError>|
     -> Result<(), Box<dyn std::error::Error>> {
        if which != "all" && which != name {
            return Ok(());
        }
        let mut passed = 0;
        for seed in 0..seeds {
            let s = c(seed)?;
            if s.first_pass_step.is_some() {
                passed += 1;
            }
            println!(
                "{name:>8} seed {seed}: steps {:>6} first pass {:>6?} passes {} first contact {:>6?} contact steps {:>5} impulses {:>4} max progress {:.2}",
                s.steps,
                s.first_pass_step,
                s.passes,
                s.first_contact_step,
                s.contact_steps,
                s.impulses,
                s.max_progress
            );
        }
        println!("{name:>8}: passed {passed}/{seeds}");
        Ok(())
    };
    fn go<C: Controller>(
        config: &CrankConfig,
        seed: u64,
        mut c: C,
        steps: usize,
    ) -> Result<RolloutSummary, bench_tasks::TaskError> {
        rollout(config, seed, &mut c, steps, false)
    }
    run("after", &mut |s| {
        go(&config, s, PaperPolicy { theta: THETA_AFTER }, steps)
    })?;
    run("before", &mut |s| {
        go(
            &config,
            s,
            PaperPolicy {
                theta: THETA_BEFORE,
            },
            steps,
        )
    })?;
    run("avoider", &mut |s| {
        go(&config, s, WallAvoider::default(), steps)
    })?;
    run("never", &mut |s| go(&config, s, NeverTurn, steps))?;
    Ok(())
}
