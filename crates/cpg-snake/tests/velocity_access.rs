//! The contract of the velocity-only body access the simulator writes its servo and wheel
//! impulses through (`RigidBodySet::get_velocity_mut`, added by the patch in
//! `vendor/rapier2d/PATCH.md`): the same motion as a write through `&mut RigidBody`, without
//! marking the body modified, and a non-finite write still quarantined before it spreads.
//!
//! Both tests run on the bare rapier world with the robot's ten jointed links in the crank
//! walls, gliding up the corridor at 0.5 m/s. They need the patched rapier2d, so they build
//! only with the `patched-rapier` feature (which this crate's tests have inside the workspace).
#![cfg(feature = "patched-rapier")]

#[path = "../benches/support/bare.rs"]
#[allow(dead_code)] // The benchmark's loops (`touch`, `write`) are not used here.
mod bare;

use cpg_snake::SnakeParams;
use rapier2d::prelude::*;

/// The inputs of step `t`: a braking factor on every link's linear velocity, and a torque
/// impulse pair on the head joint whose sign changes now and then.
fn inputs(t: usize) -> (Real, Real) {
    let torque = if t % 37 < 20 { 2e-4 } else { -3e-4 };
    (0.995, torque)
}

/// The bits of every link's pose and velocities.
fn state_bits(w: &bare::Bare, links: &[RigidBodyHandle]) -> Vec<u32> {
    links
        .iter()
        .flat_map(|&h| {
            let rb = &w.bodies[h];
            let (t, r, v) = (rb.translation(), rb.rotation(), rb.linvel());
            [t.x, t.y, r.re, r.im, v.x, v.y, rb.angvel()].map(f32::to_bits)
        })
        .collect()
}

#[test]
fn velocity_only_writes_move_the_links_exactly_as_body_writes_do() {
    let (params, walls) = (SnakeParams::default(), bare::crank_walls());
    let mut tracked = bare::bare(&params, &walls);
    let mut untracked = bare::bare(&params, &walls);
    let links = tracked.links();
    let n = links.len();
    for t in 0..400 {
        let (brake, torque) = inputs(t);
        for (k, &h) in links.iter().enumerate() {
            let rb = &mut tracked.bodies[h];
            rb.set_linvel(rb.linvel() * brake, false);
            if k < 2 {
                rb.apply_torque_impulse(if k == 0 { torque } else { -torque }, false);
            }
        }
        for (k, &h) in links.iter().enumerate() {
            let mut rb = untracked.bodies.get_velocity_mut(h).unwrap();
            let v = rb.linvel();
            rb.set_linvel(v * brake);
            if k < 2 {
                rb.apply_torque_impulse(if k == 0 { torque } else { -torque });
            }
        }
        tracked.step();
        untracked.step();
        // Bit for bit: the untracked world reuses its joint assembly, the tracked one rebuilds
        // it every step, and the assembly does not depend on the velocities.
        assert_eq!(
            state_bits(&tracked, &links),
            state_bits(&untracked, &links),
            "step {t}"
        );
    }
    // The writes took effect. The joints and the torque pair are internal, so they leave the
    // momentum alone (the links stay clear of the walls), and the links have equal masses:
    // the mean velocity is the start's 0.5 m/s up the corridor braked by 0.995 in each of the
    // 400 steps, 0.0674 m/s (to f32 rounding).
    let mean_vy = links
        .iter()
        .map(|&h| untracked.bodies[h].linvel().y as f64)
        .sum::<f64>()
        / n as f64;
    let expected = 0.5 * 0.995_f64.powi(400);
    assert!(
        (mean_vy - expected).abs() < 1e-4,
        "mean velocity {mean_vy}, expected {expected}"
    );
}

#[test]
fn a_non_finite_velocity_only_write_is_quarantined_before_it_spreads() {
    let mut w = bare::bare(&SnakeParams::default(), &bare::crank_walls());
    let links = w.links();
    for _ in 0..10 {
        w.step();
    }
    let bad = links[0];
    w.bodies
        .get_velocity_mut(bad)
        .unwrap()
        .set_linvel(Vector::new(Real::NAN, 0.0));
    w.step();
    // Caught at the start of the step, before the joint solver could pass the NaN to the
    // neighbours: only the written body is quarantined, and the others move on finitely.
    assert_eq!(w.quarantined(), &[bad]);
    assert!(!w.bodies[bad].is_enabled());
    for &h in &links[1..] {
        let rb = &w.bodies[h];
        assert!(rb.linvel().is_finite() && rb.translation().is_finite());
    }
}
