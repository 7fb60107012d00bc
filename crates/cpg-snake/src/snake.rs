//! The simulator: ten links on rapier2d, passive wheels, joint servos driven by the CPG,
//! the wall sensor and the wall-contact test.

use crate::cpg::{Cpg, joint_target, wrap_angle};
use crate::geometry::{Point, Segment};
use crate::{SnakeError, SnakeParams};
use rapier2d::prelude::*;

/// Where to put the robot: the head link's centre and the heading of the body axis.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct StartPose {
    /// Centre of the head link (m).
    pub head: Point,
    /// Direction of the body axis (radians, anticlockwise from +x); the body trails behind.
    pub heading: f64,
    /// Initial CPG phase Lambda (rad). The body is placed at rest in the posture the servos
    /// aim for at this phase, so the first steps have no start-up transient.
    pub lambda: f64,
}

/// What the actor sees, the paper's `s = [Lambda, d, nu]'` (section 4.1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Observation {
    /// CPG phase Lambda in `[0, 2 pi)`.
    pub lambda: f64,
    /// Distance from the sensor point to the nearest wall (m).
    pub d: f64,
    /// Angle from the direction of travel to the nearest wall, anticlockwise, in `[0, 2 pi)`;
    /// 0 means the wall is straight ahead.
    pub nu: f64,
}

/// The full sensor reading behind an [`Observation`], for plots and diagnostics.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorReading {
    /// Centre of mass of the links.
    pub centre_of_mass: Point,
    /// Unit direction of travel (the body axis, pointing to the head).
    pub axis: Point,
    /// The sensor point: the head's centre projected onto the body axis.
    pub sensor_point: Point,
    /// The nearest point of the nearest wall.
    pub nearest_wall_point: Point,
    /// Index of the nearest wall segment.
    pub nearest_wall: usize,
    /// Distance d (m).
    pub d: f64,
    /// Angle nu in `[0, 2 pi)`.
    pub nu: f64,
}

/// One link's pose: centre and orientation (the link's long axis points to the head).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinkPose {
    /// Centre of the link (m).
    pub centre: Point,
    /// Orientation of the long axis (rad, anticlockwise from +x).
    pub angle: f64,
}

/// What one control step reports.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepReport {
    /// Whether any link touches a wall after the step.
    pub contact: bool,
    /// The CPG input omega used in this step (rad).
    pub omega: f64,
}

/// The complete simulator state: restoring it reproduces the future bit for bit.
#[derive(Clone)]
pub struct Snapshot {
    world: World,
    cpg: Cpg,
    step: u64,
    contact: bool,
    fingerprint: u64,
    links: usize,
}

impl std::fmt::Debug for Snapshot {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Snapshot")
            .field("step", &self.step)
            .field("lambda", &self.cpg.lambda())
            .field("contact", &self.contact)
            .finish_non_exhaustive()
    }
}

/// The rapier state of one scene.
#[derive(Clone)]
struct World {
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

/// The snake robot in a scene of walls.
///
/// One [`Snake::step`] is one control step of the paper: the CPG phase advances by eq. 27, the
/// joint servos track eq. 26's wave for `substeps` physics steps, the wheels act, and the wall
/// contact is tested. [`Snake::observe`] gives the paper's observation `(Lambda, d, nu)`.
pub struct Snake {
    params: SnakeParams,
    walls: Vec<Segment>,
    world: World,
    pipeline: PhysicsPipeline,
    integration: IntegrationParameters,
    cpg: Cpg,
    step: u64,
    contact: bool,
    fingerprint: u64,
}

impl std::fmt::Debug for Snake {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Snake")
            .field("step", &self.step)
            .field("lambda", &self.cpg.lambda())
            .field("head", &self.head())
            .field("contact", &self.contact)
            .finish_non_exhaustive()
    }
}

const ROBOT_GROUP: Group = Group::GROUP_1;
const WALL_GROUP: Group = Group::GROUP_2;

impl Snake {
    /// A robot with `params` among `walls`, placed at `pose`.
    ///
    /// Errors: [`SnakeError::InvalidParameter`], [`SnakeError::InvalidWall`],
    /// [`SnakeError::NoWalls`], [`SnakeError::InvalidPose`].
    pub fn new(
        params: SnakeParams,
        walls: &[Segment],
        pose: StartPose,
    ) -> Result<Self, SnakeError> {
        params.validate()?;
        if walls.is_empty() {
            return Err(SnakeError::NoWalls);
        }
        for (index, w) in walls.iter().enumerate() {
            if !w.a.is_finite() || !w.b.is_finite() {
                return Err(SnakeError::InvalidWall {
                    index,
                    reason: "non-finite end point",
                });
            }
            if w.length() <= 1e-9 {
                return Err(SnakeError::InvalidWall {
                    index,
                    reason: "zero length",
                });
            }
        }
        let mut integration = IntegrationParameters {
            dt: params.physics_dt() as Real,
            num_solver_iterations: params.solver_iterations,
            ..IntegrationParameters::default()
        };
        integration.min_ccd_dt = integration.dt / 100.0;
        let fingerprint = fingerprint(&params, walls);
        let world = build_world(&params, walls, &pose_checked(pose)?);
        let mut snake = Self {
            cpg: Cpg::new(pose.lambda),
            params,
            walls: walls.to_vec(),
            world,
            pipeline: PhysicsPipeline::new(),
            integration,
            step: 0,
            contact: false,
            fingerprint,
        };
        snake.contact = snake.compute_contact();
        Ok(snake)
    }

    /// Puts the robot at `pose`, at rest, and resets the step counter to 0.
    pub fn place(&mut self, pose: StartPose) -> Result<(), SnakeError> {
        let pose = pose_checked(pose)?;
        self.world = build_world(&self.params, &self.walls, &pose);
        self.pipeline = PhysicsPipeline::new();
        self.cpg = Cpg::new(pose.lambda);
        self.step = 0;
        self.contact = self.compute_contact();
        Ok(())
    }

    /// One control step with action `action` (0: omega0, 1: omega0 + delta_omega).
    ///
    /// The joint targets of eq. 26 use the phase Lambda(t) before the update; the action
    /// changes Lambda(t+1) (eq. 27), so an impulse shows in the torques from the next step on.
    ///
    /// Errors: [`SnakeError::InvalidAction`] for an action other than 0 or 1 (the state is
    /// untouched), [`SnakeError::BlowUp`] when the physics produces a non-finite or runaway
    /// state (the state is then unusable until [`Snake::place`] or [`Snake::restore`]).
    pub fn step(&mut self, action: usize) -> Result<StepReport, SnakeError> {
        if action > 1 {
            return Err(SnakeError::InvalidAction {
                step: self.step,
                action,
            });
        }
        let p = &self.params;
        let n_joints = p.links - 1;
        let lambda = self.cpg.lambda();
        let mut targets = [0.0_f32; 64];
        // Joint j sits between link j and link j + 1 (link 0 is the head); eq. 26 counts
        // joints from the tail, i = n_joints - j, so that the wave runs head to tail. The
        // cosines xi1 cos(Lambda + i xi2 + xi3) come from one rotation per joint instead of one
        // `cos` call each (the same numbers to within a few ulps; `joint_target` is the
        // direct formula).
        let (s0, c0) = (lambda + p.xi3 + p.xi2).sin_cos();
        let (sw, cw) = p.xi2.sin_cos();
        let (mut re, mut im) = (c0, s0);
        for i in 1..=n_joints {
            targets[n_joints - i] = (p.xi1 * re) as f32;
            (re, im) = (re * cw - im * sw, re * sw + im * cw);
        }
        let dt = p.physics_dt() as Real;
        let kp = p.servo_stiffness as Real;
        let kd = p.servo_damping as Real;
        let max_torque = p.max_torque as Real;
        let lat_dv = (p.lateral_friction * p.gravity * p.physics_dt()) as Real;
        let roll_dv = (p.rolling_friction * p.gravity * p.physics_dt()) as Real;
        for _ in 0..p.substeps {
            apply_servos(
                &mut self.world,
                &targets[..n_joints],
                kp,
                kd,
                max_torque,
                dt,
            );
            apply_wheels(&mut self.world, lat_dv, roll_dv);
            let w = &mut self.world;
            self.pipeline.step(
                Vector::ZERO,
                &self.integration,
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
        let omega = p.omega0 + action as f64 * p.delta_omega;
        self.cpg.advance(omega);
        self.check_state()?;
        self.step += 1;
        self.contact = self.compute_contact();
        Ok(StepReport {
            contact: self.contact,
            omega,
        })
    }

    /// The paper's observation `(Lambda, d, nu)`.
    pub fn observe(&self) -> Observation {
        let r = self.sensor();
        Observation {
            lambda: self.cpg.lambda(),
            d: r.d,
            nu: r.nu,
        }
    }

    /// The sensor reading of section 4.1: body axis through the centre of mass, sensor point,
    /// nearest wall, d and nu.
    ///
    /// The direction of travel is the mean of the links' unit axes. Over one wave of the body
    /// (xi2 = 2 pi / 9 across nine joints) the links' deviations from the mean direction cancel,
    /// so this axis follows the path and hardly oscillates with the gait.
    pub fn sensor(&self) -> SensorReading {
        let mut com = Point::default();
        let mut dir = Point::default();
        for &h in &self.world.links {
            let rb = &self.world.bodies[h];
            let t = rb.translation();
            let r = rb.rotation();
            com = com + Point::new(t.x as f64, t.y as f64);
            dir = dir + Point::new(r.re as f64, r.im as f64);
        }
        let n = self.world.links.len() as f64;
        com = com * (1.0 / n);
        let len = dir.norm();
        let axis = if len > 1e-12 {
            dir * (1.0 / len)
        } else {
            let r = self.world.bodies[self.world.links[0]].rotation();
            Point::new(r.re as f64, r.im as f64)
        };
        let head = self.head();
        let sensor_point = com + axis * (head - com).dot(axis);
        sensor_reading(&self.walls, com, axis, sensor_point)
    }

    /// Whether a link touched a wall at the end of the last step (or at placement).
    pub fn in_contact(&self) -> bool {
        self.contact
    }

    /// Centre of the head link.
    pub fn head(&self) -> Point {
        let t = self.world.bodies[self.world.links[0]].translation();
        Point::new(t.x as f64, t.y as f64)
    }

    /// Poses of all links, head first.
    pub fn link_poses(&self) -> Vec<LinkPose> {
        self.world
            .links
            .iter()
            .map(|&h| {
                let rb = &self.world.bodies[h];
                let t = rb.translation();
                LinkPose {
                    centre: Point::new(t.x as f64, t.y as f64),
                    angle: rb.rotation().angle() as f64,
                }
            })
            .collect()
    }

    /// Joint angles (rad), head joint first: the angle of the link ahead (j) relative to the
    /// link behind (j + 1), anticlockwise positive.
    pub fn joint_angles(&self) -> Vec<f64> {
        self.world
            .links
            .windows(2)
            .map(|w| relative_angle(&self.world.bodies[w[1]], &self.world.bodies[w[0]]) as f64)
            .collect()
    }

    /// Linear velocities of the link centres, head first, split into the component along each
    /// link's axis and the sideways (slip) component (m/s).
    pub fn link_velocities(&self) -> Vec<(f64, f64)> {
        self.world
            .links
            .iter()
            .map(|&h| {
                let rb = &self.world.bodies[h];
                let v = rb.linvel();
                let r = rb.rotation();
                let along = v.x * r.re + v.y * r.im;
                let across = -v.x * r.im + v.y * r.re;
                (along as f64, across as f64)
            })
            .collect()
    }

    /// The CPG phase Lambda in `[0, 2 pi)`.
    pub fn lambda(&self) -> f64 {
        self.cpg.lambda()
    }

    /// Control steps since the last placement.
    pub fn step_index(&self) -> u64 {
        self.step
    }

    /// The parameters the simulator runs with.
    pub fn params(&self) -> &SnakeParams {
        &self.params
    }

    /// The wall segments.
    pub fn walls(&self) -> &[Segment] {
        &self.walls
    }

    /// The complete state (physics, CPG, step counter).
    pub fn snapshot(&self) -> Snapshot {
        Snapshot {
            world: self.world.clone(),
            cpg: self.cpg,
            step: self.step,
            contact: self.contact,
            fingerprint: self.fingerprint,
            links: self.params.links,
        }
    }

    /// Returns to a state taken by [`Snake::snapshot`] of this simulator (or of one built with
    /// the same parameters and walls). The future from there is bit-identical to the future
    /// from the moment the snapshot was taken.
    pub fn restore(&mut self, snapshot: &Snapshot) -> Result<(), SnakeError> {
        if snapshot.fingerprint != self.fingerprint {
            return Err(SnakeError::ForeignSnapshot {
                links: snapshot.links,
                expected: self.params.links,
            });
        }
        self.world = snapshot.world.clone();
        self.cpg = snapshot.cpg;
        self.step = snapshot.step;
        self.contact = snapshot.contact;
        // The pipeline holds only scratch space, but a fresh one makes the restored future
        // independent of whatever ran in between.
        self.pipeline = PhysicsPipeline::new();
        Ok(())
    }

    fn check_state(&self) -> Result<(), SnakeError> {
        if !self.pipeline.quarantine().is_empty() {
            return Err(SnakeError::BlowUp {
                step: self.step,
                what: "rapier quarantined a body with a non-finite state",
            });
        }
        let max_speed = self.params.max_speed as Real;
        for &h in &self.world.links {
            let rb = &self.world.bodies[h];
            let t = rb.translation();
            let v = rb.linvel();
            let w = rb.angvel();
            if !(t.x.is_finite()
                && t.y.is_finite()
                && v.x.is_finite()
                && v.y.is_finite()
                && w.is_finite())
            {
                return Err(SnakeError::BlowUp {
                    step: self.step,
                    what: "non-finite link position or velocity",
                });
            }
            if v.length() > max_speed {
                return Err(SnakeError::BlowUp {
                    step: self.step,
                    what: "a link moves faster than max_speed",
                });
            }
        }
        Ok(())
    }

    fn compute_contact(&self) -> bool {
        let hl = 0.5 * self.params.link_length + self.params.contact_margin;
        let hw = 0.5 * self.params.link_width + self.params.contact_margin;
        let reach2 = hl * hl + hw * hw;
        let reach = reach2.sqrt();
        // The bounding box of all link centres, grown by a link's reach: only walls that meet
        // it can touch a link.
        let (mut lo, mut hi) = (
            Point::new(f64::INFINITY, f64::INFINITY),
            Point::new(f64::NEG_INFINITY, f64::NEG_INFINITY),
        );
        for &h in &self.world.links {
            let t = self.world.bodies[h].translation();
            lo = Point::new(lo.x.min(t.x as f64), lo.y.min(t.y as f64));
            hi = Point::new(hi.x.max(t.x as f64), hi.y.max(t.y as f64));
        }
        let box_centre = (lo + hi) * 0.5;
        let half = (hi - lo) * 0.5;
        let x_axis = Point::new(1.0, 0.0);
        for w in &self.walls {
            if !w.meets_rectangle(box_centre, x_axis, half.x + reach, half.y + reach) {
                continue;
            }
            for &h in &self.world.links {
                let rb = &self.world.bodies[h];
                let t = rb.translation();
                let r = rb.rotation();
                let c = Point::new(t.x as f64, t.y as f64);
                // Cheap rejection by the link's bounding circle first.
                if (w.closest_point(c) - c).norm_squared() > reach2 {
                    continue;
                }
                let axis = Point::new(r.re as f64, r.im as f64);
                if w.meets_rectangle(c, axis, hl, hw) {
                    return true;
                }
            }
        }
        false
    }
}

/// The sensor reading for a body at `com` with unit `axis` and sensor point `sensor_point`.
/// Exposed for tests against hand-computed geometry.
pub fn sensor_reading(
    walls: &[Segment],
    com: Point,
    axis: Point,
    sensor_point: Point,
) -> SensorReading {
    let mut best = (f64::INFINITY, 0usize, sensor_point);
    for (i, w) in walls.iter().enumerate() {
        let q = w.closest_point(sensor_point);
        let d2 = (q - sensor_point).norm_squared();
        if d2 < best.0 {
            best = (d2, i, q);
        }
    }
    let (d2, nearest_wall, q) = best;
    let d = d2.sqrt();
    let v = q - sensor_point;
    let nu = if d > 0.0 {
        wrap_angle(axis.cross(v).atan2(axis.dot(v)))
    } else {
        0.0
    };
    SensorReading {
        centre_of_mass: com,
        axis,
        sensor_point,
        nearest_wall_point: q,
        nearest_wall,
        d,
        nu,
    }
}

fn pose_checked(pose: StartPose) -> Result<StartPose, SnakeError> {
    if !pose.head.is_finite() {
        return Err(SnakeError::InvalidPose {
            reason: "non-finite head position",
        });
    }
    if !pose.heading.is_finite() {
        return Err(SnakeError::InvalidPose {
            reason: "non-finite heading",
        });
    }
    if !pose.lambda.is_finite() {
        return Err(SnakeError::InvalidPose {
            reason: "non-finite CPG phase",
        });
    }
    Ok(pose)
}

/// Link centres and angles of the body at rest in the servo posture of phase `lambda`, with the
/// mean link direction along `heading` and the head's centre at `head`.
pub(crate) fn posture(params: &SnakeParams, pose: &StartPose) -> Vec<LinkPose> {
    let n_joints = params.links - 1;
    let mut angles = vec![0.0_f64; params.links];
    for j in 0..n_joints {
        let phi = joint_target(
            pose.lambda,
            n_joints - j,
            params.xi1,
            params.xi2,
            params.xi3,
        );
        // phi is the angle of link j relative to link j + 1.
        angles[j + 1] = angles[j] - phi;
    }
    let (mut sx, mut sy) = (0.0, 0.0);
    for &a in &angles {
        sx += a.cos();
        sy += a.sin();
    }
    let turn = pose.heading - sy.atan2(sx);
    let half = 0.5 * params.link_length;
    let mut out = Vec::with_capacity(params.links);
    let mut centre = pose.head;
    for (k, a) in angles.iter().enumerate() {
        let angle = a + turn;
        if k > 0 {
            let prev = out.last().map(|l: &LinkPose| l.angle).unwrap_or(angle);
            centre = centre - Point::from_angle(prev) * half - Point::from_angle(angle) * half;
        }
        out.push(LinkPose { centre, angle });
    }
    out
}

fn build_world(params: &SnakeParams, walls: &[Segment], pose: &StartPose) -> World {
    let mut bodies = RigidBodySet::new();
    let mut colliders = ColliderSet::new();
    let mut impulse_joints = ImpulseJointSet::new();
    let wall_body = bodies.insert(RigidBodyBuilder::fixed());
    for w in walls {
        let c = ColliderBuilder::segment(
            Vector::new(w.a.x as Real, w.a.y as Real),
            Vector::new(w.b.x as Real, w.b.y as Real),
        )
        .friction(params.wall_friction as Real)
        .restitution(0.0)
        .collision_groups(InteractionGroups::new(
            WALL_GROUP,
            ROBOT_GROUP,
            InteractionTestMode::And,
        ));
        colliders.insert_with_parent(c, wall_body, &mut bodies);
    }
    let hl = (0.5 * params.link_length) as Real;
    let hw = (0.5 * params.link_width) as Real;
    let area = (params.link_length * params.link_width) as Real;
    let density = params.link_mass as Real / area;
    let mut links = Vec::with_capacity(params.links);
    for l in posture(params, pose) {
        let rb = RigidBodyBuilder::dynamic()
            .translation(Vector::new(l.centre.x as Real, l.centre.y as Real))
            .rotation(l.angle as Real)
            .can_sleep(false);
        let h = bodies.insert(rb);
        let c = ColliderBuilder::cuboid(hl, hw)
            .density(density)
            .friction(params.wall_friction as Real)
            .restitution(0.0)
            .collision_groups(InteractionGroups::new(
                ROBOT_GROUP,
                WALL_GROUP,
                InteractionTestMode::And,
            ));
        colliders.insert_with_parent(c, h, &mut bodies);
        links.push(h);
    }
    for pair in links.windows(2) {
        let joint = RevoluteJointBuilder::new()
            .local_anchor1(Vector::new(-hl, 0.0))
            .local_anchor2(Vector::new(hl, 0.0))
            .contacts_enabled(false);
        impulse_joints.insert(pair[0], pair[1], joint, true);
    }
    World {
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

/// Angle of `b` relative to `a`, in [-pi, pi].
fn relative_angle(a: &RigidBody, b: &RigidBody) -> Real {
    let ra = a.rotation();
    let rb = b.rotation();
    let re = ra.re * rb.re + ra.im * rb.im;
    let im = ra.re * rb.im - ra.im * rb.re;
    atan2(im as f64, re as f64) as Real
}

/// `atan2(y, x)` to within 3e-8 rad: Abramowitz and Stegun 4.4.49 (a degree-17 odd
/// polynomial on [-1, 1], error below 2e-8) after reduction to that range. It is exact enough
/// for `f32` angles and several times cheaper than the C library's `atan2f`, which was the
/// largest item of the simulator's own cost per step.
pub(crate) fn atan2(y: f64, x: f64) -> f64 {
    use std::f64::consts::{FRAC_PI_2, PI};
    const A: [f64; 8] = [
        -0.333_331_452_8,
        0.199_935_508_5,
        -0.142_088_994_4,
        0.106_562_639_3,
        -0.075_289_640_0,
        0.042_909_613_8,
        -0.016_165_736_7,
        0.002_866_225_7,
    ];
    if x == 0.0 && y == 0.0 {
        return 0.0;
    }
    let atan_unit = |t: f64| {
        let t2 = t * t;
        let mut p = A[7];
        for k in (0..7).rev() {
            p = p * t2 + A[k];
        }
        t * (1.0 + p * t2)
    };
    if x.abs() >= y.abs() {
        let a = atan_unit(y / x);
        if x > 0.0 {
            a
        } else if y >= 0.0 {
            a + PI
        } else {
            a - PI
        }
    } else {
        let a = atan_unit(x / y);
        if y > 0.0 {
            FRAC_PI_2 - a
        } else {
            -FRAC_PI_2 - a
        }
    }
}

/// The joint servos: `tau_j = clamp(Kp (target_j - phi_j) - Kd dphi_j, +-max)`, applied as equal
/// and opposite torque impulses on the two links of joint j. `phi_j` is the angle of the link
/// ahead (j) relative to the link behind (j + 1), anticlockwise positive: the joints are
/// counted from the tail, and each measures its forward link against its rear one.
fn apply_servos(
    world: &mut World,
    targets: &[f32],
    kp: Real,
    kd: Real,
    max_torque: Real,
    dt: Real,
) {
    for (j, &target) in targets.iter().enumerate() {
        let (ha, hb) = (world.links[j], world.links[j + 1]);
        let (phi, rate) = {
            let a = &world.bodies[ha];
            let b = &world.bodies[hb];
            (relative_angle(b, a), a.angvel() - b.angvel())
        };
        let tau = (kp * (target - phi) - kd * rate).clamp(-max_torque, max_torque);
        let impulse = tau * dt;
        world.bodies[ha].apply_torque_impulse(impulse, false);
        world.bodies[hb].apply_torque_impulse(-impulse, false);
    }
}

/// The passive wheels: Coulomb friction on the link centre's velocity, strong across the link
/// (the wheels resist sideways slip) and weak along it (they roll). Each component shrinks
/// towards zero by at most `mu g dt` per physics step, which is the impulse bound
/// `mu m g dt` of Coulomb friction divided by the link's mass.
fn apply_wheels(world: &mut World, lat_dv: Real, roll_dv: Real) {
    for &h in &world.links {
        let rb = &mut world.bodies[h];
        let v = rb.linvel();
        let r = *rb.rotation();
        let along = v.x * r.re + v.y * r.im;
        let across = -v.x * r.im + v.y * r.re;
        let along = along - along.clamp(-roll_dv, roll_dv);
        let across = across - across.clamp(-lat_dv, lat_dv);
        let nv = Vector::new(along * r.re - across * r.im, along * r.im + across * r.re);
        rb.set_linvel(nv, false);
    }
}

fn fingerprint(params: &SnakeParams, walls: &[Segment]) -> u64 {
    // FNV-1a over the bit patterns of every number that shapes the scene.
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |x: u64| {
        for b in x.to_le_bytes() {
            h ^= b as u64;
            h = h.wrapping_mul(0x0100_0000_01b3);
        }
    };
    let p = params;
    eat(p.links as u64);
    eat(p.substeps as u64);
    eat(p.solver_iterations as u64);
    for x in [
        p.link_length,
        p.link_width,
        p.link_mass,
        p.control_dt,
        p.gravity,
        p.lateral_friction,
        p.rolling_friction,
        p.wall_friction,
        p.servo_stiffness,
        p.servo_damping,
        p.max_torque,
        p.xi1,
        p.xi2,
        p.xi3,
        p.omega0,
        p.delta_omega,
        p.contact_margin,
        p.max_speed,
    ] {
        eat(x.to_bits());
    }
    for w in walls {
        for x in [w.a.x, w.a.y, w.b.x, w.b.y] {
            eat(x.to_bits());
        }
    }
    h
}

#[cfg(test)]
mod tests {
    use super::atan2;

    #[test]
    fn fast_atan2_matches_the_library_everywhere() {
        let mut worst: f64 = 0.0;
        for i in 0..3600 {
            let angle = -std::f64::consts::PI + i as f64 * std::f64::consts::TAU / 3600.0 + 1e-4;
            for r in [1e-6, 0.5, 1.0, 3.0] {
                let (y, x) = (r * angle.sin(), r * angle.cos());
                worst = worst.max((atan2(y, x) - y.atan2(x)).abs());
            }
        }
        assert!(worst < 3e-8, "worst error {worst}");
        assert_eq!(atan2(0.0, 0.0), 0.0);
        assert!((atan2(0.0, -1.0) - std::f64::consts::PI).abs() < 1e-15);
        assert!((atan2(1.0, 0.0) - std::f64::consts::FRAC_PI_2).abs() < 1e-15);
    }
}
