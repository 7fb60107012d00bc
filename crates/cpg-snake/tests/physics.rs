//! The simulator's physical behaviour against the paper's description (section 4) and against
//! hand-computed geometry. Runtimes are a few seconds in release mode.

use cpg_snake::{Point, Segment, Snake, SnakeError, SnakeParams, StartPose, sensor_reading};
use std::f64::consts::{FRAC_PI_2, PI, TAU};

/// A wall far away, so that the robot moves freely.
fn open_field() -> Vec<Segment> {
    vec![Segment::new(-100.0, -100.0, 100.0, -100.0)]
}

fn pose(x: f64, y: f64, heading: f64) -> StartPose {
    StartPose {
        head: Point::new(x, y),
        heading,
        lambda: 0.0,
    }
}

fn angle_diff(a: f64, b: f64) -> f64 {
    (a - b + PI).rem_euclid(TAU) - PI
}

/// Direction of the head's displacement over the next `n` steps of omega0.
fn course_over(s: &mut Snake, n: usize) -> f64 {
    let h0 = s.head();
    for _ in 0..n {
        s.step(0).unwrap();
    }
    let h1 = s.head();
    (h1.y - h0.y).atan2(h1.x - h0.x)
}

#[test]
fn omega0_alone_goes_straight_about_one_metre_per_cycle() {
    let mut s = Snake::new(
        SnakeParams::default(),
        &open_field(),
        pose(0.0, 0.0, FRAC_PI_2),
    )
    .unwrap();
    // One cycle to leave the start.
    for _ in 0..1000 {
        s.step(0).unwrap();
    }
    let mut directions = Vec::new();
    for _ in 0..4 {
        let h0 = s.head();
        let dir = course_over(&mut s, 1000);
        let dist = (s.head() - h0).norm();
        // The paper's figure 4: about 13 cycles for the 13.7 m course, about 1 m per cycle.
        assert!((0.8..1.3).contains(&dist), "distance per cycle {dist}");
        directions.push(dir);
    }
    // Straight: the direction of travel changes by less than 1 degree from cycle to cycle.
    for w in directions.windows(2) {
        assert!(
            angle_diff(w[1], w[0]).abs() < 1f64.to_radians(),
            "{directions:?}"
        );
    }
    // And it is the direction the robot was placed in, within 5 degrees.
    assert!(
        angle_diff(directions[0], FRAC_PI_2).abs() < 5f64.to_radians(),
        "{directions:?}"
    );
}

#[test]
fn wheels_keep_lateral_slip_small() {
    let mut s = Snake::new(SnakeParams::default(), &open_field(), pose(0.0, 0.0, 0.3)).unwrap();
    let (mut slip, mut roll) = (0.0, 0.0);
    for t in 0..3000 {
        s.step(0).unwrap();
        if t >= 500 {
            for (along, across) in s.link_velocities() {
                slip += across.abs();
                roll += along.abs();
            }
        }
    }
    // Passive wheels: the links roll along their axes and hardly slip sideways. 5% of the
    // rolling speed is a generous bound for "small"; an isotropic floor would give order 1.
    assert!(slip / roll < 0.05, "slip ratio {}", slip / roll);
}

/// Heading change caused by a burst of `n` impulses started at the first step where the CPG
/// phase reaches `lambda`, measured as the change of the head's course over one cycle.
fn turn_by_burst(lambda: f64, n: usize) -> f64 {
    let mut s = Snake::new(
        SnakeParams::default(),
        &open_field(),
        pose(0.0, 0.0, FRAC_PI_2),
    )
    .unwrap();
    for _ in 0..2000 {
        s.step(0).unwrap();
    }
    while angle_diff(s.lambda(), lambda).abs() > 0.004 {
        s.step(0).unwrap();
    }
    let snap = s.snapshot();
    let before = {
        for _ in 0..1000 {
            s.step(0).unwrap();
        }
        course_over(&mut s, 1000)
    };
    s.restore(&snap).unwrap();
    for _ in 0..n {
        s.step(1).unwrap();
    }
    for _ in n..1000 {
        s.step(0).unwrap();
    }
    let after = course_over(&mut s, 1000);
    angle_diff(after, before)
}

#[test]
fn turn_direction_and_size_depend_on_phase_and_burst_length() {
    // Section 4.2: with the wall on the right the learned policy sends impulses where
    // cos(Lambda - 1.5) > 0, which turns the robot left; opposite phases turn it right.
    let left = turn_by_burst(0.5, 10);
    let right = turn_by_burst(0.5 + PI, 10);
    assert!(
        left > 10f64.to_radians() && left < 60f64.to_radians(),
        "left turn {}",
        left.to_degrees()
    );
    assert!(
        right < -10f64.to_radians() && right > -60f64.to_radians(),
        "right turn {}",
        right.to_degrees()
    );
    // A burst of 3 impulses turns less than a burst of 10 at the same phase.
    let short = turn_by_burst(0.5, 3);
    assert!(
        short.abs() < left.abs(),
        "3 impulses {} vs 10 impulses {}",
        short.to_degrees(),
        left.to_degrees()
    );
}

#[test]
fn sensor_matches_hand_computed_geometry() {
    let up = Point::new(0.0, 1.0);
    let o = Point::new(0.0, 0.0);
    // Wall on the right at x = 1: d = 1, nu = -pi/2 wrapped = 3 pi / 2.
    let walls = [Segment::new(1.0, -5.0, 1.0, 5.0)];
    let r = sensor_reading(&walls, o, up, o).unwrap();
    assert!(
        (r.d - 1.0).abs() < 1e-15 && (r.nu - 1.5 * PI).abs() < 1e-15,
        "{r:?}"
    );
    // Wall on the left at x = -0.5: nu = pi / 2.
    let walls = [Segment::new(-0.5, -5.0, -0.5, 5.0)];
    let r = sensor_reading(&walls, o, up, o).unwrap();
    assert!(
        (r.d - 0.5).abs() < 1e-15 && (r.nu - FRAC_PI_2).abs() < 1e-15,
        "{r:?}"
    );
    // Wall straight ahead: nu = 0 exactly.
    let walls = [Segment::new(-3.0, 2.0, 3.0, 2.0)];
    let r = sensor_reading(&walls, o, up, o).unwrap();
    assert_eq!(r.nu, 0.0);
    assert!((r.d - 2.0).abs() < 1e-15);
    // Nearest point a hair clockwise of straight ahead: nu wraps to just below 2 pi, and a
    // deviation below the rounding of 2 pi gives 0, never 2 pi.
    let walls = [Segment::new(1e-3, 1.0, 5.0, 1.0)];
    let r = sensor_reading(&walls, o, up, o).unwrap();
    assert!(r.nu < TAU && (TAU - r.nu - 1e-3).abs() < 1e-9, "{r:?}");
    let walls = [Segment::new(1e-17, 1.0, 5.0, 1.0)];
    let r = sensor_reading(&walls, o, up, o).unwrap();
    assert!(r.nu < TAU && (r.nu == 0.0 || TAU - r.nu < 1e-15), "{r:?}");
    // The nearest of several walls wins; the diagonal wall y = x + 3 is 3 / sqrt 2 away at
    // 135 degrees, i.e. 45 degrees left of +y.
    let walls = [
        Segment::new(-3.0, 0.0, 1.0, 4.0),
        Segment::new(5.0, -5.0, 5.0, 5.0),
    ];
    let r = sensor_reading(&walls, o, up, o).unwrap();
    assert_eq!(r.nearest_wall, 0);
    assert!(
        (r.d - 3.0 / 2f64.sqrt()).abs() < 1e-12 && (r.nu - PI / 4.0).abs() < 1e-12,
        "{r:?}"
    );
}

#[test]
fn sensor_of_a_placed_robot() {
    // Robot placed at head (0.3, 0) heading +y between walls at x = -1 and x = 1.
    let walls = [
        Segment::new(-1.0, -5.0, -1.0, 5.0),
        Segment::new(1.0, -5.0, 1.0, 5.0),
    ];
    let s = Snake::new(SnakeParams::default(), &walls, pose(0.3, 0.0, FRAC_PI_2)).unwrap();
    let r = s.sensor();
    // The placement puts the mean link direction along the heading (f32 rounding aside).
    assert!(
        angle_diff(r.axis.y.atan2(r.axis.x), FRAC_PI_2).abs() < 1e-5,
        "{r:?}"
    );
    // The sensor point is the head projected onto the axis through the centre of mass: with
    // a vertical axis it has the centre of mass's x and the head's y.
    assert!((r.sensor_point.x - r.centre_of_mass.x).abs() < 1e-5);
    assert!((r.sensor_point.y - 0.0).abs() < 1e-5);
    // Nearest wall is the right one, at distance 1 - x, straight to the right.
    assert!((r.d - (1.0 - r.sensor_point.x)).abs() < 1e-9);
    assert!((r.nu - 1.5 * PI).abs() < 1e-4);
    let obs = s.observe();
    assert_eq!((obs.d, obs.nu, obs.lambda), (r.d, r.nu, 0.0));
}

#[test]
fn contact_is_detected_when_running_into_a_wall_and_not_before() {
    let walls = [Segment::new(-3.0, 1.0, 3.0, 1.0)];
    let mut s = Snake::new(SnakeParams::default(), &walls, pose(0.0, 0.0, FRAC_PI_2)).unwrap();
    assert!(!s.in_contact());
    let mut hit = None;
    for t in 1..=3000 {
        let r = s.step(0).unwrap();
        // A link's footprint reaches at most hypot(0.075, 0.05) = 0.090 m from its centre,
        // 0.097 m with the 5 mm contact margin.
        let max_y = s
            .link_poses()
            .iter()
            .map(|l| l.centre.y)
            .fold(f64::MIN, f64::max);
        if r.contact {
            hit = Some(t);
            assert!(
                max_y > 1.0 - 0.098,
                "contact with the nearest link centre at y = {max_y}"
            );
            break;
        }
        // No link centre may be closer to the wall than its half length without a contact.
        assert!(
            max_y < 1.0 - 0.075,
            "missed contact at step {t}: link centre at y = {max_y}"
        );
    }
    // About 0.9 m to go at about 1.1 mm per step.
    let t = hit.expect("no contact within 3000 steps");
    assert!((500..1500).contains(&t), "contact at step {t}");
    // A robot placed across a wall would touch it before its first step: refused, naming
    // the head and the wall.
    assert_eq!(
        Snake::new(SnakeParams::default(), &walls, pose(0.0, 1.0, FRAC_PI_2)).unwrap_err(),
        SnakeError::StartsInContact { link: 0, wall: 0 }
    );
}

#[test]
fn same_inputs_give_identical_bits_and_restore_replays_exactly() {
    let walls = [
        Segment::new(-1.0, -5.0, -1.0, 50.0),
        Segment::new(1.0, -5.0, 1.0, 50.0),
    ];
    // A fixed action pattern with bursts.
    let action = |t: usize| usize::from(t % 700 < 8 || t % 1300 < 3);
    let run = |n: usize| {
        let mut s = Snake::new(SnakeParams::default(), &walls, pose(0.1, 0.0, FRAC_PI_2)).unwrap();
        for t in 0..n {
            s.step(action(t)).unwrap();
        }
        s
    };
    let bits = |s: &Snake| -> Vec<u64> {
        s.link_poses()
            .iter()
            .flat_map(|l| {
                [
                    l.centre.x.to_bits(),
                    l.centre.y.to_bits(),
                    l.angle.to_bits(),
                ]
            })
            .chain([
                s.lambda().to_bits(),
                s.observe().d.to_bits(),
                s.observe().nu.to_bits(),
            ])
            .collect()
    };
    let a = run(2500);
    let b = run(2500);
    assert_eq!(bits(&a), bits(&b));
    // Snapshot at 1000, go on to 2500, restore, go on again: same bits as the straight run.
    let mut s = run(1000);
    let snap = s.snapshot();
    for t in 1000..2500 {
        s.step(action(t)).unwrap();
    }
    assert_eq!(bits(&s), bits(&a));
    s.restore(&snap).unwrap();
    assert_eq!(s.step_index(), 1000);
    for t in 1000..2500 {
        s.step(action(t)).unwrap();
    }
    assert_eq!(bits(&s), bits(&a));
    // Placing again reproduces a fresh run too.
    s.place(pose(0.1, 0.0, FRAC_PI_2)).unwrap();
    for t in 0..2500 {
        s.step(action(t)).unwrap();
    }
    assert_eq!(bits(&s), bits(&a));
}

#[test]
fn every_bad_input_gets_its_error() {
    let walls = open_field();
    let good = pose(0.0, 0.0, 0.0);
    let bad_param = |f: fn(&mut SnakeParams), name: &str| {
        let mut p = SnakeParams::default();
        f(&mut p);
        match Snake::new(p, &walls, good) {
            Err(SnakeError::InvalidParameter { name: n, .. }) => assert_eq!(n, name),
            other => panic!("{name}: {other:?}"),
        }
    };
    bad_param(|p| p.links = 1, "links");
    bad_param(|p| p.substeps = 0, "substeps");
    bad_param(|p| p.solver_iterations = 0, "solver_iterations");
    bad_param(|p| p.link_length = f64::NAN, "link_length");
    bad_param(|p| p.link_width = 0.0, "link_width");
    bad_param(|p| p.link_mass = -1.0, "link_mass");
    bad_param(|p| p.control_dt = f64::INFINITY, "control_dt");
    bad_param(|p| p.gravity = f64::NAN, "gravity");
    bad_param(|p| p.lateral_friction = -0.1, "lateral_friction");
    bad_param(|p| p.rolling_friction = f64::NAN, "rolling_friction");
    bad_param(|p| p.wall_friction = f64::NAN, "wall_friction");
    bad_param(|p| p.servo_stiffness = f64::NAN, "servo_stiffness");
    bad_param(|p| p.servo_damping = -1.0, "servo_damping");
    bad_param(|p| p.max_torque = 0.0, "max_torque");
    bad_param(|p| p.xi1 = f64::NAN, "xi1");
    bad_param(|p| p.xi2 = f64::INFINITY, "xi2");
    bad_param(|p| p.xi3 = f64::NAN, "xi3");
    bad_param(|p| p.omega0 = f64::NAN, "omega0");
    bad_param(|p| p.delta_omega = f64::NEG_INFINITY, "delta_omega");
    bad_param(|p| p.contact_margin = -1.0, "contact_margin");
    bad_param(|p| p.max_speed = f64::NAN, "max_speed");

    let p = SnakeParams::default;
    assert_eq!(Snake::new(p(), &[], good).unwrap_err(), SnakeError::NoWalls);
    assert!(matches!(
        Snake::new(p(), &[Segment::new(0.0, f64::NAN, 1.0, 1.0)], good),
        Err(SnakeError::InvalidWall { index: 0, .. })
    ));
    assert!(matches!(
        Snake::new(p(), &[walls[0], Segment::new(1.0, 1.0, 1.0, 1.0)], good),
        Err(SnakeError::InvalidWall { index: 1, .. })
    ));
    for bad in [
        pose(f64::NAN, 0.0, 0.0),
        pose(0.0, f64::INFINITY, 0.0),
        pose(0.0, 0.0, f64::NAN),
    ] {
        assert!(matches!(
            Snake::new(p(), &walls, bad),
            Err(SnakeError::InvalidPose { .. })
        ));
    }
    let bad_lambda = StartPose {
        lambda: f64::NAN,
        ..good
    };
    assert!(matches!(
        Snake::new(p(), &walls, bad_lambda),
        Err(SnakeError::InvalidPose { .. })
    ));

    // An invalid action leaves the state untouched and names the step.
    let mut s = Snake::new(p(), &walls, good).unwrap();
    for _ in 0..5 {
        s.step(0).unwrap();
    }
    let before = s.link_poses();
    assert_eq!(
        s.step(2).unwrap_err(),
        SnakeError::InvalidAction { step: 5, action: 2 }
    );
    assert_eq!(s.link_poses(), before);
    assert!(s.place(pose(0.0, f64::NAN, 0.0)).is_err());

    // A runaway state: servos far too stiff for the time step explode within a few steps.
    let wild = SnakeParams {
        servo_stiffness: 1e7,
        max_torque: 1e7,
        ..p()
    };
    let mut s = Snake::new(wild, &walls, good).unwrap();
    let err = (0..1000).find_map(|_| s.step(1).err()).expect("no blow-up");
    assert!(matches!(err, SnakeError::BlowUp { .. }), "{err:?}");

    // A snapshot of another scene is refused.
    let other = Snake::new(p(), &[Segment::new(0.0, 5.0, 1.0, 5.0)], good).unwrap();
    let mut s = Snake::new(p(), &walls, good).unwrap();
    assert!(matches!(
        s.restore(&other.snapshot()),
        Err(SnakeError::ForeignSnapshot { .. })
    ));
}
