//! The library edges (issue 14): parameters that pass the f64 checks but vanish or overflow in
//! the f32 physics, start poses too far out for f32, a sensor without walls and a foreign
//! snapshot are typed errors; nothing stands still silently. `docs/reliability.md` lists
//! what was tried.

use cpg_snake::{Point, Segment, Snake, SnakeError, SnakeParams, StartPose, sensor_reading};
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

/// A magnitude from 1e-60 to 1e60.
fn magnitude() -> impl Strategy<Value = f64> {
    (-60i32..=60).prop_map(|e| 10f64.powi(e))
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
        for _ in 0..30 {
            match snake.step(1) {
                Ok(_) => {
                    let o = snake.observe();
                    prop_assert!(o.lambda.is_finite() && o.d.is_finite() && o.nu.is_finite());
                    prop_assert!(snake.head().is_finite());
                }
                Err(SnakeError::BlowUp { .. }) => break,
                Err(e) => prop_assert!(false, "unexpected {e}"),
            }
        }
    }
}
