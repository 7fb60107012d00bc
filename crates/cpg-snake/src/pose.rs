//! Where the robot stands: the start pose handed in by the caller, the pose of one link, and the
//! resting posture of the whole body at a CPG phase.

use crate::cpg::joint_target;
use crate::geometry::Point;
use crate::{MAX_COORDINATE, SnakeError, SnakeParams};

/// Where to put the robot: the head link's centre and the heading of the body axis.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct StartPose {
    /// Centre of the head link (m).
    pub head: Point,
    /// Direction of the body axis (radians, anticlockwise from +x); the body trails behind.
    pub heading: f64,
    /// Initial CPG phase Lambda (rad). The body is placed at rest in the posture the servos
    /// aim for at this phase, so the first steps have no start-up transient.
    pub lambda: f64,
}

/// One link's pose: centre and orientation (the link's long axis points to the head).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinkPose {
    /// Centre of the link (m).
    pub centre: Point,
    /// Orientation of the long axis (rad, anticlockwise from +x).
    pub angle: f64,
}

impl StartPose {
    /// The pose itself if every number in it is finite.
    pub(crate) fn checked(self) -> Result<Self, SnakeError> {
        if !self.head.is_finite() {
            return Err(SnakeError::InvalidPose {
                reason: "non-finite head position",
            });
        }
        if self.head.x.abs() > MAX_COORDINATE || self.head.y.abs() > MAX_COORDINATE {
            return Err(SnakeError::InvalidPose {
                reason: "head position farther than MAX_COORDINATE (100 m) from the origin, where f32 physics would round the motion away",
            });
        }
        if !self.heading.is_finite() {
            return Err(SnakeError::InvalidPose {
                reason: "non-finite heading",
            });
        }
        if !self.lambda.is_finite() {
            return Err(SnakeError::InvalidPose {
                reason: "non-finite CPG phase",
            });
        }
        Ok(self)
    }
}

/// Link centres and angles of the body at rest in the servo posture of phase `lambda`, with the
/// mean link direction along `heading` and the head's centre at `head`.
pub(crate) fn posture(params: &SnakeParams, pose: &StartPose) -> Vec<LinkPose> {
    let n_joints = params.links - 1;
    let mut angles = vec![0.0_f64; params.links];
    for j in 0..n_joints {
        let phi = joint_target(
            pose.lambda,
            n_joints - j,
            params.xi1,
            params.xi2,
            params.xi3,
        );
        // phi is the angle of link j relative to link j + 1.
        angles[j + 1] = angles[j] - phi;
    }
    let (mut sx, mut sy) = (0.0, 0.0);
    for &a in &angles {
        sx += a.cos();
        sy += a.sin();
    }
    let turn = pose.heading - sy.atan2(sx);
    let half = 0.5 * params.link_length;
    let mut out = Vec::with_capacity(params.links);
    let mut centre = pose.head;
    for (k, a) in angles.iter().enumerate() {
        let angle = a + turn;
        if k > 0 {
            let prev = out.last().map(|l: &LinkPose| l.angle).unwrap_or(angle);
            centre = centre - Point::from_angle(prev) * half - Point::from_angle(angle) * half;
        }
        out.push(LinkPose { centre, angle });
    }
    out
}
