//! The library edges: parameters that pass the f64 checks but vanish or overflow in the f32
//! physics, phase terms that f64 rounds away against each other (the CPG stands still), link
//! dimensions and walls that f32 cannot resolve at their coordinates, start poses too far out
//! for f32 or on a wall, a sensor without walls or with a far one, and a foreign snapshot are
//! typed errors; nothing stands still silently and nothing is NaN. The named tests are the
//! cases `docs/reliability.md` lists; the property tests at the end draw values from the
//! whole range of f64 for every public function of the crate.

use std::f64::consts::{FRAC_PI_2, TAU};

use cpg_snake::{
    Cpg, MAX_COORDINATE, MAX_HEADING, MAX_PHASE, Point, Segment, Snake, SnakeError, SnakeParams,
    StartPose, joint_target, sensor_reading, wrap_angle,
};
use off_nac_tests::seeded_config;
use proptest::prelude::*;

fn walls() -> Vec<Segment> {
    vec![
        Segment::new(-1.0, -3.0, -1.0, 10.0),
        Segment::new(1.0, -3.0, 1.0, 10.0),
    ]
}

fn pose() -> StartPose {
    StartPose {
        head: Point::new(0.0, 0.0),
        heading: std::f64::consts::FRAC_PI_2,
        lambda: 0.0,
    }
}

#[test]
fn values_that_vanish_or_overflow_in_f32_are_refused() {
    let cases: [(&str, SnakeParams); 5] = [
        (
            "link_mass",
            SnakeParams {
                link_mass: 1e-50,
                ..SnakeParams::default()
            },
        ),
        (
            "link_mass",
            SnakeParams {
                link_mass: 1e300,
                ..SnakeParams::default()
            },
        ),
        (
            "control_dt",
            SnakeParams {
                control_dt: 1e-300,
                ..SnakeParams::default()
            },
        ),
        (
            "servo_stiffness",
            SnakeParams {
                servo_stiffness: 1e39,
                ..SnakeParams::default()
            },
        ),
        (
            "link_width",
            SnakeParams {
                link_width: 1e-40,
                ..SnakeParams::default()
            },
        ),
    ];
    for (name, params) in cases {
        match Snake::new(params.clone(), &walls(), pose()) {
            Err(SnakeError::InvalidParameter { name: n, .. }) => assert_eq!(n, name),
            other => panic!("{params:?}: {:?}", other.map(|_| ())),
        }
    }
    // Zero stays allowed where it is meaningful.
    let params = SnakeParams {
        gravity: 0.0,
        rolling_friction: 0.0,
        ..SnakeParams::default()
    };
    assert!(params.validate().is_ok());
}

#[test]
fn poses_and_walls_too_far_for_f32_are_refused() {
    let far = StartPose {
        head: Point::new(1e10, 0.0),
        ..pose()
    };
    assert!(matches!(
        Snake::new(SnakeParams::default(), &walls(), far),
        Err(SnakeError::InvalidPose { .. })
    ));
    let mut snake = Snake::new(SnakeParams::default(), &walls(), pose()).unwrap();
    assert!(matches!(
        snake.place(far),
        Err(SnakeError::InvalidPose { .. })
    ));
    let far_walls = [Segment::new(1e6, 0.0, 1e6, 1.0)];
    assert!(matches!(
        Snake::new(SnakeParams::default(), &far_walls, pose()),
        Err(SnakeError::InvalidWall { index: 0, .. })
    ));
}

#[test]
fn the_sensor_needs_walls_and_finite_inputs() {
    let o = Point::new(0.0, 0.0);
    let up = Point::new(0.0, 1.0);
    assert_eq!(
        sensor_reading(&[], o, up, o).err(),
        Some(SnakeError::NoWalls)
    );
    let nan = Point::new(f64::NAN, 0.0);
    assert!(matches!(
        sensor_reading(&walls(), o, nan, o),
        Err(SnakeError::InvalidSensorInput { .. })
    ));
    assert!(matches!(
        sensor_reading(&walls(), o, Point::new(0.0, 0.0), o),
        Err(SnakeError::InvalidSensorInput { .. })
    ));
    let r = sensor_reading(&walls(), o, up, o).unwrap();
    assert_eq!(r.d, 1.0);
}

#[test]
fn a_foreign_snapshot_names_what_differs() {
    let a = Snake::new(SnakeParams::default(), &walls(), pose()).unwrap();
    let other = SnakeParams {
        link_mass: 0.7,
        ..SnakeParams::default()
    };
    let mut b = Snake::new(other, &walls(), pose()).unwrap();
    let message = b.restore(&a.snapshot()).unwrap_err().to_string();
    assert!(message.contains("link_mass is 0.5"), "{message}");
    assert!(message.contains("0.7"), "{message}");
    let mut c = Snake::new(SnakeParams::default(), &walls()[..1], pose()).unwrap();
    let message = c.restore(&a.snapshot()).unwrap_err().to_string();
    assert!(message.contains("walls"), "{message}");
}

/// Lambda after three steps and the head's displacement after 300, or the error.
fn drive(
    params: SnakeParams,
    walls: &[Segment],
    pose: StartPose,
) -> Result<(f64, f64), SnakeError> {
    let mut s = Snake::new(params, walls, pose)?;
    let start = s.head();
    for _ in 0..3 {
        s.step(0)?;
    }
    let lambda = s.lambda();
    for _ in 3..300 {
        s.step(0)?;
    }
    Ok((lambda, (s.head() - start).norm()))
}

fn refused_parameter(params: SnakeParams, name: &str) {
    match Snake::new(params.clone(), &walls(), pose()) {
        Err(SnakeError::InvalidParameter { name: n, .. }) => assert_eq!(n, name, "{params:?}"),
        other => panic!("{name}: {:?}", other.map(|_| ())),
    }
}

/// omega0 = 1e300 made Lambda + omega0 = omega0 at every step (Lambda stood at 5.5598 rad),
/// omega0 = 1e-300 left Lambda where it was, and delta_omega = 1e-20 made an impulse the same
/// omega as no impulse; xi3 = 1e300 or xi2 = 1e300 froze the wave of eq. 26 the same way (the
/// robot moved 6 and 0.8 cm in 300 steps against 36 cm), xi1 = 1e-50 left every target 0 in
/// f32 (it stood still) and xi1 = 1e300 was reported as a blow-up at step 0.
#[test]
fn phase_terms_that_rounding_erases_are_refused() {
    let d = SnakeParams::default;
    refused_parameter(
        SnakeParams {
            omega0: 1e300,
            ..d()
        },
        "omega0",
    );
    refused_parameter(
        SnakeParams {
            omega0: 1e-300,
            ..d()
        },
        "omega0",
    );
    refused_parameter(
        SnakeParams {
            omega0: 1.0,
            delta_omega: -1.0 + 1e-12,
            ..d()
        },
        "omega0 + delta_omega",
    );
    refused_parameter(
        SnakeParams {
            delta_omega: 1e-20,
            ..d()
        },
        "delta_omega",
    );
    refused_parameter(SnakeParams { xi3: 1e300, ..d() }, "xi3");
    refused_parameter(SnakeParams { xi2: 1e300, ..d() }, "xi2");
    refused_parameter(SnakeParams { xi2: 1e9, ..d() }, "xi2");
    refused_parameter(SnakeParams { xi1: 1e300, ..d() }, "xi1");
    refused_parameter(SnakeParams { xi1: 4.0, ..d() }, "xi1");
    refused_parameter(SnakeParams { xi1: 1e-50, ..d() }, "xi1");
    // Zeros stay meaningful: no CPG input, no impulse, no wave (the robot then stands still
    // because it is told to).
    for params in [
        SnakeParams { omega0: 0.0, ..d() },
        SnakeParams {
            delta_omega: 0.0,
            ..d()
        },
        SnakeParams { xi1: 0.0, ..d() },
        SnakeParams {
            omega0: -0.01,
            xi2: -1.0,
            xi3: -1e3,
            ..d()
        },
    ] {
        assert!(
            drive(params.clone(), &walls(), pose()).is_ok(),
            "{params:?}"
        );
    }
    // And the default advances Lambda by omega0 per step.
    let (lambda, moved) = drive(d(), &walls(), pose()).unwrap();
    assert!((lambda - 3.0 * d().omega0).abs() < 1e-15 && moved > 0.3);
}

/// A link length of 1e-14 m at (50, 50) passed the magnitude check (>= 1e-15) and the robot
/// moved exactly 0.0 m: f32's spacing there is 3.8e-6 m.
#[test]
fn links_that_f32_cannot_resolve_at_the_scene_are_refused() {
    let far_walls = [
        Segment::new(45.0, 40.0, 45.0, 60.0),
        Segment::new(55.0, 40.0, 55.0, 60.0),
    ];
    let far = StartPose {
        head: Point::new(50.0, 50.0),
        heading: FRAC_PI_2,
        lambda: 0.0,
    };
    for (name, params) in [
        (
            "link_length",
            SnakeParams {
                link_length: 1e-14,
                ..SnakeParams::default()
            },
        ),
        (
            "link_width",
            SnakeParams {
                link_width: 1e-14,
                ..SnakeParams::default()
            },
        ),
        (
            "link_length",
            SnakeParams {
                link_length: 1e-2,
                ..SnakeParams::default()
            },
        ),
    ] {
        match Snake::new(params, &far_walls, far) {
            Err(SnakeError::LengthBelowResolution {
                name: n,
                coordinate,
                minimum,
                ..
            }) => {
                assert_eq!(n, name);
                assert!(coordinate >= 55.0 && (minimum - 1e4 * 3.814697265625e-6).abs() < 1e-12);
            }
            other => panic!("{name}: {:?}", other.map(|_| ())),
        }
    }
    // The default robot there moves as it does at the origin.
    let (_, moved) = drive(SnakeParams::default(), &far_walls, far).unwrap();
    assert!(moved > 0.3, "{moved}");
    // A wall shorter than f32 resolves at its coordinates: its two ends are one f32 point.
    assert!(matches!(
        Snake::new(
            SnakeParams::default(),
            &[Segment::new(0.0, 50.0, 0.0, 50.0 + 1e-8), walls()[0]],
            pose()
        ),
        Err(SnakeError::WallTooShort { index: 0, .. })
    ));
}

/// A start pose whose head or body lay across a wall was accepted, and the robot began in
/// contact (an episode over before its first step).
#[test]
fn a_start_pose_on_a_wall_is_refused() {
    let across_head = [Segment::new(-3.0, 0.0, 3.0, 0.0)];
    let across_body = [Segment::new(-3.0, -0.5, 3.0, -0.5)];
    assert_eq!(
        Snake::new(SnakeParams::default(), &across_head, pose()).unwrap_err(),
        SnakeError::StartsInContact { link: 0, wall: 0 }
    );
    match Snake::new(SnakeParams::default(), &across_body, pose()) {
        Err(SnakeError::StartsInContact { link, wall: 0 }) => assert!(link > 0),
        other => panic!("{:?}", other.map(|_| ())),
    }
    // place refuses it too and leaves the robot where it was.
    let mut s = Snake::new(SnakeParams::default(), &walls(), pose()).unwrap();
    s.step(0).unwrap();
    let before = s.link_poses();
    let onto_wall = StartPose {
        head: Point::new(0.95, 0.0),
        ..pose()
    };
    assert!(matches!(
        s.place(onto_wall),
        Err(SnakeError::StartsInContact { wall: 1, .. })
    ));
    assert_eq!((s.link_poses(), s.step_index()), (before, 1));
}

/// A heading of 1e300 was reported as "simulation blew up at step 0", a heading of 1e10 gave
/// links whose f32 orientations did not match their positions (it moved 0.16 m where the same
/// heading reduced by whole turns moved 0.10 m), and a start phase of 1e300 became its
/// remainder against f64's 2 pi; a head at y = -99.9 heading up put the tail beyond -100 m.
#[test]
fn start_poses_out_of_range_name_what_is_wrong() {
    let invalid =
        |pose: StartPose, what: &str| match Snake::new(SnakeParams::default(), &walls(), pose) {
            Err(SnakeError::InvalidPose { what: w, .. }) => assert_eq!(w, what, "{pose:?}"),
            other => panic!("{what}: {:?}", other.map(|_| ())),
        };
    invalid(
        StartPose {
            heading: 1e300,
            ..pose()
        },
        "heading",
    );
    invalid(
        StartPose {
            heading: 1e10,
            ..pose()
        },
        "heading",
    );
    invalid(
        StartPose {
            heading: -MAX_HEADING - 1.0,
            ..pose()
        },
        "heading",
    );
    invalid(
        StartPose {
            lambda: 1e300,
            ..pose()
        },
        "lambda",
    );
    invalid(
        StartPose {
            head: Point::new(0.0, -99.9),
            ..pose()
        },
        "a link centre's y",
    );
    invalid(
        StartPose {
            head: Point::new(1e10, 0.0),
            ..pose()
        },
        "head.x",
    );
    // Headings up to 100 rad, 16 turns, place the robot as their remainder does.
    let turned = StartPose {
        heading: FRAC_PI_2 + 15.0 * TAU,
        ..pose()
    };
    let (_, a) = drive(SnakeParams::default(), &walls(), turned).unwrap();
    let (_, b) = drive(SnakeParams::default(), &walls(), pose()).unwrap();
    assert!((a - b).abs() < 1e-5, "{a} against {b}");
}

/// The public functions of the CPG returned NaN for NaN and infinite inputs, and a phase
/// standing still for increments rounding erases.
#[test]
fn the_cpg_functions_refuse_what_they_cannot_compute() {
    for lambda in [f64::NAN, f64::INFINITY, 1e300, -MAX_PHASE * 2.0] {
        assert!(
            matches!(Cpg::new(lambda), Err(SnakeError::InvalidArgument { .. })),
            "{lambda}"
        );
        assert!(wrap_angle(lambda).is_err(), "{lambda}");
    }
    let mut c = Cpg::new(0.5).unwrap();
    for omega in [f64::INFINITY, f64::NAN, 1e300, 1e-300, -1e-12] {
        assert!(c.advance(omega).is_err(), "{omega}");
        assert_eq!(c.lambda(), 0.5);
    }
    c.advance(0.0).unwrap();
    assert_eq!(c.lambda(), 0.5);
    c.advance(-1.0).unwrap();
    assert!((c.lambda() - (TAU - 0.5)).abs() < 1e-15);
    assert!(joint_target(f64::NAN, 1, 0.5, 0.7, 2.8).is_err());
    assert!(joint_target(0.0, 1, 0.5, 0.7, 1e300).is_err());
    assert!(joint_target(0.0, usize::MAX, 0.5, 0.7, 2.8).is_err());
    assert!(joint_target(0.0, 1, f64::INFINITY, 0.7, 2.8).is_err());
    let target = joint_target(0.0, 1, 0.5, 0.7, 2.8).unwrap();
    assert!((target - 0.5 * 3.5f64.cos()).abs() < 1e-15, "{target}");
    assert_eq!(wrap_angle(-0.5), Ok(TAU - 0.5));
}

/// A wall at x = 1e300 gave d = inf (its squared distance overflowed), a sensor point at 1e200
/// likewise; an axis of (1e-320, 0) was called the zero vector.
#[test]
fn the_sensor_refuses_far_walls_and_points() {
    let o = Point::new(0.0, 0.0);
    let up = Point::new(0.0, 1.0);
    assert!(matches!(
        sensor_reading(&[Segment::new(1e300, -1.0, 1e300, 1.0)], o, up, o),
        Err(SnakeError::InvalidWall { index: 0, .. })
    ));
    let far = Point::new(1e200, 0.0);
    assert!(matches!(
        sensor_reading(&walls(), far, up, far),
        Err(SnakeError::InvalidSensorInput { .. })
    ));
    match sensor_reading(&walls(), o, Point::new(1e-320, 0.0), o) {
        Err(e @ SnakeError::InvalidSensorInput { .. }) => {
            assert!(e.to_string().contains("underflows"), "{e}")
        }
        other => panic!("{other:?}"),
    }
    let r = sensor_reading(&walls(), Point::new(0.0, 99.0), up, Point::new(0.5, 2.0)).unwrap();
    assert!((r.d - 0.5).abs() < 1e-12 && r.nearest_wall == 1, "{r:?}");
}

/// A magnitude from 1e-60 to 1e60.
fn magnitude() -> impl Strategy<Value = f64> {
    (-60i32..=60).prop_map(|e| 10f64.powi(e))
}

/// A value from the whole range of f64: ordinary ones most often, then magnitudes from
/// 1e-300 to 1e300 of either sign, zero, a subnormal, NaN and the infinities.
fn wide() -> impl Strategy<Value = f64> {
    prop_oneof![
        6 => -10.0f64..10.0,
        2 => (-300i32..=300).prop_map(|e| 10f64.powi(e)),
        2 => (-300i32..=300).prop_map(|e| -(10f64.powi(e))),
        1 => Just(0.0),
        1 => Just(5e-324),
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
        1 => Just(f64::NEG_INFINITY),
    ]
}

/// Sets field `field` (0..21, in the order of `SnakeParams`) of `params` to `value`; the two
/// counts take the value's magnitude, rounded, saturated.
fn set_field(params: &mut SnakeParams, field: usize, value: f64) {
    let count = value.abs().min(1e6) as usize;
    match field {
        0 => params.links = count,
        1 => params.link_length = value,
        2 => params.link_width = value,
        3 => params.link_mass = value,
        4 => params.control_dt = value,
        5 => params.substeps = count,
        6 => params.solver_iterations = count,
        7 => params.gravity = value,
        8 => params.lateral_friction = value,
        9 => params.rolling_friction = value,
        10 => params.wall_friction = value,
        11 => params.servo_stiffness = value,
        12 => params.servo_damping = value,
        13 => params.max_torque = value,
        14 => params.xi1 = value,
        15 => params.xi2 = value,
        16 => params.xi3 = value,
        17 => params.omega0 = value,
        18 => params.delta_omega = value,
        19 => params.contact_margin = value,
        _ => params.max_speed = value,
    }
}

/// 30 control steps: a finite state after each, or a typed blow-up.
fn run_finitely(snake: &mut Snake, action: usize) -> Result<(), TestCaseError> {
    for _ in 0..30 {
        match snake.step(action) {
            Ok(_) => {
                let o = snake.observe();
                prop_assert!(o.lambda.is_finite() && o.d.is_finite() && o.nu.is_finite());
                prop_assert!((0.0..TAU).contains(&o.lambda) && (0.0..TAU).contains(&o.nu));
                prop_assert!(snake.head().is_finite());
            }
            Err(SnakeError::BlowUp { .. }) => break,
            Err(e) => prop_assert!(false, "unexpected {e}"),
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(seeded_config(60, 14))]

    /// One physical parameter at any magnitude: either it is refused, or the robot runs 30
    /// control steps with a finite state or stops with a typed blow-up.
    #[test]
    fn any_magnitude_is_refused_or_simulated_finitely(field in 0usize..8, value in magnitude()) {
        let mut params = SnakeParams::default();
        match field {
            0 => params.link_mass = value,
            1 => params.link_length = value,
            2 => params.control_dt = value,
            3 => params.servo_stiffness = value,
            4 => params.max_torque = value,
            5 => params.lateral_friction = value,
            6 => params.gravity = value,
            _ => params.servo_damping = value,
        }
        let Ok(mut snake) = Snake::new(params, &walls(), pose()) else { return Ok(()); };
        run_finitely(&mut snake, 1)?;
    }
}

proptest! {
    #![proptest_config(seeded_config(200, 15))]

    /// Any parameter at any value of f64, NaN and infinity included: refused with
    /// `InvalidParameter` naming it (or, for the link dimensions, refused for the scene), or
    /// 30 finite control steps, or a typed blow-up.
    #[test]
    fn any_parameter_is_refused_or_simulated_finitely(field in 0usize..21, value in wide()) {
        let mut params = SnakeParams::default();
        set_field(&mut params, field, value);
        match Snake::new(params, &walls(), pose()) {
            Ok(mut snake) => run_finitely(&mut snake, 1)?,
            Err(
                SnakeError::InvalidParameter { .. }
                | SnakeError::LengthBelowResolution { .. }
                | SnakeError::InvalidPose { .. }
                | SnakeError::StartsInContact { .. },
            ) => {}
            Err(e) => prop_assert!(false, "unexpected {e}"),
        }
    }

    /// Any start pose: refused with a typed error, or placed clear of the walls with every
    /// link centre within reach of f32, after which it runs finitely; `place` agrees with
    /// `new` and leaves the robot where it was when it refuses. Any action above 1 is refused
    /// without a step.
    #[test]
    fn any_start_pose_is_refused_or_placed_clear(
        x in prop_oneof![3 => -1.0f64..1.0, 1 => wide()],
        y in prop_oneof![3 => -3.0f64..10.0, 1 => wide()],
        heading in prop_oneof![3 => -10.0f64..10.0, 1 => wide()],
        lambda in prop_oneof![3 => -10.0f64..10.0, 1 => wide()],
        action in prop_oneof![3 => 0usize..2, 1 => any::<usize>()],
    ) {
        let start = StartPose { head: Point::new(x, y), heading, lambda };
        let mut placed = Snake::new(SnakeParams::default(), &walls(), pose()).unwrap();
        let before = placed.link_poses();
        let by_place = placed.place(start);
        match Snake::new(SnakeParams::default(), &walls(), start) {
            Ok(mut snake) => {
                prop_assert!(by_place.is_ok());
                prop_assert!(!snake.in_contact());
                let within = |l: &cpg_snake::LinkPose| {
                    l.centre.x.abs() <= MAX_COORDINATE + 1e-4 && l.centre.y.abs() <= MAX_COORDINATE + 1e-4
                };
                prop_assert!(snake.link_poses().iter().all(within));
                let stepped = snake.step(action);
                prop_assert_eq!(stepped.is_err(), action > 1);
                run_finitely(&mut snake, action.min(1))?;
            }
            Err(e) => {
                prop_assert!(
                    matches!(e, SnakeError::InvalidPose { .. } | SnakeError::StartsInContact { .. }),
                    "unexpected {e}"
                );
                // Compared as text, where a NaN value equals itself.
                prop_assert_eq!(format!("{by_place:?}"), format!("{:?}", Err::<(), _>(e)));
                prop_assert_eq!(placed.link_poses(), before);
            }
        }
    }

    /// The CPG's public functions on any input: a phase in [0, 2 pi) that moved by omega
    /// (modulo 2 pi, to 1e-6 rad), a target no larger than |xi1|, or a typed error; never
    /// NaN, and never an increment lost to rounding.
    #[test]
    fn the_cpg_functions_are_exact_or_refused(
        lambda in wide(), omega in wide(), xi1 in wide(), xi2 in wide(), xi3 in wide(),
        i in prop_oneof![3 => 0usize..64, 1 => any::<usize>()],
    ) {
        if let Ok(wrapped) = wrap_angle(lambda) {
            prop_assert!((0.0..TAU).contains(&wrapped));
            prop_assert!(lambda.abs() <= MAX_PHASE);
        }
        if let Ok(mut cpg) = Cpg::new(lambda) {
            let before = cpg.lambda();
            prop_assert!((0.0..TAU).contains(&before));
            match cpg.advance(omega) {
                Ok(()) => {
                    let after = cpg.lambda();
                    prop_assert!((0.0..TAU).contains(&after));
                    // The turn actually made, against omega's remainder: equal modulo 2 pi.
                    let made = (after - before - omega.rem_euclid(TAU)).rem_euclid(TAU);
                    prop_assert!(made.min(TAU - made) < 1e-6, "{before} + {omega:e} -> {after}");
                }
                Err(_) => prop_assert_eq!(cpg.lambda(), before),
            }
        }
        if let Ok(target) = joint_target(lambda, i, xi1, xi2, xi3) {
            prop_assert!(target.is_finite() && target.abs() <= xi1.abs());
        }
    }

    /// The sensor among any walls from any points: a finite distance, an angle in [0, 2 pi)
    /// and the index of a wall, or a typed error.
    #[test]
    fn the_sensor_is_finite_or_refused(
        walls in proptest::collection::vec(
            prop_oneof![3 => -50.0f64..50.0, 1 => wide()], 0..13
        ),
        points in proptest::collection::vec(prop_oneof![3 => -50.0f64..50.0, 1 => wide()], 6),
    ) {
        let walls: Vec<Segment> = walls
            .chunks_exact(4)
            .map(|c| Segment::new(c[0], c[1], c[2], c[3]))
            .collect();
        let p = |k: usize| Point::new(points[2 * k], points[2 * k + 1]);
        if let Ok(r) = sensor_reading(&walls, p(0), p(1), p(2)) {
            prop_assert!(r.d.is_finite() && r.d >= 0.0, "{r:?}");
            prop_assert!((0.0..TAU).contains(&r.nu), "{r:?}");
            prop_assert!(r.nearest_wall < walls.len());
            // The nearest point is no farther than either end of the nearest wall.
            let w = walls[r.nearest_wall];
            let far = (w.a - r.sensor_point).norm().min((w.b - r.sensor_point).norm());
            prop_assert!(r.d <= far + 1e-9, "{r:?}");
        }
    }
}
