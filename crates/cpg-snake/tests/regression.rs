//! Regression pins: the simulator's trajectory for fixed inputs, reduced to one hash.
//!
//! These values are not derived from anything: they are what the simulator computed for these
//! inputs on the revision that split `snake.rs` into modules (recorded on the unsplit code,
//! before the split). They pin the floating-point path of the whole step (CPG, servo targets,
//! wheels, rapier, the sensor and the contact test) so that a refactoring that is meant to
//! change nothing can prove it did not. A deliberate change of the model (a parameter default,
//! the servo law, a rapier upgrade) changes them; then the physical tests in `physics.rs` and
//! the calibration in bench-tasks are the judges, and the pins are re-recorded with a note.
//!
//! The first two pins were recorded with the solver's four iterations per step, the default
//! until the default became one (the two tests now set four explicitly, so that they keep
//! pinning the path they were recorded on); the third pins the default of one iteration,
//! recorded when that default was chosen.
//!
//! The bits depend on the platform's `sin`, `cos` and `atan2` (std calls the system's libm), so
//! the pins hold for the platform they were recorded on, x86_64 Linux, and the tests run only
//! there.
#![cfg(all(target_arch = "x86_64", target_os = "linux"))]

use cpg_snake::{Point, Segment, Snake, SnakeParams, StartPose};
use std::f64::consts::FRAC_PI_2;

/// FNV-1a over 64-bit words.
struct Fnv(u64);

impl Fnv {
    fn new() -> Self {
        Self(0xcbf2_9ce4_8422_2325)
    }
    fn eat(&mut self, x: u64) {
        for b in x.to_le_bytes() {
            self.0 ^= b as u64;
            self.0 = self.0.wrapping_mul(0x0100_0000_01b3);
        }
    }
    fn eat_f64(&mut self, x: f64) {
        self.eat(x.to_bits());
    }
}

/// The scene hash of a run: every 50 control steps, the bits of every link pose, joint angle
/// and link velocity, the CPG phase, the observation and the contact flag.
fn scene_hash(params: SnakeParams, steps: usize) -> u64 {
    // A corridor 2 m wide with a wall across it at y = 3 m, so that the run also meets a wall.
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
    let mut snake = Snake::new(params, &walls, pose).unwrap();
    // Impulse bursts at irregular times, as a learned policy would send them.
    let action = |t: usize| usize::from(t % 700 < 8 || t % 1300 < 3 || t.is_multiple_of(211));
    let mut h = Fnv::new();
    for t in 0..steps {
        let report = snake.step(action(t)).unwrap();
        h.eat(u64::from(report.contact));
        if t % 50 == 49 {
            for l in snake.link_poses() {
                h.eat_f64(l.centre.x);
                h.eat_f64(l.centre.y);
                h.eat_f64(l.angle);
            }
            for a in snake.joint_angles() {
                h.eat_f64(a);
            }
            for (along, across) in snake.link_velocities() {
                h.eat_f64(along);
                h.eat_f64(across);
            }
            let obs = snake.observe();
            h.eat_f64(obs.lambda);
            h.eat_f64(obs.d);
            h.eat_f64(obs.nu);
        }
    }
    h.0
}

#[test]
fn four_iteration_robot_scene_hash_is_pinned() {
    let params = SnakeParams {
        solver_iterations: 4,
        ..SnakeParams::default()
    };
    let h = scene_hash(params, 4000);
    assert_eq!(h, 0xf3dc_fa27_9a3b_a07a, "scene hash {h:#018x}");
}

#[test]
fn default_robot_scene_hash_is_pinned() {
    let h = scene_hash(SnakeParams::default(), 4000);
    assert_eq!(h, 0x5bae_cd7b_3ba4_898b, "scene hash {h:#018x}");
}

#[test]
fn longer_robot_with_substeps_scene_hash_is_pinned() {
    // More links and more physics steps per control step than the default, so that the joint
    // target buffer and the sub-step loop run on other sizes.
    let params = SnakeParams {
        links: 14,
        substeps: 3,
        solver_iterations: 4,
        ..SnakeParams::default()
    };
    let h = scene_hash(params, 2000);
    assert_eq!(h, 0x962a_581a_1902_85b3, "scene hash {h:#018x}");
}
