//! How a demonstration is recorded: a teaching device samples the tool at its own rate, with
//! position and orientation noise, a hand's tremor and time-stamp jitter. Datasets apply a
//! [`Recording`] to each simulated demonstration before its features are computed, so the
//! trainer and `knack eval` see demonstrations degraded the way a real recording is, and the
//! degradation lives in one place (here).

use knack_formats::Sample;
use nalgebra::{UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

type Vec3 = Vector3<f32>;

/// The reference's human-noise wobble: three sines at relative frequencies 1, 2.1 and 4.3 with
/// weights 0.5, 0.25 and 0.125 (normalised to sum 1), a random phase per axis.
const TREMOR_FREQUENCIES: [f64; 3] = [1.0, 2.1, 4.3];
const TREMOR_WEIGHTS: [f64; 3] = [0.5 / 0.875, 0.25 / 0.875, 0.125 / 0.875];
/// The wobble's base frequency, Hz (the reference does not state one; a slow hand drift).
const TREMOR_HZ: f64 = 1.0;

/// A teaching device's recording of the tool. The default records every controller tick
/// exactly.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Recording {
    /// Samples per second; `None` records every controller tick.
    pub rate_hz: Option<f64>,
    /// Standard deviation of Gaussian noise on each position axis, metres.
    pub position_noise: f64,
    /// Standard deviation of each component of a random rotation vector applied to each
    /// sample's orientation, radians.
    pub orientation_noise: f64,
    /// Amplitude of the tremor wobble added to the position, metres.
    pub tremor: f64,
    /// Standard deviation of the time-stamp jitter, seconds: the device stamps sample k at
    /// k / rate while it was taken that much off (clipped to a third of the period).
    pub time_jitter: f64,
    /// Each demonstration draws its own recording ([`Recording::draw`]): half are
    /// recorded exactly, the others at a rate log-uniform between `rate_hz` and the robot's
    /// and with each amount uniform between 0 and the one above (training on recordings of
    /// every quality).
    #[serde(default)]
    pub varied: bool,
}

/// Which recording setting is unusable.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RecordingError {
    #[error("{0} must be non-negative and finite")]
    Negative(&'static str),
    #[error("the recording rate must be a finite number of samples per second above 0 and at most the robot's rate, {robot} Hz")]
    Rate { robot: u32 },
    #[error("time jitter needs a recording rate")]
    JitterWithoutRate,
}

impl Recording {
    /// Checks every setting against a controller running at `robot_hz`.
    pub fn validate(&self, robot_hz: u32) -> Result<(), RecordingError> {
        let amounts = [
            ("position noise", self.position_noise),
            ("orientation noise", self.orientation_noise),
            ("tremor", self.tremor),
            ("time jitter", self.time_jitter),
        ];
        if let Some((name, _)) = amounts.iter().find(|(_, v)| !(v.is_finite() && *v >= 0.0)) {
            return Err(RecordingError::Negative(name));
        }
        match self.rate_hz {
            Some(r) if !(r.is_finite() && r > 0.0 && r <= f64::from(robot_hz)) => {
                Err(RecordingError::Rate { robot: robot_hz })
            }
            None if self.time_jitter > 0.0 => Err(RecordingError::JitterWithoutRate),
            _ => Ok(()),
        }
    }

    /// True when every tick is recorded as it is.
    pub fn is_exact(&self) -> bool {
        *self == Self::default()
    }

    /// One demonstration's recording drawn from this varied one: exact with p = 1/2, else a
    /// rate log-uniform between `rate_hz` and `robot_hz` (every tick where `rate_hz` is none)
    /// and each amount uniform between 0 and this one's.
    pub fn draw(&self, robot_hz: u32, rng: &mut ChaCha8Rng) -> Recording {
        if rng.random::<f64>() < 0.5 {
            return Recording::default();
        }
        let mut amount = |x: f64| x * rng.random::<f64>();
        let (position_noise, orientation_noise, tremor, time_jitter) = (
            amount(self.position_noise),
            amount(self.orientation_noise),
            amount(self.tremor),
            amount(self.time_jitter),
        );
        let rate_hz = self.rate_hz.map(|low| {
            let (a, b) = (low.ln(), f64::from(robot_hz).ln());
            (a + (b - a) * rng.random::<f64>())
                .exp()
                .min(f64::from(robot_hz))
        });
        Recording {
            rate_hz,
            position_noise,
            orientation_noise,
            tremor,
            time_jitter,
            varied: false,
        }
    }

    /// A recorder of a controller at `robot_hz`, its noise (and, where the recording is
    /// [`varied`](Self::varied), the recording itself) drawn from `seed`.
    pub fn recorder(&self, robot_hz: u32, seed: u64) -> Recorder {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let recording = if self.varied {
            self.draw(robot_hz, &mut rng)
        } else {
            *self
        };
        let phases = [(); 3].map(|_| [(); 3].map(|_| rng.random::<f64>() * std::f64::consts::TAU));
        let mut recorder = Recorder {
            exact: recording.is_exact(),
            recording,
            robot_hz: f64::from(robot_hz),
            rng,
            phases,
            index: 0,
            due: 0.0,
        };
        recorder.due = recorder.taken_at(0);
        recorder
    }
}

/// Picks and degrades the samples of one demonstration as they are simulated.
pub struct Recorder {
    recording: Recording,
    /// The recording keeps every tick as it is (nothing to draw or add).
    exact: bool,
    robot_hz: f64,
    rng: ChaCha8Rng,
    /// Tremor phases, per axis and component.
    phases: [[f64; 3]; 3],
    /// The next sample's index and the time it is taken at, seconds.
    index: u64,
    due: f64,
}

impl Recorder {
    /// The recorded sample for the controller sample `s` at tick time `s.t`, if the device
    /// takes one then.
    pub fn record(&mut self, s: Sample) -> Option<Sample> {
        if self.exact {
            return Some(s);
        }
        let stamp = match self.recording.rate_hz {
            None => s.t,
            Some(rate) => {
                // A tick is recorded once its time reaches the sample's; half a tick early counts.
                if s.t + 0.5 / self.robot_hz < self.due {
                    return None;
                }
                let stamp = self.index as f64 / rate;
                self.index += 1;
                self.due = self.taken_at(self.index);
                stamp
            }
        };
        Some(Sample {
            t: stamp,
            position: s.position + self.position_error(s.t),
            orientation: self.turned(s.orientation),
        })
    }

    /// When sample `k` is taken: k / rate, off by the jitter.
    fn taken_at(&mut self, k: u64) -> f64 {
        let Some(rate) = self.recording.rate_hz else {
            return 0.0;
        };
        let jitter = self.recording.time_jitter * gaussian(&mut self.rng);
        let limit = 1.0 / (3.0 * rate);
        k as f64 / rate + jitter.clamp(-limit, limit)
    }

    fn position_error(&mut self, t: f64) -> Vec3 {
        let r = self.recording;
        let noise = Vector3::from_fn(|_, _| r.position_noise * gaussian(&mut self.rng));
        if r.tremor == 0.0 {
            return noise.cast::<f32>();
        }
        let tremor = Vector3::from_fn(|axis, _| r.tremor * self.wobble(axis, t));
        (noise + tremor).cast::<f32>()
    }

    /// The tremor wobble on `axis` at `t`, in −1..=1.
    fn wobble(&self, axis: usize, t: f64) -> f64 {
        (0..3)
            .map(|k| {
                let w = std::f64::consts::TAU * TREMOR_HZ * TREMOR_FREQUENCIES[k];
                TREMOR_WEIGHTS[k] * (w * t + self.phases[axis][k]).sin()
            })
            .sum()
    }

    fn turned(&mut self, q: UnitQuaternion<f32>) -> UnitQuaternion<f32> {
        let sigma = self.recording.orientation_noise;
        if sigma == 0.0 {
            return q;
        }
        let v = Vector3::from_fn(|_, _| sigma * gaussian(&mut self.rng));
        UnitQuaternion::from_scaled_axis(v.cast::<f32>()) * q
    }
}

/// A standard normal draw (Box–Muller).
fn gaussian(rng: &mut ChaCha8Rng) -> f64 {
    let u: f64 = 1.0 - rng.random::<f64>();
    let v: f64 = rng.random();
    (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::indexing_slicing)]
    use super::*;

    fn ticks(n: u64, hz: u32) -> impl Iterator<Item = Sample> {
        (0..n).map(move |k| Sample {
            t: k as f64 / f64::from(hz),
            position: Vec3::new(k as f32 * 1e-5, 0.0, 0.0),
            orientation: UnitQuaternion::identity(),
        })
    }

    /// Invariant: the exact recording passes every tick through unchanged.
    #[test]
    fn the_exact_recording_keeps_every_tick() {
        let mut r = Recording::default().recorder(1000, 1);
        let kept: Vec<Sample> = ticks(500, 1000).filter_map(|s| r.record(s)).collect();
        assert_eq!(kept, ticks(500, 1000).collect::<Vec<_>>());
    }

    /// Invariant: at rate R over T seconds the device keeps R·T samples (±1), stamped k / R,
    /// whatever the rate, jittered or not.
    #[test]
    fn a_rate_keeps_one_sample_a_period() {
        for rate in [7.0, 10.0, 20.0, 50.0, 333.0] {
            for jitter in [0.0, 0.004] {
                let recording = Recording {
                    rate_hz: Some(rate),
                    time_jitter: jitter,
                    ..Recording::default()
                };
                let mut r = recording.recorder(1000, 3);
                let kept: Vec<Sample> = ticks(10_000, 1000).filter_map(|s| r.record(s)).collect();
                let expected = (rate * 10.0).ceil() as usize;
                assert!(
                    kept.len().abs_diff(expected) <= 1,
                    "{rate} Hz: {} samples",
                    kept.len()
                );
                for (k, s) in kept.iter().enumerate() {
                    assert_eq!(s.t, k as f64 / rate);
                }
            }
        }
    }

    /// Invariant: position noise has the standard deviation asked for (within 5 % over 20,000
    /// samples), and the same seed gives the same recording.
    #[test]
    fn noise_has_its_deviation_and_its_seed() {
        let recording = Recording {
            position_noise: 0.001,
            ..Recording::default()
        };
        let run = |seed| {
            let mut r = recording.recorder(1000, seed);
            ticks(20_000, 1000)
                .filter_map(|s| r.record(s))
                .collect::<Vec<_>>()
        };
        let a = run(5);
        assert_eq!(a, run(5));
        assert_ne!(a, run(6));
        let y: Vec<f64> = a.iter().map(|s| f64::from(s.position.y)).collect();
        let sd = (y.iter().map(|v| v * v).sum::<f64>() / y.len() as f64).sqrt();
        assert!((sd - 0.001).abs() < 5e-5, "sd {sd}");
    }

    /// Invariant: a varied recording draws, per seed, recordings within its bounds, half
    /// of them (±5 % of 2,000) exact, the same for the same seed.
    #[test]
    fn a_varied_recording_draws_within_its_bounds() {
        let varied = Recording {
            rate_hz: Some(10.0),
            position_noise: 0.002,
            orientation_noise: 0.01,
            tremor: 0.001,
            time_jitter: 0.002,
            varied: true,
        };
        let draws: Vec<Recording> = (0..2000)
            .map(|seed| varied.draw(1000, &mut ChaCha8Rng::seed_from_u64(seed)))
            .collect();
        let exact = draws.iter().filter(|r| r.is_exact()).count();
        assert!((900..=1100).contains(&exact), "{exact} exact");
        for r in draws.iter().filter(|r| !r.is_exact()) {
            assert!(r.validate(1000).is_ok() && !r.varied, "{r:?}");
            assert!((10.0..=1000.0).contains(&r.rate_hz.unwrap()), "{r:?}");
            assert!(r.position_noise <= 0.002 && r.tremor <= 0.001, "{r:?}");
            assert!(
                r.orientation_noise <= 0.01 && r.time_jitter <= 0.002,
                "{r:?}"
            );
        }
        assert_eq!(
            draws[7],
            varied.draw(1000, &mut ChaCha8Rng::seed_from_u64(7))
        );
    }

    #[test]
    fn bad_settings_are_named() {
        let bad = Recording {
            tremor: -1.0,
            ..Recording::default()
        };
        assert_eq!(bad.validate(1000), Err(RecordingError::Negative("tremor")));
        let fast = Recording {
            rate_hz: Some(2000.0),
            ..Recording::default()
        };
        assert_eq!(
            fast.validate(1000),
            Err(RecordingError::Rate { robot: 1000 })
        );
        let jitter = Recording {
            time_jitter: 0.001,
            ..Recording::default()
        };
        assert_eq!(
            jitter.validate(1000),
            Err(RecordingError::JitterWithoutRate)
        );
    }
}
