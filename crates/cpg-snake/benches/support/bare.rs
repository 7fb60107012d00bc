//! The bare rapier2d world with the simulator's bodies, shared by the benchmark, the
//! instruction-count example and the test of rapier's velocity-only access.

use cpg_snake::{Point, Segment, Snake, SnakeParams, StartPose};
use rapier2d::prelude::*;
use std::f64::consts::FRAC_PI_2;

/// The crank course's eleven wall segments (as in `bench-tasks`).
pub fn crank_walls() -> Vec<Segment> {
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

/// The start pose of experiments 4.1-4.2 at x = 0.
pub fn start() -> StartPose {
    StartPose {
        head: Point::new(0.0, -1.37),
        heading: FRAC_PI_2,
        lambda: 0.0,
    }
}

/// The same bodies, colliders and joints as the simulator builds, with nothing else: no
/// servos, no wheels, no checks, no sensor. The bodies glide up the corridor at the robot's
/// speed.
#[allow(missing_docs)]
pub struct Bare {
    islands: IslandManager,
    broad_phase: BroadPhaseBvh,
    narrow_phase: NarrowPhase,
    pub bodies: RigidBodySet,
    colliders: ColliderSet,
    impulse_joints: ImpulseJointSet,
    multibody_joints: MultibodyJointSet,
    soft_bodies: SoftBodySet,
    ccd_solver: CCDSolver,
    pipeline: PhysicsPipeline,
    integration: IntegrationParameters,
}

/// The bare world with the bodies of a simulator placed at [`start`].
pub fn bare(params: &SnakeParams, walls: &[Segment]) -> Bare {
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
                // Moving like the robot (0.5 m/s up the corridor), so that the broad phase
                // and the contact search do the work they do for the robot.
                .linvel(Vector::new(0.0, 0.5))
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

impl Bare {
    /// The handles of the links (the world's dynamic bodies).
    pub fn links(&self) -> Vec<RigidBodyHandle> {
        self.bodies
            .iter()
            .filter(|(_, b)| b.is_dynamic())
            .map(|(h, _)| h)
            .collect()
    }

    /// Writes each of `links`' velocity back through `&mut RigidBody`, as the servos and wheels
    /// did before the velocity-only access: rapier then rebuilds its joint assembly in the next
    /// step.
    pub fn touch(&mut self, links: &[RigidBodyHandle]) {
        for &h in links {
            let v = self.bodies[h].linvel();
            self.bodies[h].set_linvel(v, false);
        }
    }

    /// Writes each of `links`' velocity back through rapier's velocity-only access, as the
    /// servos and wheels do with the `patched-rapier` feature: rapier keeps its joint assembly.
    #[cfg(feature = "patched-rapier")]
    pub fn write(&mut self, links: &[RigidBodyHandle]) {
        for &h in links {
            let mut rb = self
                .bodies
                .get_velocity_mut(h)
                .expect("a link of this world");
            let v = rb.linvel();
            rb.set_linvel(v);
        }
    }

    /// The bodies rapier quarantined in the last step (for a non-finite state).
    #[allow(dead_code)] // Only the velocity-access test asks.
    pub fn quarantined(&self) -> &[RigidBodyHandle] {
        self.pipeline.quarantine().bodies()
    }

    /// One bare physics step.
    pub fn step(&mut self) {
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
}
