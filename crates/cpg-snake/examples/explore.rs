//! Quick measurements of the gait: distance per CPG cycle, lateral slip, turn per burst.
//! `cargo run --release -p cpg-snake --example explore -- [key=value ...]`
use cpg_snake::{Point, Segment, Snake, SnakeParams, StartPose};

fn main() {
    let mut p = SnakeParams::default();
    let mut burst = 10usize;
    for a in std::env::args().skip(1) {
        let (k, v) = a.split_once('=').expect("key=value");
        let x: f64 = v.parse().expect("number");
        match k {
            "mu" => p.lateral_friction = x,
            "roll" => p.rolling_friction = x,
            "kp" => p.servo_stiffness = x,
            "kd" => p.servo_damping = x,
            "xi1" => p.xi1 = x,
            "xi3" => p.xi3 = x,
            "mass" => p.link_mass = x,
            "tmax" => p.max_torque = x,
            "sub" => p.substeps = x as usize,
            "burst" => burst = x as usize,
            _ => panic!("unknown {k}"),
        }
    }
    let walls = [Segment::new(-100.0, -100.0, 100.0, -100.0)];
    let pose = StartPose {
        head: Point::new(0.0, 0.0),
        heading: std::f64::consts::FRAC_PI_2,
        lambda: 0.0,
    };
    let mut s = Snake::new(p.clone(), &walls, pose).unwrap();
    let mut slip = 0.0;
    let mut along = 0.0;
    for cycle in 0..4 {
        let h0 = s.head();
        for _ in 0..1000 {
            s.step(0).unwrap();
            for (a, c) in s.link_velocities() {
                slip += c.abs();
                along += a.abs();
            }
        }
        let h1 = s.head();
        let ax = s.sensor().axis;
        println!(
            "cycle {cycle}: head moved ({:.3}, {:.3}) = {:.3} m, axis angle {:.2} deg",
            h1.x - h0.x,
            h1.y - h0.y,
            (h1 - h0).norm(),
            ax.y.atan2(ax.x).to_degrees()
        );
    }
    println!("mean |slip| / mean |along| = {:.3}", slip / along);
    // Turn per burst as a function of phase.
    for k in 0..12 {
        let lam = k as f64 * std::f64::consts::TAU / 12.0;
        let mut s = Snake::new(p.clone(), &walls, pose).unwrap();
        for _ in 0..2000 {
            s.step(0).unwrap();
        }
        // wait until lambda ~ lam
        let mut n = 0;
        while (s.lambda() - lam).abs() > 0.004 && n < 1000 {
            s.step(0).unwrap();
            n += 1;
        }
        let snap = s.snapshot();
        let a0 = axis_after(&mut s, 0);
        s.restore(&snap).unwrap();
        for _ in 0..burst {
            s.step(1).unwrap();
        }
        let a1 = axis_after(&mut s, burst);
        let mut d = (a1 - a0).to_degrees();
        if d > 180.0 {
            d -= 360.0
        }
        if d < -180.0 {
            d += 360.0
        }
        println!(
            "burst {burst} at lambda {:.2}: turn {:+.1} deg (left positive)",
            lam, d
        );
    }
}

/// Heading of the head's displacement over the next 2 cycles (after `done` steps already taken).
fn axis_after(s: &mut Snake, done: usize) -> f64 {
    // Run 1000 steps to settle, then measure head displacement over 1000 steps
    for _ in done..1000 {
        s.step(0).unwrap();
    }
    let h0 = s.head();
    for _ in 0..1000 {
        s.step(0).unwrap();
    }
    let h1 = s.head();
    (h1.y - h0.y).atan2(h1.x - h0.x)
}
