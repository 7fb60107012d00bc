//! Control steps per second of the whole simulator (servos, wheels, physics, blow-up checks,
//! contact test and sensor) against the same bodies stepped by a bare rapier2d loop.
//!
//! Each iteration runs 1000 control steps from the same start state in the crank course's
//! walls (rebuilt outside the timed part), so every iteration simulates the same motion.

#![allow(missing_docs)] // criterion_group! defines an undocumented function.

use cpg_snake::{Point, Segment, Snake, SnakeParams, StartPose};
use criterion::{BatchSize, BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use rapier2d::prelude::*;
use std::f64::consts::FRAC_PI_2;
use std::hint::black_box;

const STEPS: u64 = 1000;

fn crank_walls() -> Vec<Segment> {
    let left = [
        (-1.0, -3.0),
        (-1.0, 2.0),
        (1.0, 4.0),
        (4.0, 4.0),
        (5.0, 5.0),
        (5.0, 8.0),
    ];
    let right = [
        (1.0, -3.0),
        (1.0, 1.0),
        (2.0, 2.0),
        (5.0, 2.0),
        (7.0, 4.0),
        (7.0, 8.0),
    ];
    let mut w = Vec::new();
    for chain in [&left, &right] {
        for p in chain.windows(2) {
            w.push(Segment::new(p[0].0, p[0].1, p[1].0, p[1].1));
        }
    }
    w.push(Segment::new(-1.0, -3.0, 1.0, -3.0));
    w
}

fn start() -> StartPose {
    StartPose {
        head: Point::new(0.0, -1.37),
        heading: FRAC_PI_2,
        lambda: 0.0,
    }
}

/// The same bodies, colliders and joints as the simulator builds, with nothing else.
struct Bare {
    islands: IslandManager,
    broad_phase: BroadPhaseBvh,
    narrow_phase: NarrowPhase,
    bodies: RigidBodySet,
    colliders: ColliderSet,
    impulse_joints: ImpulseJointSet,
    multibody_joints: MultibodyJointSet,
    soft_bodies: SoftBodySet,
    ccd_solver: CCDSolver,
    pipeline: PhysicsPipeline,
    integration: IntegrationParameters,
}

fn bare(params: &SnakeParams, walls: &[Segment]) -> Bare {
    let snake = Snake::new(params.clone(), walls, start()).unwrap();
    let mut bodies = RigidBodySet::new();
    let mut colliders = ColliderSet::new();
    let mut impulse_joints = ImpulseJointSet::new();
    let robot = InteractionGroups::new(Group::GROUP_1, Group::GROUP_2, InteractionTestMode::And);
    let wall = InteractionGroups::new(Group::GROUP_2, Group::GROUP_1, InteractionTestMode::And);
    let fixed = bodies.insert(RigidBodyBuilder::fixed());
    for w in walls {
        let c = ColliderBuilder::segment(
            Vector::new(w.a.x as f32, w.a.y as f32),
            Vector::new(w.b.x as f32, w.b.y as f32),
        )
        .collision_groups(wall);
        colliders.insert_with_parent(c, fixed, &mut bodies);
    }
    let hl = (params.link_length / 2.0) as f32;
    let hw = (params.link_width / 2.0) as f32;
    let density = (params.link_mass / (params.link_length * params.link_width)) as f32;
    let mut links = Vec::new();
    for l in snake.link_poses() {
        let h = bodies.insert(
            RigidBodyBuilder::dynamic()
                .translation(Vector::new(l.centre.x as f32, l.centre.y as f32))
                .rotation(l.angle as f32)
                .can_sleep(false),
        );
        let c = ColliderBuilder::cuboid(hl, hw)
            .density(density)
            .collision_groups(robot);
        colliders.insert_with_parent(c, h, &mut bodies);
        links.push(h);
    }
    for p in links.windows(2) {
        let j = RevoluteJointBuilder::new()
            .local_anchor1(Vector::new(-hl, 0.0))
            .local_anchor2(Vector::new(hl, 0.0))
            .contacts_enabled(false);
        impulse_joints.insert(p[0], p[1], j, true);
    }
    let integration = IntegrationParameters {
        dt: params.physics_dt() as f32,
        num_solver_iterations: params.solver_iterations,
        ..IntegrationParameters::default()
    };
    Bare {
        islands: IslandManager::new(),
        broad_phase: BroadPhaseBvh::new(),
        narrow_phase: NarrowPhase::new(),
        bodies,
        colliders,
        impulse_joints,
        multibody_joints: MultibodyJointSet::new(),
        soft_bodies: SoftBodySet::new(),
        ccd_solver: CCDSolver::new(),
        pipeline: PhysicsPipeline::new(),
        integration,
    }
}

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
                            w.pipeline.step(
                                Vector::ZERO,
                                &w.integration,
                                &mut w.islands,
                                &mut w.broad_phase,
                                &mut w.narrow_phase,
                                &mut w.bodies,
                                &mut w.colliders,
                                &mut w.impulse_joints,
                                &mut w.multibody_joints,
                                &mut w.soft_bodies,
                                &mut w.ccd_solver,
                                &(),
                                &(),
                            );
                        }
                        black_box(w.bodies.len())
                    },
                    BatchSize::LargeInput,
                )
            },
        );
    }
    group.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default();
    targets = control_steps
}
criterion_main!(benches);
