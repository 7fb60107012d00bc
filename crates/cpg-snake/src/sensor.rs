//! The wall sensor of section 4.1: the observation `(Lambda, d, nu)` and the reading behind it.

use crate::cpg::wrap;
use crate::geometry::{Point, Segment};
use crate::world::{World, check_walls, largest_coordinate};
use crate::{MAX_COORDINATE, SnakeError};

/// What the actor sees, the paper's `s = [Lambda, d, nu]'` (section 4.1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Observation {
    /// CPG phase Lambda in `[0, 2 pi)`.
    pub lambda: f64,
    /// Distance from the sensor point to the nearest wall (m).
    pub d: f64,
    /// Angle from the direction of travel to the nearest wall, anticlockwise, in `[0, 2 pi)`;
    /// 0 means the wall is straight ahead.
    pub nu: f64,
}

/// The full sensor reading behind an [`Observation`], for plots and diagnostics.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorReading {
    /// Centre of mass of the links.
    pub centre_of_mass: Point,
    /// Unit direction of travel (the body axis, pointing to the head).
    pub axis: Point,
    /// The sensor point: the head's centre projected onto the body axis.
    pub sensor_point: Point,
    /// The nearest point of the nearest wall.
    pub nearest_wall_point: Point,
    /// Index of the nearest wall segment.
    pub nearest_wall: usize,
    /// Distance d (m).
    pub d: f64,
    /// Angle nu in `[0, 2 pi)`.
    pub nu: f64,
}

/// The sensor reading for a body at `com` with unit `axis` and sensor point `sensor_point`.
/// Exposed for tests against hand-computed geometry.
///
/// The scene is held to the simulator's rules, so that the squared distances stay far from
/// overflow (a wall at x = 1e300 gave d = inf): the walls as [`crate::Snake::new`] checks
/// them, and the points within [`MAX_COORDINATE`] of the origin on each axis.
///
/// Errors: [`SnakeError::NoWalls`] for no walls (there is no nearest wall, and the distance
/// would be infinite), [`SnakeError::InvalidWall`] or [`SnakeError::WallTooShort`] for a wall
/// the simulator refuses, [`SnakeError::InvalidSensorInput`] for a point or axis that is not
/// finite, a point beyond [`MAX_COORDINATE`], or an axis of zero length.
pub fn sensor_reading(
    walls: &[Segment],
    com: Point,
    axis: Point,
    sensor_point: Point,
) -> Result<SensorReading, SnakeError> {
    check_walls(walls)?;
    if !(com.is_finite() && axis.is_finite() && sensor_point.is_finite()) {
        return Err(SnakeError::InvalidSensorInput {
            reason: "a point or the axis is not finite",
        });
    }
    if largest_coordinate([com, sensor_point]) > MAX_COORDINATE {
        return Err(SnakeError::InvalidSensorInput {
            reason: "a point lies farther than MAX_COORDINATE (100 m) from the origin",
        });
    }
    if axis.norm() == 0.0 {
        return Err(SnakeError::InvalidSensorInput {
            reason: "the axis is the zero vector, or so short that its squared length underflows to 0",
        });
    }
    Ok(nearest_wall(walls, com, axis, sensor_point))
}

/// The reading for inputs known to be valid (the simulator's own, walls checked at
/// construction).
fn nearest_wall(walls: &[Segment], com: Point, axis: Point, sensor_point: Point) -> SensorReading {
    let mut best = (f64::INFINITY, 0usize, sensor_point);
    for (i, w) in walls.iter().enumerate() {
        let q = w.closest_point(sensor_point);
        let d2 = (q - sensor_point).norm_squared();
        if d2 < best.0 {
            best = (d2, i, q);
        }
    }
    let (d2, nearest_wall, q) = best;
    let d = d2.sqrt();
    let v = q - sensor_point;
    let nu = if d > 0.0 {
        wrap(axis.cross(v).atan2(axis.dot(v)))
    } else {
        0.0
    };
    SensorReading {
        centre_of_mass: com,
        axis,
        sensor_point,
        nearest_wall_point: q,
        nearest_wall,
        d,
        nu,
    }
}

impl World {
    /// The sensor reading of the body in this world among `walls`.
    ///
    /// The direction of travel is the mean of the links' unit axes. Over one wave of the body
    /// (xi2 = 2 pi / 9 across nine joints) the links' deviations from the mean direction cancel,
    /// so this axis follows the path and hardly oscillates with the gait.
    pub(crate) fn sense(&self, walls: &[Segment]) -> SensorReading {
        let mut com = Point::default();
        let mut dir = Point::default();
        for state in &self.states {
            com = com + state.centre();
            dir = dir + state.axis();
        }
        let n = self.links.len() as f64;
        com = com * (1.0 / n);
        let len = dir.norm();
        let axis = if len > 1e-12 {
            dir * (1.0 / len)
        } else {
            self.states[0].axis()
        };
        let head = self.head();
        let sensor_point = com + axis * (head - com).dot(axis);
        nearest_wall(walls, com, axis, sensor_point)
    }
}
