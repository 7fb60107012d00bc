//! The wall sensor of section 4.1: the observation `(Lambda, d, nu)` and the reading behind it.

use crate::SnakeError;
use crate::cpg::wrap_angle;
use crate::geometry::{Point, Segment};
use crate::world::World;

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
/// Errors: [`SnakeError::NoWalls`] for no walls (there is no nearest wall, and the distance
/// would be infinite), [`SnakeError::InvalidSensorInput`] for a non-finite point or axis, or
/// a zero axis, [`SnakeError::InvalidWall`] for a non-finite wall end point.
pub fn sensor_reading(
    walls: &[Segment],
    com: Point,
    axis: Point,
    sensor_point: Point,
) -> Result<SensorReading, SnakeError> {
    if walls.is_empty() {
        return Err(SnakeError::NoWalls);
    }
    if let Some(index) = walls
        .iter()
        .position(|w| !(w.a.is_finite() && w.b.is_finite()))
    {
        return Err(SnakeError::InvalidWall {
            index,
            reason: "non-finite end point",
        });
    }
    if !(com.is_finite() && axis.is_finite() && sensor_point.is_finite()) {
        return Err(SnakeError::InvalidSensorInput {
            reason: "a point or the axis is not finite",
        });
    }
    if axis.norm() == 0.0 {
        return Err(SnakeError::InvalidSensorInput {
            reason: "the axis is the zero vector",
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
        wrap_angle(axis.cross(v).atan2(axis.dot(v)))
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
