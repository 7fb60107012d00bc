//! The scene fingerprint: a hash of everything that shapes a scene, so that a snapshot is
//! restored only into a simulator of the same scene.

use crate::geometry::Segment;
use crate::params::SnakeParams;

/// FNV-1a over the bit patterns of every parameter and every wall end point.
pub(crate) fn fingerprint(params: &SnakeParams, walls: &[Segment]) -> u64 {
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
