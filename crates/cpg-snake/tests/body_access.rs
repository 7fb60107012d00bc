//! The two ways the servos and wheels can write the links give the same robot, bit for bit:
//! `RigidBodySet::get_mut`, the access of rapier2d as published (the path of a build without
//! the `patched-rapier` feature), and the velocity-only access of the patched rapier2d
//! (`vendor/rapier2d/PATCH.md`, the path of a build with it). One build with the feature runs
//! both side by side, switched by `Snake::use_published_body_access`.
//!
//! Each step compares the bits of every link pose, joint angle and link velocity, the
//! observation and the step report, over runs that turn, press against a wall, are placed
//! again and restored from snapshots, for the default robot, four solver iterations, and a
//! longer robot with three physics steps per control step.
//!
//! Without the feature there is only one path, and the test is reported as ignored.

use cpg_snake::{Point, Segment, Snake, SnakeParams, StartPose};
use std::f64::consts::FRAC_PI_2;

/// A corridor 2 m wide with a wall across it at y = 3 m (the scene of the regression pins), so
/// that every run meets a wall and stays pressed against it.
fn walls() -> [Segment; 3] {
    [
        Segment::new(-1.0, -5.0, -1.0, 3.0),
        Segment::new(1.0, -5.0, 1.0, 3.0),
        Segment::new(-1.0, 3.0, 1.0, 3.0),
    ]
}

fn pose(x: f64, tilt: f64) -> StartPose {
    StartPose {
        head: Point::new(x, 0.0),
        heading: FRAC_PI_2 + tilt,
        lambda: 1.0,
    }
}

/// Impulse bursts at irregular times, as a learned policy would send them.
fn action(t: usize) -> usize {
    usize::from(t % 700 < 8 || t % 1300 < 3 || t.is_multiple_of(211))
}

/// The bits of everything the simulator reports about its state.
fn state_bits(snake: &Snake) -> Vec<u64> {
    let mut bits = Vec::new();
    for l in snake.link_poses() {
        bits.extend([l.centre.x, l.centre.y, l.angle].map(f64::to_bits));
    }
    bits.extend(snake.joint_angles().into_iter().map(f64::to_bits));
    for (along, across) in snake.link_velocities() {
        bits.extend([along.to_bits(), across.to_bits()]);
    }
    let obs = snake.observe();
    bits.extend([obs.lambda, obs.d, obs.nu].map(f64::to_bits));
    bits.extend([u64::from(snake.in_contact()), snake.step_index()]);
    bits
}

/// Steps both robots `steps` times with the same actions, comparing them after every step;
/// returns how many of the steps ended in contact with a wall.
fn step_both(velocity_only: &mut Snake, published: &mut Snake, steps: usize, what: &str) -> usize {
    let mut contacts = 0;
    for t in 0..steps {
        let a = action(t);
        let (fast, slow) = (velocity_only.step(a), published.step(a));
        assert_eq!(fast, slow, "{what}: the step report of step {t}");
        assert_eq!(
            state_bits(velocity_only),
            state_bits(published),
            "{what}: the state after step {t}"
        );
        contacts += usize::from(fast.unwrap().contact);
    }
    contacts
}

#[test]
#[cfg_attr(
    not(feature = "patched-rapier"),
    ignore = "needs the patched rapier2d (the patched-rapier feature)"
)]
fn published_and_velocity_only_body_access_give_the_same_trajectories() {
    let configurations = [
        ("default robot", SnakeParams::default(), 3000),
        (
            "four solver iterations",
            SnakeParams {
                solver_iterations: 4,
                ..SnakeParams::default()
            },
            1500,
        ),
        (
            "fourteen links, three physics steps per control step",
            SnakeParams {
                links: 14,
                substeps: 3,
                ..SnakeParams::default()
            },
            1000,
        ),
    ];
    for (what, params, steps) in configurations {
        let walls = walls();
        let mut velocity_only = Snake::new(params.clone(), &walls, pose(0.1, 0.2)).unwrap();
        let mut published = Snake::new(params, &walls, pose(0.1, 0.2)).unwrap();
        assert!(velocity_only.uses_velocity_only_access());
        published.use_published_body_access();
        assert!(!published.uses_velocity_only_access());

        let contacts = step_both(&mut velocity_only, &mut published, steps, what);
        // Pressed against a wall for a good part of the run (1142, 458 and 202 of the steps),
        // so that the contact solver's path is compared as well as the free gait's.
        assert!(contacts > 100, "{what}: {contacts} steps in contact");
        // A snapshot of each, a few hundred steps on, then back: the access is the
        // simulator's, not the state's, so each keeps its own after a restore.
        let (fast_snapshot, slow_snapshot) = (velocity_only.snapshot(), published.snapshot());
        step_both(&mut velocity_only, &mut published, 300, what);
        velocity_only.restore(&fast_snapshot).unwrap();
        published.restore(&slow_snapshot).unwrap();
        assert!(!published.uses_velocity_only_access());
        step_both(&mut velocity_only, &mut published, 300, what);
        // Placed again elsewhere, turned towards the left wall.
        velocity_only.place(pose(-0.3, 0.5)).unwrap();
        published.place(pose(-0.3, 0.5)).unwrap();
        step_both(&mut velocity_only, &mut published, 800, what);
    }
}
