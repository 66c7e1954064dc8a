//! The robots a data set's demonstrations run on: the one given, or (`--vary-robot`) each
//! demonstration its own, drawn so that a model trained on them meets every robot a user may
//! bring (MODELS.md "Between robots").
//!
//! A varied robot is drawn by what the features cannot divide out (docs/design.md
//! "Features"), each uniform or log-uniform over a range around the shipped presets, and the
//! gains and body that give it are worked out from those:
//!
//! | drawn | range | default robot | paint-line preset |
//! | --- | --- | --- | --- |
//! | lookahead | 10 to 100 mm, log-uniform | 20 mm | 50 mm |
//! | nominal speed | 0.03 to 0.6 m/s, log-uniform | 0.04 | 0.5 |
//! | linear damping ratio | 0.5 to 1.0 | 0.71 | 0.71 |
//! | angular natural frequency × time scale | 0.05 to 0.5, log-uniform | 0.22 | 0.10 |
//! | angular damping ratio | 0.3 to 1.0 | 0.45 | 0.61 |
//! | mass | 1 to 20 kg, log-uniform | 5 | 8 |
//! | tilt inertia | 0.05 to 2 kg·m², log-uniform; about the spray axis 0.5 to 1 times it | 2 | 0.4 |
//! | the body's share of each damping (the rest is the D gain) | 0.2 to 1 | 1 | 0.25, 0.67 |
//!
//! The rate and arrival tolerance are the given robot's, and so is the stall timeout, but at
//! least two periods of the drawn body's linear natural frequency: a slow body overshoots a
//! stroke's end by more than the arrival tolerance and comes back over about a period without
//! progress along the path, which a shorter timeout calls a stall (a 14 kg body on 24 N/m,
//! period 4.8 s, did against the default 2 s). A draw the core refuses (RK4 would leave its
//! accurate region at that rate) is drawn again.

use knack_core::{ControlParams, RigidBody};
use rand::Rng;

/// Draws tried for one demonstration before the rate is called too low for the range.
const TRIES: usize = 64;

/// The robot of each demonstration: `base` itself, or one drawn around it.
#[derive(Clone, Copy, Debug)]
pub struct Robots {
    pub base: ControlParams,
    pub varied: bool,
}

impl Robots {
    /// The next demonstration's robot; `rng` is drawn from only when the robots vary.
    pub fn next(&self, rng: &mut impl Rng) -> Result<ControlParams, String> {
        if !self.varied {
            return Ok(self.base);
        }
        (0..TRIES)
            .map(|_| draw(&self.base, rng))
            .find(|robot| robot.validate().is_ok())
            .ok_or_else(|| {
                format!(
                    "no robot of the varied range runs at {} Hz: {TRIES} draws refused by the core; give a robot with a higher rate",
                    self.base.rate_hz
                )
            })
    }
}

/// Lookahead drawn, metres.
const LOOKAHEAD: (f32, f32) = (0.01, 0.1);
/// Linear damping ratio drawn.
const DAMPING_RATIO: (f32, f32) = (0.5, 1.0);
/// Angular natural frequency times the time scale, drawn.
const TILT_RATE: (f32, f32) = (0.05, 0.5);
/// Angular damping ratio drawn.
const TILT_DAMPING_RATIO: (f32, f32) = (0.3, 1.0);

/// The range of each robot column (`Pace::robot_columns`) that the draws cover: what a model
/// trained on varied robots has seen.
pub fn column_ranges() -> [(f64, f64); 4] {
    let ten = 10.0 * f64::from(crate::features::SAMPLE_SPACING);
    let wide = |(lo, hi): (f32, f32), k: f64| (f64::from(lo) * k, f64::from(hi) * k);
    [
        wide(LOOKAHEAD, 1.0 / ten),
        wide(DAMPING_RATIO, 1.0),
        wide(TILT_RATE, 10.0),
        wide(TILT_DAMPING_RATIO, 1.0),
    ]
}

fn log_uniform(rng: &mut impl Rng, lo: f32, hi: f32) -> f32 {
    (lo.ln() + rng.random::<f32>() * (hi / lo).ln()).exp()
}

/// One robot around `base` (its rate and its limits), as the module's table says.
fn draw(base: &ControlParams, rng: &mut impl Rng) -> ControlParams {
    let lookahead = log_uniform(rng, LOOKAHEAD.0, LOOKAHEAD.1);
    let speed = log_uniform(rng, 0.03, 0.6);
    let zeta = rng.random_range(DAMPING_RATIO.0..DAMPING_RATIO.1);
    let tilt_rate = log_uniform(rng, TILT_RATE.0, TILT_RATE.1);
    let tilt_zeta = rng.random_range(TILT_DAMPING_RATIO.0..TILT_DAMPING_RATIO.1);
    let mass = log_uniform(rng, 1.0, 20.0);
    let inertia = log_uniform(rng, 0.05, 2.0);
    let spin_inertia = inertia * rng.random_range(0.5..1.0);
    let [share, tilt_share] = [rng.random_range(0.2..1.0), rng.random_range(0.2..1.0)];
    // Nominal speed = kp L / c = L ω / (2 ζ) with ω = √(kp / m) and c = 2 ζ ω m.
    let omega = 2.0 * zeta * speed / lookahead;
    let damping = 2.0 * zeta * omega * mass;
    // The time scale is the time one 4 mm sample takes at the nominal speed.
    let tilt_omega = tilt_rate * speed / crate::features::SAMPLE_SPACING;
    let tilt_damping = 2.0 * tilt_zeta * tilt_omega * inertia;
    let period = core::f32::consts::TAU / omega;
    ControlParams {
        lookahead,
        stall_timeout: base.stall_timeout.max(2.0 * period),
        kp_linear: mass * omega * omega,
        kd_linear: damping * (1.0 - share),
        kp_angular: inertia * tilt_omega * tilt_omega,
        kd_angular: tilt_damping * (1.0 - tilt_share),
        body: RigidBody {
            mass,
            inertia: [inertia, inertia, spin_inertia],
            linear_damping: damping * share,
            angular_damping: tilt_damping * tilt_share,
        },
        ..*base
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::features::{Pace, Response, SAMPLE_SPACING};
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    /// Invariant: a drawn robot is valid, and has the nominal speed, lookahead and damping
    /// ratios it was drawn for, within the table's ranges; one robot is drawn per call, from
    /// the stream only when the robots vary.
    #[test]
    fn drawn_robots_are_valid_and_in_their_ranges() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let varied = Robots {
            base: ControlParams::default(),
            varied: true,
        };
        for _ in 0..2_000 {
            let robot = varied.next(&mut rng).unwrap();
            assert!(robot.validate().is_ok());
            let pace = Pace::of(&robot);
            let Response {
                damping_ratio,
                tilt_frequency,
                tilt_damping_ratio,
            } = pace.response;
            assert!((0.03..=0.6).contains(&pace.nominal_speed), "{robot:?}");
            assert!((0.01..=0.1).contains(&robot.lookahead), "{robot:?}");
            assert!((0.499..=1.001).contains(&damping_ratio), "{robot:?}");
            assert!((0.299..=1.001).contains(&tilt_damping_ratio), "{robot:?}");
            let rate = tilt_frequency * SAMPLE_SPACING / pace.nominal_speed;
            assert!((0.0499..=0.5001).contains(&rate), "{robot:?}");
            for (c, (lo, hi)) in pace.robot_columns().iter().zip(column_ranges()) {
                assert!(
                    lo * 0.999 <= *c && *c <= hi * 1.001,
                    "{c} of {lo}..{hi}: {robot:?}"
                );
            }
        }
        let one = Robots {
            varied: false,
            ..varied
        };
        let before = rng.clone();
        assert_eq!(one.next(&mut rng), Ok(ControlParams::default()));
        assert_eq!(rng, before, "one robot draws nothing");
    }
}
