//! A few thousand control steps of the snake robot with cpg-snake alone, on rapier2d as
//! published (so through `RigidBodySet::get_mut`, without the `patched-rapier` feature).
//!
//! The run is the scene of the simulator's regression pin for the default robot
//! (`crates/cpg-snake/tests/regression.rs`, `default_robot_scene_hash_is_pinned`): a corridor
//! with a wall across it, impulse bursts at irregular times, every 50 steps the bits of every
//! link pose, joint angle, link velocity and the observation hashed. On the platform the pin
//! was recorded on, the hash must be the pinned one: the published rapier2d and the published
//! body access give the trajectory that the workspace's patched rapier2d and velocity-only
//! access give, bit for bit.

use cpg_snake::{Point, Segment, Snake, SnakeParams, StartPose};
use std::f64::consts::FRAC_PI_2;

/// The pin of `default_robot_scene_hash_is_pinned`, recorded on x86_64 Linux.
const PINNED: u64 = 0x5bae_cd7b_3ba4_898b;

/// FNV-1a over 64-bit words.
fn eat(h: &mut u64, x: u64) {
    for b in x.to_le_bytes() {
        *h ^= b as u64;
        *h = h.wrapping_mul(0x0100_0000_01b3);
    }
}

fn main() -> Result<(), cpg_snake::SnakeError> {
    let walls = [
        Segment::new(-1.0, -5.0, -1.0, 3.0),
        Segment::new(1.0, -5.0, 1.0, 3.0),
        Segment::new(-1.0, 3.0, 1.0, 3.0),
    ];
    let pose = StartPose {
        head: Point::new(0.1, 0.0),
        heading: FRAC_PI_2 + 0.2,
        lambda: 1.0,
    };
    let mut snake = Snake::new(SnakeParams::default(), &walls, pose)?;
    let action = |t: usize| usize::from(t % 700 < 8 || t % 1300 < 3 || t.is_multiple_of(211));
    let mut h = 0xcbf2_9ce4_8422_2325;
    let mut contacts = 0;
    for t in 0..4000 {
        let report = snake.step(action(t))?;
        contacts += usize::from(report.contact);
        eat(&mut h, u64::from(report.contact));
        if t % 50 == 49 {
            for l in snake.link_poses() {
                for x in [l.centre.x, l.centre.y, l.angle] {
                    eat(&mut h, x.to_bits());
                }
            }
            for a in snake.joint_angles() {
                eat(&mut h, a.to_bits());
            }
            for (along, across) in snake.link_velocities() {
                eat(&mut h, along.to_bits());
                eat(&mut h, across.to_bits());
            }
            let obs = snake.observe();
            for x in [obs.lambda, obs.d, obs.nu] {
                eat(&mut h, x.to_bits());
            }
        }
    }
    let head = snake.head();
    println!(
        "cpg-snake alone: 4000 control steps, {contacts} in contact, head at ({:.3}, {:.3}), \
         scene hash {h:#018x}",
        head.x, head.y
    );
    // The bits depend on the platform's libm (sin, cos, atan2), as the pin's test says.
    if cfg!(all(target_arch = "x86_64", target_os = "linux")) {
        assert_eq!(h, PINNED, "scene hash {h:#018x}, pinned {PINNED:#018x}");
    }
    Ok(())
}
