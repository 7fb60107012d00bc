//! The forces the simulator adds to rapier's: the joint servos and the passive wheels, applied
//! once per physics step.

use crate::world::{World, relative_angle};
use rapier2d::prelude::*;

/// The joint servos: `tau_j = clamp(Kp (target_j - phi_j) - Kd dphi_j, +-max)`, applied as equal
/// and opposite torque impulses on the two links of joint j. `phi_j` is the angle of the link
/// ahead (j) relative to the link behind (j + 1), anticlockwise positive: the joints are
/// counted from the tail, and each measures its forward link against its rear one.
pub(crate) fn apply_servos(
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
pub(crate) fn apply_wheels(world: &mut World, lat_dv: Real, roll_dv: Real) {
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
