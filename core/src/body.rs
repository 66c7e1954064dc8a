//! Rigid-body dynamics under a wrench held over the step (force in the world frame, torque in
//! the tool frame), integrated by classic RK4.
//!
//! v' = (f − c_v v) / m,  I ω' = τ_b − c_ω ω − ω × (I ω)  (Euler's equations, tool frame),
//! q' = ½ q ⊗ (0, ω),  p' = v.  The quaternion is renormalised after each step.

use crate::geometry::{Quat, Vec3};
use crate::params::RigidBody;
use nalgebra::Quaternion;

/// Force and torque on the body.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Wrench {
    /// Force, N, world frame.
    pub force: Vec3,
    /// Torque, N·m, tool frame.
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
        Self {
            position,
            velocity: Vec3::zeros(),
            orientation,
            angular_velocity: Vec3::zeros(),
        }
    }

    /// Angular velocity in the world frame, rad/s.
    pub fn angular_velocity_world(&self) -> Vec3 {
        self.orientation * self.angular_velocity
    }

    /// Advances the state by `dt` seconds (classic RK4) under `wrench`, held over the step as a
    /// tool-mounted actuator holds it: the force fixed in the world frame, the torque fixed in
    /// the tool frame.
    pub fn integrate(&self, body: &RigidBody, wrench: &Wrench, dt: f32) -> BodyState {
        self.advance(&Dynamics::new(body), wrench, dt)
    }

    /// [`BodyState::integrate`] with the body's reciprocals worked out beforehand.
    pub(crate) fn advance(&self, body: &Dynamics, wrench: &Wrench, dt: f32) -> BodyState {
        let m = Model {
            body,
            force: wrench.force.into(),
            torque_body: wrench.torque.into(),
        };
        let s0 = self.packed();
        let k1 = derivative(&s0, &m);
        let k2 = derivative(&axpy(&s0, &k1, 0.5 * dt), &m);
        let k3 = derivative(&axpy(&s0, &k2, 0.5 * dt), &m);
        let k4 = derivative(&axpy(&s0, &k3, dt), &m);
        let h = dt * (1.0 / 6.0);
        let mut s1 = s0;
        for (((x, a), (b, c)), d) in s1.iter_mut().zip(&k1).zip(k2.iter().zip(&k3)).zip(&k4) {
            *x += (a + (b + c) * 2.0 + d) * h;
        }
        Self::unpacked(&s1)
    }

    fn packed(&self) -> Packed {
        let (p, v, w) = (&self.position, &self.velocity, &self.angular_velocity);
        let q = self.orientation.quaternion();
        [
            p.x, p.y, p.z, v.x, v.y, v.z, q.w, q.i, q.j, q.k, w.x, w.y, w.z,
        ]
    }

    fn unpacked(s: &Packed) -> Self {
        let [px, py, pz, vx, vy, vz, qw, qx, qy, qz, wx, wy, wz] = *s;
        BodyState {
            position: Vec3::new(px, py, pz),
            velocity: Vec3::new(vx, vy, vz),
            orientation: Quat::new_normalize(Quaternion::new(qw, qx, qy, qz)),
            angular_velocity: Vec3::new(wx, wy, wz),
        }
    }
}

/// An RK4 stage, or its derivative: position, velocity, quaternion (w first, not yet
/// renormalised), body angular velocity. Flat scalars: this is most of a tick's work, and
/// 3-vectors in 4-wide registers cost more shuffles than arithmetic here.
type Packed = [f32; 13];

/// `s + k · h`, element by element.
fn axpy(s: &Packed, k: &Packed, h: f32) -> Packed {
    let mut out = *s;
    for (o, d) in out.iter_mut().zip(k) {
        *o += d * h;
    }
    out
}

#[inline(always)]
fn derivative(s: &Packed, m: &Model) -> Packed {
    let [_, _, _, vx, vy, vz, qw, qx, qy, qz, wx, wy, wz] = *s;
    let [tbx, tby, tbz] = m.torque_body;
    // I ω' = τ − c ω − ω × (I ω)
    let [ix, iy, iz] = m.body.inertia;
    let [jx, jy, jz] = m.body.inverse_inertia;
    let (lx, ly, lz) = (ix * wx, iy * wy, iz * wz);
    let c = m.body.angular_damping;
    // q' = ½ q ⊗ (0, ω)
    let (hx, hy, hz) = (0.5 * wx, 0.5 * wy, 0.5 * wz);
    let [fx, fy, fz] = m.force;
    let (cv, im) = (m.body.linear_damping, m.body.inverse_mass);
    [
        vx,
        vy,
        vz,
        (fx - vx * cv) * im,
        (fy - vy * cv) * im,
        (fz - vz * cv) * im,
        -qx * hx - qy * hy - qz * hz,
        qw * hx + qy * hz - qz * hy,
        qw * hy + qz * hx - qx * hz,
        qw * hz + qx * hy - qy * hx,
        (tbx - wx * c - (wy * lz - wz * ly)) * jx,
        (tby - wy * c - (wz * lx - wx * lz)) * jy,
        (tbz - wz * c - (wx * ly - wy * lx)) * jz,
    ]
}

/// The body's coefficients, with the reciprocals every stage needs worked out once.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Dynamics {
    inertia: [f32; 3],
    inverse_inertia: [f32; 3],
    inverse_mass: f32,
    linear_damping: f32,
    angular_damping: f32,
}

impl Dynamics {
    pub(crate) fn new(body: &RigidBody) -> Self {
        let [ix, iy, iz] = body.inertia;
        Dynamics {
            inertia: body.inertia,
            inverse_inertia: [1.0 / ix, 1.0 / iy, 1.0 / iz],
            inverse_mass: 1.0 / body.mass,
            linear_damping: body.linear_damping,
            angular_damping: body.angular_damping,
        }
    }
}

/// The body and the wrench held over one step.
struct Model<'a> {
    body: &'a Dynamics,
    force: [f32; 3],
    torque_body: [f32; 3],
}
