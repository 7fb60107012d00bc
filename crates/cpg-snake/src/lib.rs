//! The snake-like robot of the paper's section 4: ten links on passive wheels, nine joints
//! driven by a central pattern generator (eq. 26-27), simulated with rapier2d, seen from above.
//!
//! This crate knows nothing about learning and nothing about the crank course: it is handed
//! wall segments and an action per control step, and it reports the observation
//! `(Lambda, d, nu)` of section 4.1 and whether a link touches a wall.
//!
//! Start from [`Snake`] (built from [`SnakeParams`], wall [`Segment`]s and a [`StartPose`]),
//! [`Snake::step`] (one control step) and [`Snake::observe`] (an [`Observation`]).
//! `docs/simulator.md` explains the physical model and every parameter.
//!
//! ```
//! use cpg_snake::{Point, Segment, Snake, SnakeParams, StartPose};
//!
//! // A corridor 2 m wide along +y.
//! let walls = [Segment::new(-1.0, -3.0, -1.0, 10.0), Segment::new(1.0, -3.0, 1.0, 10.0)];
//! let pose = StartPose { head: Point::new(0.0, 0.0), heading: std::f64::consts::FRAC_PI_2, lambda: 0.0 };
//! let mut snake = Snake::new(SnakeParams::default(), &walls, pose)?;
//! for _ in 0..500 {
//!     let report = snake.step(0)?; // omega0 only: the robot goes straight
//!     assert!(!report.contact);
//! }
//! let obs = snake.observe();
//! assert!(snake.head().y > 0.1 && obs.d > 0.5);
//! # Ok::<(), cpg_snake::SnakeError>(())
//! ```

mod contact;
mod cpg;
mod error;
mod fast_atan2;
mod fingerprint;
mod forces;
mod geometry;
mod params;
mod pose;
mod sensor;
mod snake;
mod snapshot;
mod world;

pub use cpg::{Cpg, MAX_PHASE, MIN_PHASE_STEP, joint_target, wrap_angle};
pub use error::SnakeError;
pub use geometry::{Point, Segment};
pub use params::{
    F32_MAX_MAGNITUDE, F32_MIN_MAGNITUDE, F32_MIN_SPACINGS, MAX_COORDINATE, MAX_HEADING,
    SnakeParams,
};
pub use pose::{LinkPose, StartPose};
pub use sensor::{Observation, SensorReading, sensor_reading};
pub use snake::{Snake, StepReport};
pub use snapshot::Snapshot;
