//! The simulator: one control step drives the joint servos by the CPG for a few physics steps,
//! lets the wheels act, and tests the wall contact; the robot's state is read from here.

use crate::cpg::{Cpg, joint_targets};
use crate::fingerprint::fingerprint;
use crate::forces::{BodyAccess, Drive, apply_forces};
use crate::geometry::{Point, Segment};
use crate::params::MAX_LINKS;
use crate::pose::{LinkPose, StartPose, posture};
use crate::sensor::{Observation, SensorReading};
use crate::snapshot::Snapshot;
use crate::world::{World, check_scale, check_walls, relative_angle};
use crate::{SnakeError, SnakeParams};
use rapier2d::prelude::*;

/// What one control step reports.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepReport {
    /// Whether any link touches a wall after the step.
    pub contact: bool,
    /// The CPG input omega used in this step (rad).
    pub omega: f64,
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
    /// How the servos and wheels write the links: the velocity-only access of the patched
    /// rapier2d with the `patched-rapier` feature, `get_mut` otherwise (or when a test asks,
    /// [`Snake::use_published_body_access`]).
    access: BodyAccess,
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

impl Snake {
    /// A robot with `params` among `walls`, placed at `pose`.
    ///
    /// Errors: [`SnakeError::InvalidParameter`]; [`SnakeError::InvalidWall`],
    /// [`SnakeError::WallTooShort`] and [`SnakeError::NoWalls`] for the walls; for the
    /// placement (as [`Snake::place`]) [`SnakeError::InvalidPose`],
    /// [`SnakeError::LengthBelowResolution`] and [`SnakeError::StartsInContact`].
    pub fn new(
        params: SnakeParams,
        walls: &[Segment],
        pose: StartPose,
    ) -> Result<Self, SnakeError> {
        params.validate()?;
        check_walls(walls)?;
        let mut integration = IntegrationParameters {
            dt: params.physics_dt() as Real,
            num_solver_iterations: params.solver_iterations,
            ..IntegrationParameters::default()
        };
        integration.min_ccd_dt = integration.dt / 100.0;
        let fingerprint = fingerprint(&params, walls);
        let world = placed(&params, walls, pose)?;
        let mut snake = Self {
            cpg: Cpg::starting_at(pose.lambda),
            params,
            walls: walls.to_vec(),
            world,
            pipeline: PhysicsPipeline::new(),
            integration,
            step: 0,
            contact: false,
            fingerprint,
            access: BodyAccess::FASTEST,
        };
        snake.contact = snake.compute_contact();
        Ok(snake)
    }

    /// Puts the robot at `pose`, at rest, and resets the step counter to 0.
    ///
    /// Errors, leaving the robot where it was: [`SnakeError::InvalidPose`] for a head
    /// coordinate beyond [`crate::MAX_COORDINATE`], a heading beyond [`crate::MAX_HEADING`], a
    /// phase beyond [`crate::MAX_PHASE`] (or any of them not finite), or a body that trails
    /// beyond [`crate::MAX_COORDINATE`]; [`SnakeError::LengthBelowResolution`] for links that
    /// f32 cannot resolve at the scene's coordinates; [`SnakeError::StartsInContact`] when a
    /// link would touch a wall before the first step.
    pub fn place(&mut self, pose: StartPose) -> Result<(), SnakeError> {
        self.world = placed(&self.params, &self.walls, pose)?;
        self.pipeline = PhysicsPipeline::new();
        self.cpg = Cpg::starting_at(pose.lambda);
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
        // `SnakeParams::validate` bounds the links by MAX_LINKS, so the joints fit.
        let mut buffer = [0.0_f32; MAX_LINKS - 1];
        let targets = &mut buffer[..p.links - 1];
        joint_targets(self.cpg.lambda(), p.xi1, p.xi2, p.xi3, targets);
        let drive = Drive {
            kp: p.servo_stiffness as Real,
            kd: p.servo_damping as Real,
            max_torque: p.max_torque as Real,
            dt: p.physics_dt() as Real,
            lat_dv: (p.lateral_friction * p.gravity * p.physics_dt()) as Real,
            roll_dv: (p.rolling_friction * p.gravity * p.physics_dt()) as Real,
        };
        for _ in 0..p.substeps {
            apply_forces(&mut self.world, targets, &drive, self.access);
            self.world.step(&mut self.pipeline, &self.integration);
        }
        let omega = p.omega0 + action as f64 * p.delta_omega;
        self.cpg.step(omega);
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
        self.world.sense(&self.walls)
    }

    /// Whether a link touched a wall at the end of the last step (or at placement).
    pub fn in_contact(&self) -> bool {
        self.contact
    }

    /// Centre of the head link.
    pub fn head(&self) -> Point {
        self.world.head()
    }

    /// Poses of all links, head first.
    pub fn link_poses(&self) -> Vec<LinkPose> {
        self.world
            .states
            .iter()
            .map(|s| LinkPose {
                centre: s.centre(),
                angle: s.rotation.angle() as f64,
            })
            .collect()
    }

    /// Joint angles (rad), head joint first: the angle of the link ahead (j) relative to the
    /// link behind (j + 1), anticlockwise positive.
    pub fn joint_angles(&self) -> Vec<f64> {
        self.world
            .states
            .windows(2)
            .map(|w| relative_angle(&w[1].rotation, &w[0].rotation) as f64)
            .collect()
    }

    /// Linear velocities of the link centres, head first, split into the component along each
    /// link's axis and the sideways (slip) component (m/s).
    pub fn link_velocities(&self) -> Vec<(f64, f64)> {
        self.world
            .states
            .iter()
            .map(|s| {
                let (v, r) = (s.linvel, s.rotation);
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
            params: self.params.clone(),
        }
    }

    /// Returns to a state taken by [`Snake::snapshot`] of this simulator (or of one built with
    /// the same parameters and walls). The future from there is bit-identical to the future
    /// from the moment the snapshot was taken.
    pub fn restore(&mut self, snapshot: &Snapshot) -> Result<(), SnakeError> {
        if snapshot.fingerprint != self.fingerprint {
            let difference = match snapshot.params.first_difference(&self.params) {
                Some((name, theirs, ours)) => {
                    format!("its {name} is {theirs}, this simulator's is {ours}")
                }
                None => "its walls differ from this simulator's".to_string(),
            };
            return Err(SnakeError::ForeignSnapshot { difference });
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

    /// Makes the servos and wheels write the links through `RigidBodySet::get_mut`, the access
    /// of rapier2d as published, from the next step on, even in a build with the
    /// `patched-rapier` feature, which otherwise writes through the patch's velocity-only
    /// access. Not part of the API: it lets one build run both accesses side by side, to show
    /// that they give the same trajectories bit for bit (`tests/body_access.rs`).
    #[doc(hidden)]
    pub fn use_published_body_access(&mut self) {
        self.access = BodyAccess::Tracked;
    }

    /// Whether the servos and wheels write the links through the patch's velocity-only access
    /// (true by default with the `patched-rapier` feature, never without it). Not part of the
    /// API; see [`Snake::use_published_body_access`].
    #[doc(hidden)]
    pub fn uses_velocity_only_access(&self) -> bool {
        self.access != BodyAccess::Tracked
    }

    fn check_state(&self) -> Result<(), SnakeError> {
        if !self.pipeline.quarantine().is_empty() {
            return Err(SnakeError::BlowUp {
                step: self.step,
                what: "rapier quarantined a body with a non-finite state",
            });
        }
        match self.world.runaway(self.params.max_speed as Real) {
            Some(what) => Err(SnakeError::BlowUp {
                step: self.step,
                what,
            }),
            None => Ok(()),
        }
    }

    fn compute_contact(&self) -> bool {
        self.world.touches_walls(&self.params, &self.walls)
    }
}

/// The world with the robot at `pose` among `walls`, for parameters and walls already
/// checked: the pose is checked, then its posture against the scene (body within reach of
/// f32, links resolved at the scene's coordinates), then the contact test at placement.
fn placed(params: &SnakeParams, walls: &[Segment], pose: StartPose) -> Result<World, SnakeError> {
    let pose = pose.checked()?;
    let links = posture(params, &pose);
    check_scale(params, walls, &links)?;
    let world = World::build(params, walls, &links);
    match world.first_contact(params, walls) {
        Some((link, wall)) => Err(SnakeError::StartsInContact { link, wall }),
        None => Ok(world),
    }
}
