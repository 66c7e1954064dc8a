//! Small rotation helpers on nalgebra types. Transcendental functions come from `libm` so that
//! every platform computes the same bits.

use nalgebra::{Quaternion, UnitQuaternion, Vector3};

/// A 3-vector in metres (or m/s, rad/s, N, N·m by context), world frame unless stated.
pub type Vec3 = Vector3<f32>;
/// A unit quaternion, w-first, rotating tool-frame vectors into the world frame.
pub type Quat = UnitQuaternion<f32>;

/// A position and an orientation.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Pose {
    /// Tool-centre point, metres, world frame.
    pub position: Vec3,
    /// Tool orientation; its +Z axis is the spray (approach) direction.
    pub orientation: Quat,
}

impl Pose {
    /// The identity orientation at `position`.
    pub fn at(position: Vec3) -> Self {
        Self {
            position,
            orientation: Quat::identity(),
        }
    }

    /// The tool's +Z axis (spray direction) in the world frame.
    pub fn tool_axis(&self) -> Vec3 {
        self.orientation * Vec3::z()
    }
}

/// Rotation vector (axis times angle, radians) of the shortest rotation `q`.
pub fn rotation_vector(q: &Quaternion<f32>) -> Vec3 {
    let (w, v) = if q.w < 0.0 {
        (-q.w, -q.imag())
    } else {
        (q.w, q.imag())
    };
    let n = v.norm();
    // Below 1e-6 the series 2/w is exact to f32 precision and avoids 0/0.
    let scale = if n > 1e-6 {
        2.0 * libm::atan2f(n, w) / n
    } else {
        2.0 / w.max(0.5)
    };
    v * scale
}

/// Rotation of `angle` radians about the unit vector `axis`.
pub fn axis_angle(axis: &Vec3, angle: f32) -> Quat {
    let half = 0.5 * angle;
    let s = libm::sinf(half);
    Quat::new_unchecked(Quaternion::new(
        libm::cosf(half),
        axis.x * s,
        axis.y * s,
        axis.z * s,
    ))
}

/// Normalised linear interpolation between two orientations, along the shorter arc.
pub fn nlerp(a: &Quat, b: &Quat, u: f32) -> Quat {
    let qa = a.quaternion();
    let qb = if qa.dot(b.quaternion()) < 0.0 {
        -b.quaternion()
    } else {
        *b.quaternion()
    };
    Quat::new_normalize(qa * (1.0 - u) + qb * u)
}

/// Angle in radians between two vectors (0 when either is zero).
pub fn angle_between(a: &Vec3, b: &Vec3) -> f32 {
    libm::atan2f(a.cross(b).norm(), a.dot(b))
}
