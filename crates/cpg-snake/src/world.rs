//! The rapier scene: building the walls and the jointed links, and reading the links' state.

use crate::fast_atan2::atan2;
use crate::geometry::{Point, Segment};
use crate::params::F32_MIN_SPACINGS;
use crate::pose::LinkPose;
use crate::{MAX_COORDINATE, SnakeError, SnakeParams};
use rapier2d::prelude::*;

/// The collision group of the links: they meet walls, never each other.
const ROBOT_GROUP: Group = Group::GROUP_1;
/// The collision group of the walls: they meet links only.
const WALL_GROUP: Group = Group::GROUP_2;

/// The rapier state of one scene, with the handles of the links, head first, and a copy of
/// what the simulator reads of each link.
#[derive(Clone)]
pub(crate) struct World {
    pub(crate) islands: IslandManager,
    pub(crate) broad_phase: BroadPhaseBvh,
    pub(crate) narrow_phase: NarrowPhase,
    pub(crate) bodies: RigidBodySet,
    pub(crate) colliders: ColliderSet,
    pub(crate) impulse_joints: ImpulseJointSet,
    pub(crate) multibody_joints: MultibodyJointSet,
    pub(crate) soft_bodies: SoftBodySet,
    pub(crate) ccd_solver: CCDSolver,
    pub(crate) links: Vec<RigidBodyHandle>,
    /// The links' state, head first, as rapier left it after the last physics step (or at
    /// placement): read once per step, so that the servos, wheels, blow-up checks, contact
    /// test and sensor do not look each body up again. [`World::build`] and [`World::step`]
    /// fill it; between two steps only the servos and wheels write the bodies, and only
    /// their velocities, which the next step reads afresh with everything else.
    pub(crate) states: Vec<LinkState>,
}

/// What the simulator reads of one link: its pose, its velocities and its inverse angular
/// inertia, in rapier's `f32`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct LinkState {
    pub(crate) translation: Vector,
    pub(crate) rotation: Rotation,
    pub(crate) linvel: Vector,
    pub(crate) angvel: Real,
    /// The factor rapier turns a torque impulse into a change of angular velocity with.
    pub(crate) inv_inertia: Real,
}

impl LinkState {
    fn of(rb: &RigidBody) -> Self {
        Self {
            translation: rb.translation(),
            rotation: *rb.rotation(),
            linvel: rb.linvel(),
            angvel: rb.angvel(),
            inv_inertia: rb.mass_properties().effective_world_inv_inertia,
        }
    }

    /// Centre of the link.
    pub(crate) fn centre(&self) -> Point {
        Point::new(self.translation.x as f64, self.translation.y as f64)
    }

    /// Unit long axis of the link.
    pub(crate) fn axis(&self) -> Point {
        Point::new(self.rotation.re as f64, self.rotation.im as f64)
    }
}

/// Checks that every wall has finite end points within [`MAX_COORDINATE`] and a length that f32
/// resolves at its coordinates (at least [`F32_MIN_SPACINGS`] spacings of f32 at its farther
/// end point), and that there is at least one.
pub(crate) fn check_walls(walls: &[Segment]) -> Result<(), SnakeError> {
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
        let far = |p: Point| p.x.abs() > MAX_COORDINATE || p.y.abs() > MAX_COORDINATE;
        if far(w.a) || far(w.b) {
            return Err(SnakeError::InvalidWall {
                index,
                reason: "end point farther than MAX_COORDINATE (100 m) from the origin, beyond what f32 physics resolves",
            });
        }
        if w.length() <= 1e-9 {
            return Err(SnakeError::InvalidWall {
                index,
                reason: "zero length",
            });
        }
        let minimum = F32_MIN_SPACINGS * f32_spacing(largest_coordinate([w.a, w.b]));
        if w.length() < minimum {
            return Err(SnakeError::WallTooShort {
                index,
                length: w.length(),
                minimum,
            });
        }
    }
    Ok(())
}

/// The distance from |x| to the next larger f32: the resolution of rapier's coordinates there.
pub(crate) fn f32_spacing(x: f64) -> f64 {
    let v = x.abs() as f32;
    (v.next_up() - v) as f64
}

/// The largest |x| or |y| of `points`.
pub(crate) fn largest_coordinate(points: impl IntoIterator<Item = Point>) -> f64 {
    points
        .into_iter()
        .fold(0.0, |m: f64, p| m.max(p.x.abs()).max(p.y.abs()))
}

/// Checks the placed links against the scene they are placed in: every link centre within
/// [`MAX_COORDINATE`], and the link length and width at least [`F32_MIN_SPACINGS`] spacings
/// of f32 at the scene's largest coordinate (walls and link centres), so that rapier resolves
/// the links, and their motion, wherever in the scene the robot goes.
pub(crate) fn check_scale(
    params: &SnakeParams,
    walls: &[Segment],
    links: &[LinkPose],
) -> Result<(), SnakeError> {
    for l in links {
        for (what, value) in [
            ("a link centre's x", l.centre.x),
            ("a link centre's y", l.centre.y),
        ] {
            if value.abs() > MAX_COORDINATE {
                return Err(SnakeError::InvalidPose {
                    what,
                    value,
                    reason: "lies farther than MAX_COORDINATE (100 m) from the origin: the body trails beyond where f32 physics resolves the motion",
                });
            }
        }
    }
    let coordinate = largest_coordinate(
        walls
            .iter()
            .flat_map(|w| [w.a, w.b])
            .chain(links.iter().map(|l| l.centre)),
    );
    let spacing = f32_spacing(coordinate);
    let minimum = F32_MIN_SPACINGS * spacing;
    for (name, value) in [
        ("link_length", params.link_length),
        ("link_width", params.link_width),
    ] {
        if value < minimum {
            return Err(SnakeError::LengthBelowResolution {
                name,
                value,
                coordinate,
                spacing,
                minimum,
            });
        }
    }
    Ok(())
}

impl World {
    /// The walls as fixed segments and the links at rest at `links` (the posture of a start
    /// pose), joined by revolute joints at their ends.
    pub(crate) fn build(params: &SnakeParams, walls: &[Segment], links: &[LinkPose]) -> Self {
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
        let poses = links;
        let mut links = Vec::with_capacity(params.links);
        for l in poses {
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
        let states = links.iter().map(|&h| LinkState::of(&bodies[h])).collect();
        Self {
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
            states,
        }
    }

    /// One physics step of `integration.dt` with the forces already applied; the links'
    /// states are read afresh after it.
    pub(crate) fn step(
        &mut self,
        pipeline: &mut PhysicsPipeline,
        integration: &IntegrationParameters,
    ) {
        pipeline.step(
            Vector::ZERO,
            integration,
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
        for (state, &h) in self.states.iter_mut().zip(&self.links) {
            *state = LinkState::of(&self.bodies[h]);
        }
    }

    /// Centre of the head link.
    pub(crate) fn head(&self) -> Point {
        self.states[0].centre()
    }

    /// What is wrong with the links' state, if anything: a non-finite position or velocity, or
    /// a speed above `max_speed`.
    pub(crate) fn runaway(&self, max_speed: Real) -> Option<&'static str> {
        for state in &self.states {
            let (t, v, w) = (state.translation, state.linvel, state.angvel);
            if !(t.x.is_finite()
                && t.y.is_finite()
                && v.x.is_finite()
                && v.y.is_finite()
                && w.is_finite())
            {
                return Some("non-finite link position or velocity");
            }
            if v.length() > max_speed {
                return Some("a link moves faster than max_speed");
            }
        }
        None
    }
}

/// Angle of the rotation `rb` relative to `ra`, in [-pi, pi].
pub(crate) fn relative_angle(ra: &Rotation, rb: &Rotation) -> Real {
    let re = ra.re * rb.re + ra.im * rb.im;
    let im = ra.re * rb.im - ra.im * rb.re;
    atan2(im as f64, re as f64) as Real
}
