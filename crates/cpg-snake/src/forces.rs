//! The forces the simulator adds to rapier's: the joint servos and the passive wheels, applied
//! once per physics step.

use crate::params::MAX_LINKS;
use crate::world::{LinkState, World, relative_angle};
use rapier2d::prelude::*;

/// The constants of the servo law and the wheels for one physics step of `dt` seconds.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Drive {
    /// Servo stiffness Kp (N m/rad).
    pub(crate) kp: Real,
    /// Servo damping Kd (N m s/rad).
    pub(crate) kd: Real,
    /// Servo torque bound (N m).
    pub(crate) max_torque: Real,
    /// The physics step (s).
    pub(crate) dt: Real,
    /// The wheels' largest change of the sideways velocity per physics step, `mu_lat g dt`.
    pub(crate) lat_dv: Real,
    /// The wheels' largest change of the rolling velocity per physics step, `mu_roll g dt`.
    pub(crate) roll_dv: Real,
}

/// How the servos and the wheels reach the links' velocities in rapier.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum BodyAccess {
    /// `RigidBodySet::get_mut`, the access of rapier2d as published: the `&mut RigidBody`
    /// marks the body modified, so the next physics step rebuilds rapier's joint assembly.
    Tracked,
    /// `RigidBodySet::get_velocity_mut`, the velocity-only access of the patched rapier2d
    /// (`vendor/rapier2d/PATCH.md`): the body is not marked, and the assembly is kept. Only
    /// with the `patched-rapier` feature, since published rapier2d lacks the method.
    #[cfg(feature = "patched-rapier")]
    VelocityOnly,
}

impl BodyAccess {
    /// The fastest access this build has: the velocity-only one with the `patched-rapier`
    /// feature, `get_mut` without it. Both give the same numbers (`tests/body_access.rs`).
    #[cfg(feature = "patched-rapier")]
    pub(crate) const FASTEST: Self = Self::VelocityOnly;
    /// The fastest access this build has: the velocity-only one with the `patched-rapier`
    /// feature, `get_mut` without it. Both give the same numbers (`tests/body_access.rs`).
    #[cfg(not(feature = "patched-rapier"))]
    pub(crate) const FASTEST: Self = Self::Tracked;
}

/// The servos and the wheels for one physics step, from the links' states the last step left.
///
/// The servo of joint j applies equal and opposite torque impulses to links j and j + 1
/// ([`servo_impulses`]); the wheels change each link's linear velocity ([`wheel_velocity`]).
/// Each link is written once, through `access`. The velocity-only access leaves rapier's
/// cached joint assembly valid; a `&mut RigidBody` makes the next step rebuild it, which
/// costs time and changes no number.
pub(crate) fn apply_forces(world: &mut World, targets: &[f32], drive: &Drive, access: BodyAccess) {
    // `SnakeParams::validate` bounds the links by MAX_LINKS, so the joints fit.
    let mut buffer = [0.0; MAX_LINKS - 1];
    let impulses = &mut buffer[..targets.len()];
    servo_impulses(&world.states, targets, drive, impulses);
    // One loop per access, each compiled for its own, so that the choice is made once per
    // physics step, not once per link.
    match access {
        BodyAccess::Tracked => write_links::<ThroughGetMut>(world, impulses, drive),
        #[cfg(feature = "patched-rapier")]
        BodyAccess::VelocityOnly => write_links::<VelocityOnly>(world, impulses, drive),
    }
}

/// Writes the servos' torque impulses and the wheels' velocity to every link through the
/// access `A`, in one order whichever the access: the joint behind the link, the joint ahead
/// of it, then the wheels.
fn write_links<A: LinkAccess>(world: &mut World, impulses: &[Real], drive: &Drive) {
    let last = world.states.len() - 1;
    for (k, (state, &h)) in world.states.iter().zip(&world.links).enumerate() {
        // The links are never removed from the world, so their handles stay valid.
        let mut rb = A::body(&mut world.bodies, h).expect("a link of this world");
        // Joint k - 1 (link k behind it) acts before joint k (link k ahead of it), in the
        // order `servo_impulses` assumed.
        if k > 0 {
            A::apply_torque_impulse(&mut rb, -impulses[k - 1]);
        }
        if k < last {
            A::apply_torque_impulse(&mut rb, impulses[k]);
        }
        A::set_linvel(&mut rb, wheel_velocity(state, drive.lat_dv, drive.roll_dv));
    }
}

/// A way to write a link's velocities; neither way wakes the body up.
trait LinkAccess {
    /// What the access hands out for one body.
    type Body<'a>;
    fn body(bodies: &mut RigidBodySet, h: RigidBodyHandle) -> Option<Self::Body<'_>>;
    fn apply_torque_impulse(body: &mut Self::Body<'_>, p: Real);
    fn set_linvel(body: &mut Self::Body<'_>, v: Vector);
}

/// [`BodyAccess::Tracked`]: `&mut RigidBody` from `RigidBodySet::get_mut`.
struct ThroughGetMut;

impl LinkAccess for ThroughGetMut {
    type Body<'a> = &'a mut RigidBody;
    #[inline]
    fn body(bodies: &mut RigidBodySet, h: RigidBodyHandle) -> Option<&mut RigidBody> {
        bodies.get_mut(h)
    }
    #[inline]
    fn apply_torque_impulse(body: &mut &mut RigidBody, p: Real) {
        body.apply_torque_impulse(p, false);
    }
    #[inline]
    fn set_linvel(body: &mut &mut RigidBody, v: Vector) {
        body.set_linvel(v, false);
    }
}

/// [`BodyAccess::VelocityOnly`]: the patch's `RigidBodySet::get_velocity_mut`, whose writers
/// are `RigidBody`'s with `wake_up = false`.
#[cfg(feature = "patched-rapier")]
struct VelocityOnly;

#[cfg(feature = "patched-rapier")]
impl LinkAccess for VelocityOnly {
    type Body<'a> = RigidBodyVelocityMut<'a>;
    #[inline]
    fn body(bodies: &mut RigidBodySet, h: RigidBodyHandle) -> Option<RigidBodyVelocityMut<'_>> {
        bodies.get_velocity_mut(h)
    }
    #[inline]
    fn apply_torque_impulse(body: &mut RigidBodyVelocityMut<'_>, p: Real) {
        body.apply_torque_impulse(p);
    }
    #[inline]
    fn set_linvel(body: &mut RigidBodyVelocityMut<'_>, v: Vector) {
        body.set_linvel(v);
    }
}

/// The joint servos: `tau_j = clamp(Kp (target_j - phi_j) - Kd dphi_j, +-max)`, as the torque
/// impulse `tau_j dt` on link j and its opposite on link j + 1. `phi_j` is the angle of the
/// link ahead (j) relative to the link behind (j + 1), anticlockwise positive: the joints are
/// counted from the tail, and each measures its forward link against its rear one.
///
/// The joints act in turn, head joint first, each reading the rate `dphi_j` after the joint
/// ahead has already changed link j's angular velocity (as rapier would if each impulse were
/// applied to the body when computed; the write-back in [`apply_forces`] does exactly that).
fn servo_impulses(states: &[LinkState], targets: &[f32], drive: &Drive, impulses: &mut [f32]) {
    let mut angvel = [0.0; MAX_LINKS];
    for (w, s) in angvel.iter_mut().zip(states) {
        *w = s.angvel;
    }
    for (j, (&target, impulse)) in targets.iter().zip(impulses.iter_mut()).enumerate() {
        let (a, b) = (&states[j], &states[j + 1]);
        let phi = relative_angle(&b.rotation, &a.rotation);
        let rate = angvel[j] - angvel[j + 1];
        let tau = (drive.kp * (target - phi) - drive.kd * rate)
            .clamp(-drive.max_torque, drive.max_torque);
        let p = tau * drive.dt;
        *impulse = p;
        // rapier's `apply_torque_impulse` on a dynamic body: `w += I^-1 p`, skipped for p = 0.
        if p != 0.0 {
            angvel[j] += a.inv_inertia * p;
            angvel[j + 1] += b.inv_inertia * -p;
        }
    }
}

/// The passive wheels: Coulomb friction on the link centre's velocity, strong across the link
/// (the wheels resist sideways slip) and weak along it (they roll). Each component shrinks
/// towards zero by at most `mu g dt` per physics step, which is the impulse bound
/// `mu m g dt` of Coulomb friction divided by the link's mass.
#[inline]
fn wheel_velocity(state: &LinkState, lat_dv: Real, roll_dv: Real) -> Vector {
    let (v, r) = (state.linvel, state.rotation);
    let along = v.x * r.re + v.y * r.im;
    let across = -v.x * r.im + v.y * r.re;
    let along = along - along.clamp(-roll_dv, roll_dv);
    let across = across - across.clamp(-lat_dv, lat_dv);
    Vector::new(along * r.re - across * r.im, along * r.im + across * r.re)
}
