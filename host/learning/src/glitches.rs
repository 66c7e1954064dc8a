//! Samples a recording should not be believed at: a tracker's glitch (one sample thrown off
//! the path and back) and a jump (the tool somewhere else from one sample to the next, or no
//! samples for a long time: two recordings in one file, a device that lost the tool).
//!
//! A glitch is dropped before the noise is taken out ([`crate::denoise::denoise`]): one sample
//! 10 mm off a 1 kHz recording would otherwise read as a corner taken at three times the
//! nominal speed. A jump is only reported: the rules are still read from the whole recording.

use knack_formats::Sample;
use nalgebra::Vector3;

/// How many times the usual step of its neighbourhood a glitch's steps in and out both are.
/// A real turn, however sharp against the sampling, is taken at the tool's speed: its steps
/// are no longer than the ones around it.
const GLITCH_STEPS: f64 = 3.0;
/// How many deviations of the interpolation between its neighbours a glitch lies off it.
const GLITCH_DEVIATIONS: f64 = 6.0;
/// How many times the recording's median step (or interval) a jump (or a gap) is at least.
const JUMP_STEPS: f64 = 50.0;
/// The shortest jump, metres, and the shortest gap, seconds.
const SHORTEST_JUMP: f64 = 0.01;
const SHORTEST_GAP: f64 = 1.0;

/// A sample dropped as a glitch.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Glitch {
    /// Its index in the recording (0-based).
    pub index: usize,
    pub t: f64,
    /// Its distance from the interpolation between its neighbours, metres.
    pub offset: f64,
}

/// The recording's largest step against its median one.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Jump {
    /// The times of the samples before and after it, seconds.
    pub t: [f64; 2],
    /// Metres travelled in the step.
    pub distance: f64,
}

impl Jump {
    /// A line for the user (times from the first sample).
    pub fn described(&self) -> String {
        if self.distance < SHORTEST_JUMP {
            return format!(
                "the recording has no samples for {:.3} s (from t {:.3} to {:.3} s): a device \
                 that paused, or two recordings in one file? The rules are read from all of it",
                self.t[1] - self.t[0],
                self.t[0],
                self.t[1]
            );
        }
        format!(
            "the recording jumps {:.3} m in {:.3} s (from t {:.3} to {:.3} s): two recordings in \
             one file, or a device that lost the tool? The rules are read from all of it",
            self.distance,
            self.t[1] - self.t[0],
            self.t[0],
            self.t[1]
        )
    }
}

/// The glitches of `samples` (time-ordered), whose position noise is `sigma` per axis: samples
/// whose steps in and out are both [`GLITCH_STEPS`] times the median of the four steps around
/// them, and which lie [`GLITCH_DEVIATIONS`] deviations off the line between their neighbours.
/// The first and last three samples are not judged.
pub fn glitches(samples: &[Sample], sigma: f64) -> Vec<Glitch> {
    let p = |i: usize| -> Vector3<f64> { samples[i].position.cast() };
    let step = |i: usize| (p(i + 1) - p(i)).norm();
    let mut found = Vec::new();
    if samples.len() < 7 {
        return found;
    }
    // The six steps around sample i, from step i − 3 to step i + 2, slid along.
    let mut steps: [f64; 6] = std::array::from_fn(step);
    for i in 3..samples.len() - 3 {
        if i > 3 {
            steps.rotate_left(1);
            steps[5] = step(i + 2);
        }
        let mut around = [steps[0], steps[1], steps[4], steps[5]];
        around.sort_by(f64::total_cmp);
        let usual = 0.5 * (around[1] + around[2]);
        if steps[2].min(steps[3]) <= GLITCH_STEPS * usual {
            continue;
        }
        let (t0, t, t1) = (samples[i - 1].t, samples[i].t, samples[i + 1].t);
        let f = (t - t0) / (t1 - t0);
        let offset = (p(i) - p(i - 1) - (p(i + 1) - p(i - 1)) * f).norm();
        // The interpolation's error has deviation σ·√(1 + (1 − f)² + f²) per axis; its
        // length, 3-D, rarely exceeds a few of those.
        let deviation = sigma * (1.0 + (1.0 - f).powi(2) + f * f).sqrt();
        if offset > GLITCH_DEVIATIONS * deviation {
            found.push(Glitch {
                index: i,
                t,
                offset,
            });
        }
    }
    found
}

/// `samples` without the samples at `dropped` (their indices, increasing).
pub fn without(samples: Vec<Sample>, dropped: &[Glitch]) -> Vec<Sample> {
    let mut next = dropped.iter().map(|g| g.index).peekable();
    samples
        .into_iter()
        .enumerate()
        .filter(|&(i, _)| {
            let gone = next.peek() == Some(&i);
            if gone {
                next.next();
            }
            !gone
        })
        .map(|(_, s)| s)
        .collect()
}

/// The largest step of `samples`, if it is a jump: [`JUMP_STEPS`] times the median step and at
/// least [`SHORTEST_JUMP`] long, or [`JUMP_STEPS`] times the median interval and at least
/// [`SHORTEST_GAP`] long. `median_step` and `median_interval` are the recording's.
pub fn jump(samples: &[Sample], median_step: f64, median_interval: f64) -> Option<Jump> {
    let at = |i: usize| Jump {
        t: [samples[i].t, samples[i + 1].t],
        distance: f64::from((samples[i + 1].position - samples[i].position).norm()),
    };
    let far = |j: &Jump| j.distance > (JUMP_STEPS * median_step).max(SHORTEST_JUMP);
    let late = |j: &Jump| j.t[1] - j.t[0] > (JUMP_STEPS * median_interval).max(SHORTEST_GAP);
    (0..samples.len().saturating_sub(1))
        .map(at)
        .filter(|j| far(j) || late(j))
        .max_by(|a, b| a.distance.total_cmp(&b.distance))
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::indexing_slicing)]
    use super::*;
    use nalgebra::UnitQuaternion;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// A stroke of legs at random headings joined by turns of any angle up to 180°, taken
    /// within one sample or rounded over several, at `step` metres a sample.
    fn stroke(rng: &mut ChaCha8Rng, step: f64) -> Vec<Sample> {
        let mut p = Vector3::new(0.2, 0.1, 0.05);
        let mut heading: f64 = rng.random::<f64>() * std::f64::consts::TAU;
        let mut out = Vec::new();
        for _ in 0..6 {
            let turn = rng.random_range(-1.0..=1.0) * std::f64::consts::PI;
            let rounded = rng.random_range(1..6);
            for k in 0..rng.random_range(10..40) {
                let f = (f64::from(k) / f64::from(rounded)).min(1.0);
                let h = heading + turn * f;
                // The tool slows into a turn and speeds up out of it, as the controller does.
                let speed = step * (0.3 + 0.7 * f64::from(k.min(8)) / 8.0);
                p += Vector3::new(h.cos(), h.sin(), 0.0) * speed;
                out.push(Sample {
                    t: out.len() as f64 * 0.05,
                    position: p.cast(),
                    orientation: UnitQuaternion::identity(),
                });
            }
            heading += turn;
        }
        out
    }

    /// Invariant: a recording without glitches has none found, whatever its turns (any angle
    /// up to 180°, at the sample or rounded) and its step; one sample thrown 5 to 20 steps off
    /// it, anywhere but its ends, is the one found.
    #[test]
    fn a_thrown_sample_is_found_and_turns_are_not() {
        let mut rng = ChaCha8Rng::seed_from_u64(17);
        for _ in 0..300 {
            let step = 10f64.powf(rng.random_range(-4.0..-1.5));
            let clean = stroke(&mut rng, step);
            assert_eq!(glitches(&clean, 2e-5), vec![], "step {step}");
            let mut thrown = clean.clone();
            let i = rng.random_range(3..clean.len() - 3);
            let away = Vector3::from_fn(|_, _| rng.random_range(-1.0..1.0)).normalize();
            let offset = step * rng.random_range(5.0..20.0);
            thrown[i].position += (away * offset).cast();
            let found = glitches(&thrown, 2e-5);
            assert_eq!(found.iter().map(|g| g.index).collect::<Vec<_>>(), vec![i]);
            let kept = without(thrown, &found);
            assert_eq!(kept.len(), clean.len() - 1);
            assert!(kept.iter().all(|s| s.t != clean[i].t));
        }
    }

    /// Invariant: a recording played twice (the second pass 0.3 m away) reports the step
    /// between the passes as its jump, and one with 10 s without samples reports that gap; a
    /// smooth one reports none.
    #[test]
    fn a_second_pass_in_the_file_is_a_jump_and_a_pause_a_gap() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let once = stroke(&mut rng, 0.002);
        assert_eq!(jump(&once, 0.002, 0.05), None);
        let end = once.last().unwrap().t;
        let twice: Vec<Sample> = once
            .iter()
            .copied()
            .chain(once.iter().map(|s| Sample {
                t: s.t + end + 0.05,
                position: s.position + Vector3::new(0.3, 0.0, 0.0),
                ..*s
            }))
            .collect();
        let j = jump(&twice, 0.002, 0.05).unwrap();
        assert_eq!(j.t, [end, end + 0.05]);
        assert!(
            j.described().contains("two recordings in one file"),
            "{}",
            j.described()
        );
        let half = once.len() / 2;
        let paused: Vec<Sample> = once
            .iter()
            .enumerate()
            .map(|(i, s)| Sample {
                t: s.t + if i < half { 0.0 } else { 10.0 },
                ..*s
            })
            .collect();
        let gap = jump(&paused, 0.002, 0.05).unwrap();
        assert_eq!(gap.t, [once[half - 1].t, once[half].t + 10.0]);
        assert!(
            gap.described().contains("no samples for 10.050 s"),
            "{}",
            gap.described()
        );
    }
}
