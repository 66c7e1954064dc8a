//! A whole scene moved (the demonstration and its workpiece together) and a demonstration
//! retimed: how the features' and the models' independence of pose and pace is tested and
//! measured (MODELS.md, "Pose and pace").

use knack_core::Quat;
use knack_formats::{Mesh, Sample};
use nalgebra::{UnitQuaternion, Vector3};
use rand::Rng;

/// A rigid motion of the scene, and a roll of the tool about its own spray axis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ScenePose {
    pub rotation: UnitQuaternion<f64>,
    /// Metres.
    pub translation: Vector3<f64>,
    /// Radians about the tool's z (spray) axis.
    pub roll: f64,
}

impl Default for ScenePose {
    fn default() -> Self {
        Self {
            rotation: UnitQuaternion::identity(),
            translation: Vector3::zeros(),
            roll: 0.0,
        }
    }
}

impl ScenePose {
    /// A rotation drawn uniformly from SO(3) (Shoemake's method), a translation uniform in a
    /// cube 40 m wide about the origin, and a roll uniform in a full turn.
    pub fn uniform(rng: &mut impl Rng) -> Self {
        let (u1, u2, u3): (f64, f64, f64) = (rng.random(), rng.random(), rng.random());
        let tau = std::f64::consts::TAU;
        let (a, b) = ((1.0 - u1).sqrt(), u1.sqrt());
        let q = nalgebra::Quaternion::new(
            b * (tau * u3).cos(),
            a * (tau * u2).sin(),
            a * (tau * u2).cos(),
            b * (tau * u3).sin(),
        );
        Self {
            rotation: UnitQuaternion::from_quaternion(q),
            translation: Vector3::from_fn(|_, _| rng.random_range(-20.0..20.0)),
            roll: rng.random_range(0.0..tau),
        }
    }

    /// The named poses: headings in steps of 45° about the vertical, vertical walls (the part
    /// stood up about x and about y), an upside-down ceiling, the tool rolled about its spray
    /// axis, and a part 20 m from the origin.
    pub fn named() -> Vec<(String, ScenePose)> {
        let about = |axis: Vector3<f64>, degrees: f64| ScenePose {
            rotation: UnitQuaternion::from_axis_angle(
                &nalgebra::Unit::new_normalize(axis),
                degrees.to_radians(),
            ),
            ..Self::default()
        };
        let mut named: Vec<(String, ScenePose)> = (1..8)
            .map(|k| {
                let deg = 45.0 * f64::from(k);
                (format!("heading {deg}°"), about(Vector3::z(), deg))
            })
            .collect();
        named.push(("wall (90° about x)".into(), about(Vector3::x(), 90.0)));
        named.push(("wall (90° about y)".into(), about(Vector3::y(), 90.0)));
        named.push(("ceiling (180° about x)".into(), about(Vector3::x(), 180.0)));
        let roll = |degrees: f64| ScenePose {
            roll: degrees.to_radians(),
            ..Self::default()
        };
        named.push(("tool rolled 90°".into(), roll(90.0)));
        named.push(("tool rolled 180°".into(), roll(180.0)));
        named.push((
            "moved 20 m".into(),
            ScenePose {
                translation: Vector3::new(20.0, -12.0, 3.0),
                ..Self::default()
            },
        ));
        named
    }

    fn point(&self, p: Vector3<f64>) -> Vector3<f64> {
        self.rotation * p + self.translation
    }

    /// The demonstration as recorded in the moved scene, with the tool rolled.
    pub fn samples(&self, samples: &[Sample]) -> Vec<Sample> {
        let roll = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), self.roll);
        samples
            .iter()
            .map(|s| {
                let q = self.rotation * s.orientation.cast::<f64>() * roll;
                Sample {
                    t: s.t,
                    position: self.point(s.position.cast::<f64>()).cast::<f32>(),
                    orientation: Quat::new_normalize(q.into_inner().cast::<f32>()),
                }
            })
            .collect()
    }

    /// The workpiece in the moved scene.
    pub fn mesh(&self, mesh: &Mesh) -> Mesh {
        Mesh {
            vertices: mesh
                .vertices
                .iter()
                .map(|v| self.point(Vector3::from(*v)).into())
                .collect(),
            triangles: mesh.triangles.clone(),
        }
    }
}

/// The demonstration replayed `pace` times as fast: every time divided by `pace`.
pub fn retimed(samples: &[Sample], pace: f64) -> Vec<Sample> {
    samples
        .iter()
        .map(|s| Sample {
            t: s.t / pace,
            ..*s
        })
        .collect()
}
