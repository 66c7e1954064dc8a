//! Rigid-body dynamics under a wrench held over the step, integrated by classic RK4.
//!
//! v' = (f − c_v v) / m,  I ω' = τ_b − c_ω ω − ω × (I ω)  (Euler's equations, tool frame),
//! q' = ½ q ⊗ (0, ω),  p' = v.  The quaternion is renormalised after each step.

use crate::geometry::{Quat, Vec3};
use crate::params::RigidBody;
use nalgebra::Quaternion;

/// Force and torque on the body, world frame (N, N·m).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Wrench {
    /// Force, N.
    pub force: Vec3,
    /// Torque, N·m.
    pub torque: Vec3,
}

/// Kinematic state of the tool.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BodyState {
    /// Position, metres, world frame.
    pub position: Vec3,
    /// Linear velocity, m/s, world frame.
    pub velocity: Vec3,
    /// Orientation (tool to world).
    pub orientation: Quat,
    /// Angular velocity, rad/s, in the tool (body) frame.
    pub angular_velocity: Vec3,
}

impl BodyState {
    /// At rest at `position` with `orientation`.
    pub fn at_rest(position: Vec3, orientation: Quat) -> Self {
        Self { position, velocity: Vec3::zeros(), orientation, angular_velocity: Vec3::zeros() }
    }

    /// Angular velocity in the world frame, rad/s.
    pub fn angular_velocity_world(&self) -> Vec3 {
        self.orientation * self.angular_velocity
    }

    /// Advances the state by `dt` seconds under a constant world-frame wrench (classic RK4).
    pub fn integrate(&self, body: &RigidBody, wrench: &Wrench, dt: f32) -> BodyState {
        let s0 = Stage::from(self);
        let k1 = s0.derivative(body, wrench);
        let k2 = s0.advanced(&k1, 0.5 * dt).derivative(body, wrench);
        let k3 = s0.advanced(&k2, 0.5 * dt).derivative(body, wrench);
        let k4 = s0.advanced(&k3, dt).derivative(body, wrench);
        let h = dt / 6.0;
        let q = s0.q + (k1.q + (k2.q + k3.q) * 2.0 + k4.q) * h;
        BodyState {
            position: s0.p + (k1.p + (k2.p + k3.p) * 2.0 + k4.p) * h,
            velocity: s0.v + (k1.v + (k2.v + k3.v) * 2.0 + k4.v) * h,
            orientation: Quat::new_normalize(q),
            angular_velocity: s0.w + (k1.w + (k2.w + k3.w) * 2.0 + k4.w) * h,
        }
    }
}

/// An RK4 stage: a state, or a derivative of one, with the quaternion not yet renormalised.
#[derive(Clone, Copy)]
struct Stage {
    p: Vec3,
    v: Vec3,
    q: Quaternion<f32>,
    w: Vec3,
}

impl From<&BodyState> for Stage {
    fn from(s: &BodyState) -> Self {
        Stage { p: s.position, v: s.velocity, q: *s.orientation.quaternion(), w: s.angular_velocity }
    }
}

impl Stage {
    fn advanced(&self, d: &Stage, h: f32) -> Stage {
        Stage { p: self.p + d.p * h, v: self.v + d.v * h, q: self.q + d.q * h, w: self.w + d.w * h }
    }

    fn derivative(&self, body: &RigidBody, wrench: &Wrench) -> Stage {
        let orientation = Quat::new_normalize(self.q);
        let torque_body = orientation.inverse_transform_vector(&wrench.torque);
        let inertia = Vec3::from(body.inertia);
        let momentum = inertia.component_mul(&self.w);
        let accel = torque_body - self.w * body.angular_damping - self.w.cross(&momentum);
        Stage {
            p: self.v,
            v: (wrench.force - self.v * body.linear_damping) / body.mass,
            q: self.q * Quaternion::from_imag(self.w) * 0.5,
            w: accel.component_div(&inertia),
        }
    }
}
