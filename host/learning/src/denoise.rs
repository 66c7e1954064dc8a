//! Measurement noise taken out of a recorded demonstration before it is resampled.
//!
//! A teaching device's samples carry noise at every sample; the features place a sample every
//! 4 mm of *recorded* path, so on a noisy recording they would measure the noise (σ 1 mm at
//! 20 Hz is half a sample's travel). [`denoise`] estimates the noise of the positions and of
//! the orientations from the recording itself and, where it is above a floor, replaces each
//! sample by a local straight-line fit over a window in time whose width follows from the
//! noise, the sample interval and the robot's pace. A recording below the floors (every
//! simulated tick, an encoder's reading) comes back as it is, bit for bit, so clean
//! demonstrations give the features they always gave.
//!
//! Dataset generation and inference both call it through [`crate::features::prepare`]: the
//! trainer sees demonstrations denoised exactly as `knack infer` denoises the user's.

use crate::features::Pace;
use crate::glitches::{glitches, jump, without, Glitch, Jump};
use knack_formats::Sample;
use nalgebra::{Quaternion, UnitQuaternion, Vector3};

/// Position noise (standard deviation per axis, metres) below which a recording is kept as it
/// is: 20 µm moves a 4 mm sample's time by about 0.5 %.
pub const POSITION_FLOOR: f64 = 2e-5;
/// Orientation noise (radians) below which orientations are kept as they are.
pub const ORIENTATION_FLOOR: f64 = 1e-3;
/// The speed noise a denoised sample's fitted slope may keep, as a fraction of the nominal
/// speed.
const SPEED_NOISE: f64 = 0.015;
/// The angle noise a denoised orientation may keep, radians.
const ANGLE_NOISE: f64 = 0.002;
/// The widest window half-width, in the robot's time scales ([`Pace::time_scale`]): 16 mm of
/// travel either side at the nominal speed, about half a corner.
const WIDEST: f64 = 4.0;
/// Samples between two recomputations of the window's running sums (their rounding stays
/// that of 512 additions).
const REBASE: usize = 512;

/// What [`denoise`] found and did.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Noise {
    /// Estimated position noise per axis, metres.
    pub position: f64,
    /// Estimated orientation noise, radians.
    pub orientation: f64,
    /// Half-width of the position window, seconds; 0 where the positions were kept.
    pub position_window: f64,
    /// Half-width of the orientation window, seconds; 0 where they were kept.
    pub orientation_window: f64,
    /// Samples dropped as glitches ([`crate::glitches`]), and the first of them.
    pub glitches: usize,
    pub first_glitch: Option<Glitch>,
    /// The recording's largest jump, if it has one.
    pub jump: Option<Jump>,
}

impl Noise {
    /// What was found and done, a line each for the user; none for a recording kept as it is.
    pub fn warnings(&self) -> Vec<String> {
        let glitch = self.first_glitch.map(|g| {
            format!(
                "{} sample{} thrown off the path and back dropped as a tracking glitch (the \
                 first: sample {} at t {:.3} s, {:.1} mm off its neighbours)",
                self.glitches,
                if self.glitches == 1 { "" } else { "s" },
                g.index + 1,
                g.t,
                g.offset * 1e3
            )
        });
        glitch
            .into_iter()
            .chain(self.jump.map(|j| j.described()))
            .chain(self.described())
            .collect()
    }

    /// What was taken out, in a line for the user; `None` for a recording kept as it is.
    pub fn described(&self) -> Option<String> {
        let mut parts = Vec::new();
        if self.position_window > 0.0 {
            parts.push(format!(
                "position noise of about {:.2} mm (σ per axis), fitted over ±{:.3} s",
                self.position * 1e3,
                self.position_window
            ));
        }
        if self.orientation_window > 0.0 {
            parts.push(format!(
                "orientation noise of about {:.4} rad, fitted over ±{:.3} s",
                self.orientation, self.orientation_window
            ));
        }
        (!parts.is_empty()).then(|| {
            format!(
                "the demonstration carries {}: taken out before its features (docs/design.md#features)",
                parts.join(" and ")
            )
        })
    }
}

/// `samples` (time-ordered) with their glitches dropped and their noise taken out, and what
/// was found. Samples whose noise is below [`POSITION_FLOOR`] / [`ORIENTATION_FLOOR`] keep
/// that part unchanged.
pub fn denoise(samples: Vec<Sample>, pace: Pace) -> (Vec<Sample>, Noise) {
    let Some(interval) = median_interval(&samples) else {
        return (samples, Noise::default());
    };
    let mut noise = estimate(&samples);
    let dropped = glitches(&samples, noise.position.max(POSITION_FLOOR));
    noise.glitches = dropped.len();
    noise.first_glitch = dropped.first().copied();
    let samples = if dropped.is_empty() {
        samples
    } else {
        without(samples, &dropped)
    };
    noise.jump = jump(&samples, median_step(&samples), interval);
    smoothed(samples, noise, interval, pace)
}

/// The position and orientation noise of `samples`.
fn estimate(samples: &[Sample]) -> Noise {
    Noise {
        position: deviation(samples, |s, first| {
            (s.position.cast::<f64>() - first.position.cast::<f64>()).into()
        }),
        // A small rotation vector moves a unit quaternion by half its length.
        orientation: 2.0 * deviation(samples, aligned_to),
        ..Noise::default()
    }
}

/// `samples` with the noise found in them taken out where it is above the floors.
fn smoothed(
    samples: Vec<Sample>,
    mut noise: Noise,
    interval: f64,
    pace: Pace,
) -> (Vec<Sample>, Noise) {
    // Single precision rounds a position by up to half an ulp: noise below that is not the
    // device's.
    let noisy = [
        noise.position > POSITION_FLOOR.max(f64::from(f32::EPSILON) * samples_reach(&samples)),
        noise.orientation > ORIENTATION_FLOOR,
    ];
    if noisy == [false; 2] {
        return (samples, noise);
    }
    let times: Vec<f64> = samples.iter().map(|s| s.t).collect();
    let widest = WIDEST * pace.time_scale();
    let mut out = samples;
    if noisy[0] {
        let origin = out[0].position.cast::<f64>();
        let positions: Vec<[f64; 3]> = out
            .iter()
            .map(|s| (s.position.cast::<f64>() - origin).into())
            .collect();
        noise.position_window = position_window(noise.position, interval, pace)
            .min(widest)
            .max(interval);
        let smooth = smooth(&times, &positions, noise.position_window);
        for (s, p) in out.iter_mut().zip(smooth) {
            s.position = (origin + Vector3::from(p)).cast::<f32>();
        }
    }
    if noisy[1] {
        let n = (noise.orientation / ANGLE_NOISE).powi(2);
        noise.orientation_window = (n * interval / 2.0).min(widest).max(interval);
        let smooth = smooth(&times, &aligned(&out), noise.orientation_window);
        for (s, q) in out.iter_mut().zip(smooth) {
            let q = Quaternion::new(q[3], q[0], q[1], q[2]).cast::<f32>();
            if q.norm() > 0.0 {
                s.orientation = UnitQuaternion::from_quaternion(q);
            }
        }
    }
    (out, noise)
}

/// The window half-width (seconds) at which a straight-line fit over samples `interval` apart
/// with noise `sigma` leaves a speed noise of [`SPEED_NOISE`] of the nominal speed: the fit's
/// slope over half-width h from 2h / interval samples has deviation σ·√(1.5·interval)·h^(−3/2).
fn position_window(sigma: f64, interval: f64, pace: Pace) -> f64 {
    let v = SPEED_NOISE * f64::from(pace.nominal_speed);
    (sigma * (1.5 * interval).sqrt() / v).powf(2.0 / 3.0)
}

/// The largest coordinate's magnitude, metres.
fn samples_reach(samples: &[Sample]) -> f64 {
    samples
        .iter()
        .map(|s| f64::from(s.position.abs().max()))
        .fold(0.0, f64::max)
}

/// The median time between consecutive samples (of at most [`ESTIMATED`] steps spread evenly
/// over the recording); `None` with fewer than 8 samples or times that do not increase.
fn median_interval(samples: &[Sample]) -> Option<f64> {
    if samples.len() < 8 {
        return None;
    }
    let median = median_of_steps(samples, |a, b| b.t - a.t);
    (median.is_finite() && median > 0.0).then_some(median)
}

/// The median distance between consecutive samples, metres.
fn median_step(samples: &[Sample]) -> f64 {
    median_of_steps(samples, |a, b| f64::from((b.position - a.position).norm()))
}

/// The median of `step(sample, next)` over at most [`ESTIMATED`] steps spread evenly over the
/// recording; 0 with fewer than two samples.
fn median_of_steps(samples: &[Sample], step: impl Fn(&Sample, &Sample) -> f64) -> f64 {
    let mut steps: Vec<f64> = spread(samples.len().saturating_sub(1))
        .map(|i| step(&samples[i], &samples[i + 1]))
        .collect();
    if steps.is_empty() {
        return 0.0;
    }
    quantile(&mut steps, 0.5)
}

/// Windows (or steps) a noise estimate reads at most: enough for its quartile to within about
/// 2 %, and the same work for a recording of any length.
const ESTIMATED: usize = 4096;

/// The start of each of at most [`ESTIMATED`] of `n` windows, spread evenly.
fn spread(n: usize) -> impl Iterator<Item = usize> {
    let k = n.min(ESTIMATED);
    (0..k).map(move |j| j * n / k)
}

/// `s`'s quaternion as [x, y, z, w].
fn xyzw(s: &Sample) -> [f64; 4] {
    let q = s.orientation.into_inner().cast::<f64>();
    [q.i, q.j, q.k, q.w]
}

/// `v` or `-v`, whichever is nearer `reference` (the same rotation).
fn nearer(v: [f64; 4], reference: &[f64; 4]) -> [f64; 4] {
    if (0..4).map(|k| reference[k] * v[k]).sum::<f64>() < 0.0 {
        v.map(|x| -x)
    } else {
        v
    }
}

/// `s`'s quaternion as [x, y, z, w], its sign chosen nearest `first`'s.
fn aligned_to(s: &Sample, first: &Sample) -> [f64; 4] {
    nearer(xyzw(s), &xyzw(first))
}

/// Each orientation's quaternion as [x, y, z, w], its sign chosen nearest the previous one's.
fn aligned(samples: &[Sample]) -> Vec<[f64; 4]> {
    let mut previous: Option<[f64; 4]> = None;
    samples
        .iter()
        .map(|s| {
            let v = previous.map_or(xyzw(s), |p| nearer(xyzw(s), &p));
            previous = Some(v);
            v
        })
        .collect()
}

/// Samples a noise residual is predicted from: a cubic through the four before a sample.
const PREDICTORS: usize = 4;

/// A robust estimate of the noise of a value of the samples (`value(sample, the window's
/// first)`), from at most [`ESTIMATED`] windows spread over the recording: each value against
/// the cubic through the [`PREDICTORS`] before it (extrapolated to its time), the residual's
/// length over its own deviation (√(1 + Σ lᵢ²) with the Lagrange weights lᵢ; √70 for even
/// steps), and the lower quartile of those lengths, as the deviation of a 3-D Gaussian per
/// component (a quarter of its lengths are under 1.101 σ). A smooth motion leaves a residual
/// of the order of (v·Δt)⁴ / r³ on a curve of radius r: at 20 Hz and 0.5 m/s on a 0.2 m arc,
/// 6 µm, under the floor. A bend taken in a few samples leaves more, and the lower quartile
/// lets bends take up to three quarters of the samples.
fn deviation<const K: usize>(
    samples: &[Sample],
    value: impl Fn(&Sample, &Sample) -> [f64; K],
) -> f64 {
    let windows = samples.len().saturating_sub(PREDICTORS);
    let mut residuals: Vec<f64> = spread(windows)
        .filter_map(|i| {
            let w = &samples[i..=i + PREDICTORS];
            let t: [f64; PREDICTORS + 1] = std::array::from_fn(|j| w[j].t);
            let l = extrapolation(&t)?;
            let v: [[f64; K]; PREDICTORS + 1] = std::array::from_fn(|j| value(&w[j], &w[0]));
            let spread = (1.0 + l.iter().map(|w| w * w).sum::<f64>()).sqrt();
            let squared: f64 = (0..K)
                .map(|k| {
                    let predicted: f64 = (0..PREDICTORS).map(|j| l[j] * v[j][k]).sum();
                    (v[PREDICTORS][k] - predicted).powi(2)
                })
                .sum();
            Some(squared.sqrt() / spread)
        })
        .collect();
    if residuals.is_empty() {
        return 0.0;
    }
    quantile(&mut residuals, 0.25) / CHI3_QUARTILE
}

/// The lower quartile of the length of a 3-D standard Gaussian vector.
const CHI3_QUARTILE: f64 = 1.1011;

/// The Lagrange weights that extrapolate the polynomial through the first [`PREDICTORS`]
/// times to the last; `None` where the times do not increase or the weights would amplify
/// noise by more than 20 (time stamps bunched by jitter; even steps amplify it by 8.4).
fn extrapolation(t: &[f64]) -> Option<[f64; PREDICTORS]> {
    if !t.windows(2).all(|w| w[0] < w[1]) {
        return None;
    }
    let at = t[PREDICTORS];
    let l: [f64; PREDICTORS] = std::array::from_fn(|j| {
        (0..PREDICTORS)
            .filter(|&m| m != j)
            .map(|m| (at - t[m]) / (t[j] - t[m]))
            .product()
    });
    (l.iter().map(|w| w * w).sum::<f64>() <= 400.0).then_some(l)
}

/// The value a fraction `q` up the sorted `v` (not empty).
fn quantile(v: &mut [f64], q: f64) -> f64 {
    let at = ((v.len() as f64 * q) as usize).min(v.len() - 1);
    let (_, m, _) = v.select_nth_unstable_by(at, f64::total_cmp);
    *m
}

/// Each value replaced by the value at its time of the least-squares line through the values
/// within `half` seconds of it (the window clipped at the ends), in one pass: running sums
/// over the window, recomputed from scratch every [`REBASE`] samples about a nearby time.
fn smooth<const K: usize>(times: &[f64], values: &[[f64; K]], half: f64) -> Vec<[f64; K]> {
    let n = times.len();
    let (mut lo, mut hi) = (0, 0);
    let mut sums = Sums::<K>::default();
    let mut out = Vec::with_capacity(n);
    for i in 0..n {
        let t = times[i];
        if i % REBASE == 0 {
            sums = Sums::default();
            sums.origin = t;
            (lo, hi) = (i, i);
            while lo > 0 && t - times[lo - 1] <= half {
                lo -= 1;
            }
            for j in lo..hi {
                sums.add(times[j], &values[j], 1.0);
            }
        }
        while hi < n && times[hi] - t <= half {
            sums.add(times[hi], &values[hi], 1.0);
            hi += 1;
        }
        while t - times[lo] > half {
            sums.add(times[lo], &values[lo], -1.0);
            lo += 1;
        }
        out.push(sums.line_at(t, &values[i]));
    }
    out
}

/// Running sums of a window of (time, value) pairs, times taken from `origin`.
#[derive(Clone, Copy, Debug)]
struct Sums<const K: usize> {
    origin: f64,
    n: f64,
    t: f64,
    tt: f64,
    v: [f64; K],
    tv: [f64; K],
}

impl<const K: usize> Default for Sums<K> {
    fn default() -> Self {
        Self {
            origin: 0.0,
            n: 0.0,
            t: 0.0,
            tt: 0.0,
            v: [0.0; K],
            tv: [0.0; K],
        }
    }
}

impl<const K: usize> Sums<K> {
    fn add(&mut self, t: f64, v: &[f64; K], sign: f64) {
        let u = t - self.origin;
        self.n += sign;
        self.t += sign * u;
        self.tt += sign * u * u;
        for ((sv, stv), x) in self.v.iter_mut().zip(&mut self.tv).zip(v) {
            *sv += sign * x;
            *stv += sign * u * x;
        }
    }

    /// The fitted line's value at `t`; `fallback` where the window holds one time only.
    fn line_at(&self, t: f64, fallback: &[f64; K]) -> [f64; K] {
        let d = t - self.origin;
        // Moments about t itself.
        let su = self.t - self.n * d;
        let suu = self.tt - 2.0 * d * self.t + self.n * d * d;
        let det = self.n * suu - su * su;
        if !(self.n >= 1.0 && det > 1e-12 * suu.max(f64::MIN_POSITIVE) * self.n) {
            return if self.n >= 1.0 {
                self.v.map(|x| x / self.n)
            } else {
                *fallback
            };
        }
        std::array::from_fn(|k| {
            let suv = self.tv[k] - d * self.v[k];
            (suu * self.v[k] - su * suv) / det
        })
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::indexing_slicing)]
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn pace() -> Pace {
        Pace::of(&knack_core::ControlParams::default())
    }

    /// A random smooth stroke: legs at random headings joined by rounded turns of any angle
    /// up to 180°, at a speed that changes, recorded at `hz`.
    fn stroke(rng: &mut ChaCha8Rng, hz: f64) -> Vec<Sample> {
        stroke_and_bends(rng, hz).0
    }

    /// [`stroke`], and the time spans of its bends (a leg's first fifth, where it turns and
    /// changes speed).
    fn stroke_and_bends(rng: &mut ChaCha8Rng, hz: f64) -> (Vec<Sample>, Vec<[f64; 2]>) {
        let mut heading: f64 = rng.random::<f64>() * std::f64::consts::TAU;
        let (mut p, mut t) = (Vector3::<f64>::new(0.3, -0.2, 0.1), 0.0);
        let (mut out, mut bends) = (Vec::new(), Vec::new());
        let dt = 1.0 / hz;
        for _leg in 0..4 {
            let speed = 0.04 * rng.random_range(0.3..2.0);
            let (length, turn) = (
                rng.random_range(0.1..0.4),
                rng.random_range(-1.0..1.0) * std::f64::consts::PI,
            );
            let steps = (length / speed / dt) as usize;
            bends.push([t - dt, t + steps as f64 * dt / 5.0]);
            for k in 0..steps {
                // The heading turns over the leg's first fifth: a rounded corner.
                let f = (k as f64 / (steps as f64 / 5.0)).min(1.0);
                let h = heading + turn * f;
                p += Vector3::new(h.cos(), h.sin(), 0.0) * speed * dt;
                out.push(Sample {
                    t,
                    position: p.cast::<f32>(),
                    orientation: UnitQuaternion::from_euler_angles(0.1, 0.0, h as f32),
                });
                t += dt;
            }
            heading += turn;
        }
        (out, bends)
    }

    fn gaussian(rng: &mut ChaCha8Rng) -> f64 {
        let (u, v): (f64, f64) = (1.0 - rng.random::<f64>(), rng.random());
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    }

    fn noisy(samples: &[Sample], sigma: f64, rng: &mut ChaCha8Rng) -> Vec<Sample> {
        samples
            .iter()
            .map(|s| Sample {
                position: s.position + Vector3::from_fn(|_, _| (sigma * gaussian(rng)) as f32),
                ..*s
            })
            .collect()
    }

    /// Invariant: a clean recording at any device rate, any turn up to 180° and any speed is
    /// returned bit for bit (its estimated noise is under the floors).
    #[test]
    fn a_clean_recording_is_kept_bit_for_bit() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        for case in 0..40 {
            let hz = [10.0, 20.0, 50.0, 250.0, 1000.0][case % 5];
            let clean = stroke(&mut rng, hz);
            let (out, noise) = denoise(clean.clone(), pace());
            assert_eq!(out, clean, "case {case} at {hz} Hz: {noise:?}");
        }
    }

    /// Invariant: a clean arc is kept bit for bit, for the default robot and a paint-line
    /// one (0.5 m/s), at any rate from 10 Hz to 1 kHz and any speed from 0.3 to 2 times the
    /// nominal, on any radius from 20 mm to 0.5 m that the rate resolves (at most 0.1 rad a
    /// sample), anywhere within ±1,000 m of the origin (single precision's rounding is not
    /// noise).
    #[test]
    fn clean_arcs_fast_robots_and_far_parts_are_kept() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let fast = Pace {
            nominal_speed: 0.5,
            lookahead: 0.05,
            ..pace()
        };
        let mut tried = 0;
        while tried < 60 {
            let pace = [pace(), fast][tried % 2];
            let hz: f64 = [10.0, 20.0, 50.0, 250.0, 1000.0][rng.random_range(0..5)];
            let v = f64::from(pace.nominal_speed) * rng.random_range(0.3..2.0);
            let r: f64 = rng.random_range(0.02..0.5);
            if v / hz / r > 0.1 {
                continue;
            }
            tried += 1;
            let far = rng.random_range(0.0..1000.0);
            let centre = Vector3::from_fn(|_, _| rng.random_range(-far..far));
            let samples: Vec<Sample> = (0..(3.0 * hz) as usize)
                .map(|k| {
                    let t = k as f64 / hz;
                    let a = v * t / r;
                    Sample {
                        t,
                        position: (centre + Vector3::new(r * a.cos(), r * a.sin(), 0.0))
                            .cast::<f32>(),
                        orientation: UnitQuaternion::from_euler_angles(0.2, 0.0, a as f32),
                    }
                })
                .collect();
            let (out, noise) = denoise(samples.clone(), pace);
            assert_eq!(
                out, samples,
                "{hz} Hz, {v} m/s, r {r} at {far} m: {noise:?}"
            );
        }
    }

    /// Invariant: the estimate finds the noise added (Gaussian noise of deviation σ, from 0.1 to
    /// 2 mm, any rate from 10 Hz to 1 kHz) within 25 %; away from the bends (farther than the
    /// window from one; a window fit cuts a bend, which is why corners keep their own
    /// features) the denoised positions are nearer the clean ones than the noisy ones were,
    /// by at least a third in RMS.
    #[test]
    fn noise_is_found_and_reduced() {
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        for case in 0..40 {
            let hz = [10.0, 20.0, 50.0, 250.0, 1000.0][case % 5];
            let sigma = rng.random_range(1e-4..2e-3);
            let (clean, bends) = stroke_and_bends(&mut rng, hz);
            let dirty = noisy(&clean, sigma, &mut rng);
            let (out, noise) = denoise(dirty.clone(), pace());
            assert!(
                (noise.position / sigma - 1.0).abs() < 0.25,
                "case {case}: σ {sigma} found {}",
                noise.position
            );
            let h = noise.position_window;
            let away = |s: &Sample| bends.iter().all(|[a, b]| s.t < a - h || s.t > b + h);
            let rms = |a: &[Sample]| {
                let e: Vec<f64> = a
                    .iter()
                    .zip(&clean)
                    .filter(|(_, c)| away(c))
                    .map(|(x, c)| f64::from((x.position - c.position).norm_squared()))
                    .collect();
                assert!(e.len() > 5, "case {case}: {} samples away", e.len());
                (e.iter().sum::<f64>() / e.len() as f64).sqrt()
            };
            assert!(
                rms(&out) < rms(&dirty) * 2.0 / 3.0,
                "case {case} σ {sigma} at {hz} Hz: {} from {}",
                rms(&out),
                rms(&dirty)
            );
        }
    }

    /// Invariant: a window fit reproduces a straight line at constant speed exactly (to
    /// rounding), whatever the window and however irregular the times.
    #[test]
    fn a_line_is_its_own_fit() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut t = 100.0;
        let times: Vec<f64> = (0..3000)
            .map(|_| {
                t += rng.random_range(0.001..0.05);
                t
            })
            .collect();
        let values: Vec<[f64; 2]> = times.iter().map(|t| [0.5 - 0.03 * t, 2.0]).collect();
        for half in [0.0, 0.01, 0.3, 5.0] {
            for (a, b) in smooth(&times, &values, half).iter().zip(&values) {
                assert!(
                    (a[0] - b[0]).abs() < 1e-9 && (a[1] - b[1]).abs() < 1e-12,
                    "{half}"
                );
            }
        }
    }

    /// Invariant: orientation noise (σ 0.01 rad per rotation-vector component) is found within
    /// 25 %, and away from the bends the denoised orientations are nearer the clean ones by
    /// at least 30 % on average.
    #[test]
    fn orientation_noise_is_found_and_reduced() {
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        for case in 0..10 {
            let hz = [20.0, 1000.0][case % 2];
            let (clean, bends) = stroke_and_bends(&mut rng, hz);
            let sigma = 0.01;
            let dirty: Vec<Sample> = clean
                .iter()
                .map(|s| Sample {
                    orientation: UnitQuaternion::from_scaled_axis(Vector3::from_fn(|_, _| {
                        (sigma * gaussian(&mut rng)) as f32
                    })) * s.orientation,
                    ..*s
                })
                .collect();
            let (out, noise) = denoise(dirty.clone(), pace());
            assert!(
                (noise.orientation / sigma - 1.0).abs() < 0.25,
                "case {case} at {hz} Hz: {noise:?}"
            );
            let h = noise.orientation_window;
            let away = |s: &Sample| bends.iter().all(|[a, b]| s.t < a - h || s.t > b + h);
            let err = |a: &[Sample]| -> f64 {
                a.iter()
                    .zip(&clean)
                    .filter(|(_, c)| away(c))
                    .map(|(x, c)| f64::from(x.orientation.angle_to(&c.orientation)))
                    .sum::<f64>()
            };
            assert!(err(&out) < err(&dirty) * 0.7, "case {case}: {noise:?}");
        }
    }
}
