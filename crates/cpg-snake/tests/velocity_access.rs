//! The contract of the velocity-only body access the simulator writes its servo and wheel
//! impulses through (`RigidBodySet::get_velocity_mut`, added by the patch in
//! `vendor/rapier2d/PATCH.md`): the same motion as a write through `&mut RigidBody`, without
//! marking the body modified, and a non-finite write still quarantined before it spreads.

use rapier2d::prelude::*;

/// Three dynamic links in a row, joined by revolute joints, with no gravity and no walls.
struct Chain {
    pipeline: PhysicsPipeline,
    integration: IntegrationParameters,
    islands: IslandManager,
    broad_phase: BroadPhaseBvh,
    narrow_phase: NarrowPhase,
    bodies: RigidBodySet,
    colliders: ColliderSet,
    impulse_joints: ImpulseJointSet,
    multibody_joints: MultibodyJointSet,
    soft_bodies: SoftBodySet,
    ccd_solver: CCDSolver,
    links: Vec<RigidBodyHandle>,
}

impl Chain {
    fn new() -> Self {
        let mut bodies = RigidBodySet::new();
        let mut colliders = ColliderSet::new();
        let mut impulse_joints = ImpulseJointSet::new();
        let mut links = Vec::new();
        for i in 0..3 {
            let h = bodies.insert(
                RigidBodyBuilder::dynamic()
                    .translation(Vector::new(0.2 * i as Real, 0.0))
                    .rotation(0.1 * i as Real)
                    .linvel(Vector::new(0.0, 0.5))
                    .can_sleep(false),
            );
            colliders.insert_with_parent(ColliderBuilder::cuboid(0.075, 0.05), h, &mut bodies);
            links.push(h);
        }
        for pair in links.windows(2) {
            let joint = RevoluteJointBuilder::new()
                .local_anchor1(Vector::new(0.1, 0.0))
                .local_anchor2(Vector::new(-0.1, 0.0));
            impulse_joints.insert(pair[0], pair[1], joint, true);
        }
        Self {
            pipeline: PhysicsPipeline::new(),
            integration: IntegrationParameters {
                dt: 0.002,
                ..IntegrationParameters::default()
            },
            islands: IslandManager::new(),
            broad_phase: BroadPhaseBvh::new(),
            narrow_phase: NarrowPhase::new(),
            bodies,
            colliders,
            impulse_joints,
            multibody_joints: MultibodyJointSet::new(),
            soft_bodies: SoftBodySet::new(),
            ccd_solver: CCDSolver::new(),
            links,
        }
    }

    fn step(&mut self) {
        self.pipeline.step(
            Vector::ZERO,
            &self.integration,
            &mut self.islands,
            &mut self.broad_phase,
            &mut self.narrow_phase,
            &mut self.bodies,
            &mut self.colliders,
            &mut self.impulse_joints,
            &mut self.multibody_joints,
            &mut self.soft_bodies,
            &mut self.ccd_solver,
            &(),
            &(),
        );
    }

    /// The bits of every link's pose and velocities.
    fn state_bits(&self) -> Vec<u32> {
        self.links
            .iter()
            .flat_map(|&h| {
                let rb = &self.bodies[h];
                let (t, r, v) = (rb.translation(), rb.rotation(), rb.linvel());
                [t.x, t.y, r.re, r.im, v.x, v.y, rb.angvel()].map(f32::to_bits)
            })
            .collect()
    }
}

/// The inputs of step `t`: a braking factor on every link's linear velocity and a torque
/// impulse pair on the first joint that changes sign now and then.
fn inputs(t: usize) -> (Real, Real) {
    let torque = if t % 37 < 20 { 2e-3 } else { -3e-3 };
    (0.995, torque)
}

#[test]
fn velocity_only_writes_move_the_chain_exactly_as_body_writes_do() {
    let (mut tracked, mut untracked) = (Chain::new(), Chain::new());
    for t in 0..400 {
        let (brake, torque) = inputs(t);
        for (k, &h) in tracked.links.clone().iter().enumerate() {
            let rb = &mut tracked.bodies[h];
            rb.set_linvel(rb.linvel() * brake, false);
            if k < 2 {
                rb.apply_torque_impulse(if k == 0 { torque } else { -torque }, false);
            }
        }
        for (k, &h) in untracked.links.clone().iter().enumerate() {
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
        assert_eq!(tracked.state_bits(), untracked.state_bits(), "step {t}");
    }
    // The writes took effect. The joints and the torque pair are internal, so they leave the
    // momentum alone, and the links have equal masses: the mean velocity is the start's
    // 0.5 m/s braked by 0.995 in each of the 400 steps, 0.0674 m/s (to f32 rounding).
    let mean_vy = untracked
        .links
        .iter()
        .map(|&h| untracked.bodies[h].linvel().y)
        .sum::<Real>()
        / 3.0;
    let expected = 0.5 * 0.995_f64.powi(400);
    assert!(
        (mean_vy as f64 - expected).abs() < 1e-4,
        "mean velocity {mean_vy}, expected {expected}"
    );
}

#[test]
fn a_non_finite_velocity_only_write_is_quarantined_before_it_spreads() {
    let mut chain = Chain::new();
    for _ in 0..10 {
        chain.step();
    }
    let bad = chain.links[0];
    chain
        .bodies
        .get_velocity_mut(bad)
        .unwrap()
        .set_linvel(Vector::new(Real::NAN, 0.0));
    chain.step();
    // Caught at the start of the step, before the joint solver could pass the NaN to the
    // neighbours: only the written body is quarantined, and the others move on finitely.
    assert_eq!(chain.pipeline.quarantine().bodies(), &[bad]);
    assert!(!chain.bodies[bad].is_enabled());
    for &h in &chain.links[1..] {
        let rb = &chain.bodies[h];
        assert!(rb.linvel().is_finite() && rb.translation().is_finite());
    }
}
