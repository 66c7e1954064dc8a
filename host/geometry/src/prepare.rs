//! A path as a user's file gives it, made into one the segmentation and the controller take.
//!
//! Every command that reads a path CSV goes through [`Preparation::prepare`], so what `knack
//! segment` accepts is what `knack simulate` runs. In order:
//!
//! 1. **Units.** Positions are metres unless declared millimetres (scaled by 1e-3). Undeclared
//!    numbers that look like millimetres are refused ([`PrepareError::LooksLikeMillimetres`]):
//!    a bounding box more than [`MILLIMETRE_EXTENT`] (50 m) along an axis, or a coordinate
//!    beyond ±1000 m, which the controller refuses in metres. A path in metres that long could
//!    not be held anyway: at 2 mm spacing the path capacity is 16,384 × 2 mm ≈ 33 m of strokes.
//! 2. **Checks**, as the core's path does them (`knack_core::Path::push`), each refusal naming
//!    the waypoint's index in the input: finite values, every coordinate within ±1000 m, a unit
//!    quaternion within [`UNIT_QUATERNION_TOLERANCE`] (renormalised), stroke ids that never go
//!    down. A waypoint within 1 µm of the one before it in its stroke, which the core refuses,
//!    is dropped instead, with a [`Notice`].
//! 3. **Resampling**, when any waypoint has no class (segmentation will decide): every step of
//!    a stroke longer than [`RESAMPLE_SPACING`] (2 mm, the spacing the segmentation is tuned
//!    for; 1 % slack for rounding) is cut into equal steps of at most 2 mm, positions linear,
//!    orientations by slerp. Every input waypoint is kept; transits between strokes are not
//!    resampled. A path a robot program gives by its corner points (MoveL) then segments like
//!    its dense version.
//! 4. **Capacity.** At most `capacity` waypoints, the controller's path capacity; the error
//!    says when resampling made the path that long, and how long it is.

use crate::workpiece::SPACING;
use knack_core::{
    checked_pose, PoseFault, Proximity, Quat, Vec3, MAX_COORDINATE_M, MIN_SPACING_M,
    UNIT_QUATERNION_TOLERANCE,
};
use knack_formats::PlannedWaypoint;

/// Largest stroke step left as it is when a path is to be segmented, metres.
pub const RESAMPLE_SPACING: f64 = SPACING;
/// Relative slack on [`RESAMPLE_SPACING`] for coordinates rounded to f32 or to a few digits.
const SPACING_SLACK: f64 = 1.01;
/// Bounding-box side beyond which undeclared numbers look like millimetres, metres.
pub const MILLIMETRE_EXTENT: f64 = 50.0;

/// The unit of a path file's positions.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Units {
    #[default]
    Metres,
    Millimetres,
}

impl Units {
    /// Metres per unit.
    pub fn metres(self) -> f64 {
        match self {
            Units::Metres => 1.0,
            Units::Millimetres => 1e-3,
        }
    }
}

/// How a path is prepared.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Preparation {
    /// The declared units; `None`: metres, unless the numbers look like millimetres.
    pub units: Option<Units>,
    /// Most waypoints the path may have (the controller's path capacity).
    pub capacity: usize,
}

/// A prepared path: metres, checked, resampled where it is to be segmented.
#[derive(Clone, Debug, PartialEq)]
pub struct Prepared {
    pub waypoints: Vec<PlannedWaypoint>,
    /// What was repaired or changed, for the user.
    pub notices: Vec<Notice>,
}

/// A repair or change made to the input path.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Notice {
    /// Waypoints within 1 µm of the one before them in their stroke were dropped; `first` is
    /// the input index of the first dropped.
    Duplicates { count: usize, first: usize },
    /// `steps` stroke steps longer than 2 mm were subdivided: `from` waypoints became `to`.
    Resampled {
        steps: usize,
        from: usize,
        to: usize,
    },
}

impl Notice {
    /// The notice in words; `place` names an input index (e.g. by its file and line).
    pub fn describe(&self, place: impl Fn(usize) -> String) -> String {
        match *self {
            Notice::Duplicates { count, first } => format!(
                "dropped {count} duplicate waypoint{} (within 1 µm of the one before in its \
                 stroke), the first at {}",
                if count == 1 { "" } else { "s" },
                place(first)
            ),
            Notice::Resampled { steps, from, to } => format!(
                "resampled {steps} sparse step{}: {to} waypoints from {from} (spacing ≤ {} mm)",
                if steps == 1 { "" } else { "s" },
                RESAMPLE_SPACING * 1e3
            ),
        }
    }
}

/// Why a path was refused. `index` is the waypoint's index in the input.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PrepareError {
    /// Units undeclared, and the path is `extent` across or reaches `reach` from the origin.
    LooksLikeMillimetres {
        extent: f64,
        reach: f64,
    },
    NotFinite {
        index: usize,
    },
    OutOfRange {
        index: usize,
    },
    NotUnitQuaternion {
        index: usize,
        norm: f32,
    },
    StrokeOrder {
        index: usize,
        stroke: u16,
        previous: u16,
    },
    /// More waypoints than the capacity; `resampled_from` is the count before resampling, when
    /// resampling made it this long; `length` is the strokes' length, metres.
    TooLong {
        waypoints: usize,
        capacity: usize,
        resampled_from: Option<usize>,
        length: f64,
    },
}

impl PrepareError {
    /// The input index of the waypoint refused, when one is.
    pub fn index(&self) -> Option<usize> {
        match *self {
            PrepareError::NotFinite { index }
            | PrepareError::OutOfRange { index }
            | PrepareError::NotUnitQuaternion { index, .. }
            | PrepareError::StrokeOrder { index, .. } => Some(index),
            PrepareError::LooksLikeMillimetres { .. } | PrepareError::TooLong { .. } => None,
        }
    }
}

impl std::fmt::Display for PrepareError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match *self {
            PrepareError::LooksLikeMillimetres { extent, reach } => {
                f.write_str("the numbers look like millimetres: ")?;
                match extent > MILLIMETRE_EXTENT {
                    true => write!(
                        f,
                        "the path spans {extent:.0} along an axis, and a path in metres spans \
                         at most {MILLIMETRE_EXTENT} m"
                    ),
                    false => write!(
                        f,
                        "a coordinate reaches {reach:.0}, and a path in metres stays within \
                         ±{MAX_COORDINATE_M} m"
                    ),
                }
            }
            PrepareError::NotFinite { index } => write!(f, "waypoint {index}: non-finite value"),
            PrepareError::OutOfRange { index } => write!(
                f,
                "waypoint {index}: more than 1 km from the origin (a coordinate beyond ±1000 m)"
            ),
            PrepareError::NotUnitQuaternion { index, norm } => write!(
                f,
                "waypoint {index}: quaternion norm {norm} is not 1 (±{UNIT_QUATERNION_TOLERANCE})"
            ),
            PrepareError::StrokeOrder {
                index,
                stroke,
                previous,
            } => write!(
                f,
                "waypoint {index}: stroke id is lower than the previous stroke's ({stroke} after \
                 {previous}); strokes must come in increasing id order"
            ),
            PrepareError::TooLong {
                waypoints,
                capacity,
                resampled_from,
                length,
            } => {
                write!(
                    f,
                    "the path has {waypoints} waypoints, more than the controller holds \
                     ({capacity} waypoints)"
                )?;
                if let Some(from) = resampled_from {
                    write!(
                        f,
                        ": resampling its {from} waypoints to ≤ {} mm spacing for segmentation \
                         made it that long ({length:.2} m of strokes); split it into shorter \
                         paths, or give it tagged (a segment column) so it is not resampled",
                        RESAMPLE_SPACING * 1e3
                    )?;
                }
                Ok(())
            }
        }
    }
}

impl std::error::Error for PrepareError {}

impl Preparation {
    /// The path in metres, checked, repaired, resampled where it is to be segmented.
    pub fn prepare(&self, planned: Vec<PlannedWaypoint>) -> Result<Prepared, PrepareError> {
        let planned = self.in_metres(planned)?;
        let (checked, duplicates) = checked(planned)?;
        let segmenting = checked.iter().any(|w| w.segment.is_none());
        let (waypoints, resampled) = match segmenting {
            true => resampled(checked, self.capacity)?,
            false => (fits(checked, self.capacity)?, None),
        };
        Ok(Prepared {
            waypoints,
            notices: duplicates.into_iter().chain(resampled).collect(),
        })
    }

    fn in_metres(
        &self,
        planned: Vec<PlannedWaypoint>,
    ) -> Result<Vec<PlannedWaypoint>, PrepareError> {
        match self.units {
            Some(Units::Metres) => Ok(planned),
            Some(units) => Ok(scaled(planned, units.metres())),
            None => match millimetre_evidence(&planned) {
                Some(e) => Err(e),
                None => Ok(planned),
            },
        }
    }
}

fn scaled(mut planned: Vec<PlannedWaypoint>, metres: f64) -> Vec<PlannedWaypoint> {
    for w in &mut planned {
        w.position = w.position.map(|c| (f64::from(c) * metres) as f32);
    }
    planned
}

/// The refusal when the numbers look like millimetres (see the module's docs).
fn millimetre_evidence(planned: &[PlannedWaypoint]) -> Option<PrepareError> {
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    let mut reach = 0f64;
    for w in planned {
        for (k, c) in w.position.iter().map(|&c| f64::from(c)).enumerate() {
            lo[k] = lo[k].min(c);
            hi[k] = hi[k].max(c);
            reach = reach.max(c.abs());
        }
    }
    let extent = (0..3).map(|k| hi[k] - lo[k]).fold(0f64, f64::max);
    let looks = extent > MILLIMETRE_EXTENT || reach > f64::from(MAX_COORDINATE_M);
    looks.then_some(PrepareError::LooksLikeMillimetres { extent, reach })
}

/// The waypoints the core would take, in order, duplicates dropped; the first refused named.
/// Compacted in place: a kept waypoint moves down over the dropped ones before it.
fn checked(
    mut planned: Vec<PlannedWaypoint>,
) -> Result<(Vec<PlannedWaypoint>, Option<Notice>), PrepareError> {
    let mut kept: usize = 0;
    let mut duplicates: Option<Notice> = None;
    for index in 0..planned.len() {
        let w = validated(planned[index], index)?;
        match kept.checked_sub(1).map(|last| planned[last]) {
            Some(prev) if prev.stroke > w.stroke => {
                let previous = prev.stroke;
                return Err(PrepareError::StrokeOrder {
                    index,
                    stroke: w.stroke,
                    previous,
                });
            }
            Some(prev)
                if prev.stroke == w.stroke
                    && (w.position - prev.position).norm() < MIN_SPACING_M =>
            {
                duplicates = Some(match duplicates {
                    Some(Notice::Duplicates { count, first }) => Notice::Duplicates {
                        count: count + 1,
                        first,
                    },
                    _ => Notice::Duplicates {
                        count: 1,
                        first: index,
                    },
                });
            }
            _ => {
                planned[kept] = w;
                kept += 1;
            }
        }
    }
    planned.truncate(kept);
    Ok((planned, duplicates))
}

/// One waypoint checked as the core checks it, its quaternion renormalised.
fn validated(mut w: PlannedWaypoint, index: usize) -> Result<PlannedWaypoint, PrepareError> {
    w.orientation = checked_pose(&w.position, &w.orientation).map_err(|fault| match fault {
        PoseFault::NotFinite => PrepareError::NotFinite { index },
        PoseFault::OutOfRange => PrepareError::OutOfRange { index },
        PoseFault::NotUnitQuaternion => PrepareError::NotUnitQuaternion {
            index,
            norm: w.orientation.quaternion().norm(),
        },
    })?;
    Ok(w)
}

/// The path, when it fits the capacity.
fn fits(path: Vec<PlannedWaypoint>, capacity: usize) -> Result<Vec<PlannedWaypoint>, PrepareError> {
    match path.len() > capacity {
        true => Err(PrepareError::TooLong {
            waypoints: path.len(),
            capacity,
            resampled_from: None,
            length: stroke_length(&path),
        }),
        false => Ok(path),
    }
}

/// Steps a stroke step from `a` to `b` is cut into (1: left as it is; 0: a transit).
fn pieces(a: &PlannedWaypoint, b: &PlannedWaypoint) -> usize {
    if a.stroke != b.stroke {
        return 0;
    }
    let step = f64::from((b.position - a.position).norm());
    match step > RESAMPLE_SPACING * SPACING_SLACK {
        // Less a hair, so that a step of 2 mm × k, rounded up in f32, is k steps, not k + 1.
        true => (step / RESAMPLE_SPACING - 1e-4).ceil() as usize,
        false => 1,
    }
}

fn stroke_length(path: &[PlannedWaypoint]) -> f64 {
    path.windows(2)
        .filter(|p| p[0].stroke == p[1].stroke)
        .map(|p| f64::from((p[1].position - p[0].position).norm()))
        .sum()
}

/// The path with every sparse stroke step subdivided; counted before it is built, so a path
/// that would not fit is refused without allocating it.
fn resampled(
    path: Vec<PlannedWaypoint>,
    capacity: usize,
) -> Result<(Vec<PlannedWaypoint>, Option<Notice>), PrepareError> {
    let cuts: Vec<usize> = path.windows(2).map(|p| pieces(&p[0], &p[1])).collect();
    let steps = cuts.iter().filter(|&&n| n > 1).count();
    let added: usize = cuts.iter().map(|&n| n.saturating_sub(1)).sum();
    let (from, to) = (path.len(), path.len().saturating_add(added));
    if to > capacity {
        return Err(PrepareError::TooLong {
            waypoints: to,
            capacity,
            resampled_from: (steps > 0).then_some(from),
            length: stroke_length(&path),
        });
    }
    if steps == 0 {
        return Ok((path, None));
    }
    let mut out = Vec::with_capacity(to);
    for (k, w) in path.iter().enumerate() {
        out.push(*w);
        if let (Some(&n), Some(next)) = (cuts.get(k), path.get(k + 1)) {
            out.extend((1..n).map(|i| between(w, next, i as f64 / n as f64)));
        }
    }
    Ok((out, Some(Notice::Resampled { steps, from, to })))
}

/// The waypoint a fraction `t` of the way from `a` to `b`, unclassified.
fn between(a: &PlannedWaypoint, b: &PlannedWaypoint, t: f64) -> PlannedWaypoint {
    let lerp = |p: f32, q: f32| (f64::from(p) * (1.0 - t) + f64::from(q) * t) as f32;
    let (p, q) = (a.position, b.position);
    PlannedWaypoint {
        position: Vec3::new(lerp(p.x, q.x), lerp(p.y, q.y), lerp(p.z, q.z)),
        orientation: slerp(&a.orientation, &b.orientation, t),
        stroke: a.stroke,
        segment: None,
        proximity: near_between(&a.proximity, &b.proximity, t),
    }
}

/// Node distances a fraction `t` of the way between two waypoints' (a distance field is
/// 1-Lipschitz, so its linear interpolation errs by less than the waypoints' spacing); where one
/// is infinite, the nearer waypoint's.
fn near_between(a: &Proximity, b: &Proximity, t: f64) -> Proximity {
    let lerp = |p: f32, q: f32| {
        if p.is_finite() && q.is_finite() {
            (f64::from(p) * (1.0 - t) + f64::from(q) * t) as f32
        } else if t < 0.5 {
            p
        } else {
            q
        }
    };
    Proximity {
        edge: lerp(a.edge, b.edge),
        crossing: lerp(a.crossing, b.crossing),
    }
}

/// Spherical interpolation along the shorter arc (q and −q are one rotation), in f64; nearly
/// equal orientations are interpolated linearly and renormalised.
pub fn slerp(a: &Quat, b: &Quat, t: f64) -> Quat {
    let qa = a.coords.map(f64::from);
    let mut qb = b.coords.map(f64::from);
    let mut dot = qa.dot(&qb);
    if dot < 0.0 {
        qb = -qb;
        dot = -dot;
    }
    let q = if dot > 0.9995 {
        qa * (1.0 - t) + qb * t
    } else {
        let angle = libm::acos(dot.min(1.0));
        let s = libm::sin(angle);
        qa * (libm::sin((1.0 - t) * angle) / s) + qb * (libm::sin(t * angle) / s)
    };
    let q = q / q.norm();
    Quat::new_unchecked(nalgebra::Quaternion::new(
        q.w as f32, q.x as f32, q.y as f32, q.z as f32,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use knack_core::{Path, PathError, SegmentClass};

    const CAPACITY: usize = 16_384;

    fn waypoint(x: f32, y: f32, stroke: u16) -> PlannedWaypoint {
        PlannedWaypoint {
            position: Vec3::new(x, y, 0.15),
            orientation: Quat::identity(),
            stroke,
            segment: None,
            proximity: Proximity::NONE,
        }
    }

    fn prepare(path: Vec<PlannedWaypoint>, units: Option<Units>) -> Result<Prepared, PrepareError> {
        Preparation {
            units,
            capacity: CAPACITY,
        }
        .prepare(path)
    }

    fn tagged(path: &[PlannedWaypoint]) -> Vec<PlannedWaypoint> {
        let mut path = path.to_vec();
        path.iter_mut()
            .for_each(|w| w.segment = Some(SegmentClass::Straight));
        path
    }

    #[test]
    fn duplicates_are_dropped_and_the_first_is_named_by_its_input_index() {
        // Invariant: a waypoint within 1 µm of the kept one before it in its stroke is dropped,
        // the notice counts them and names the first by its index in the input, and a later
        // refusal still names its input index (not its index after the drops).
        let mut path = vec![
            waypoint(0.0, 0.0, 0),
            waypoint(0.001, 0.0, 0),
            waypoint(0.001, 0.0, 0),
            waypoint(0.001 + 5e-7, 0.0, 0),
            waypoint(0.002, 0.0, 0),
            // Same place, next stroke: no duplicate.
            waypoint(0.002, 0.0, 1),
        ];
        let prepared = prepare(tagged(&path), None).unwrap();
        assert_eq!(prepared.waypoints.len(), 4);
        assert_eq!(
            prepared.notices,
            [Notice::Duplicates { count: 2, first: 2 }]
        );
        let text = prepared.notices[0].describe(|i| format!("line {}", i + 2));
        assert!(
            text.contains("dropped 2 duplicate waypoints") && text.ends_with("line 4"),
            "{text}"
        );
        path.push(waypoint(0.1, 0.0, 0));
        let e = prepare(path, None).unwrap_err();
        assert_eq!(
            e,
            PrepareError::StrokeOrder {
                index: 6,
                stroke: 0,
                previous: 1
            }
        );
    }

    #[test]
    fn decreasing_stroke_ids_are_refused_with_the_waypoint_named() {
        // Invariant: stroke ids never go down; the first that does is named by its input index,
        // in the words the core uses (the CLI's tests look for them).
        let path = vec![
            waypoint(0.0, 0.0, 3),
            waypoint(0.001, 0.0, 3),
            waypoint(0.002, 0.0, 2),
        ];
        let e = prepare(path, Some(Units::Metres)).unwrap_err();
        assert_eq!(e.index(), Some(2));
        assert!(
            e.to_string().starts_with("waypoint 2: stroke id is lower"),
            "{e}"
        );
    }

    #[test]
    fn millimetres_are_refused_undeclared_and_scaled_declared() {
        // Invariant: an undeclared path over 50 m across (or beyond ±1000 m) is refused as
        // millimetres; declared millimetres are scaled by 1e-3; declared metres are taken.
        let mm: Vec<PlannedWaypoint> = (0..=150)
            .map(|i| waypoint(2.0 * i as f32, 100.0, 0))
            .collect();
        let e = prepare(tagged(&mm), None).unwrap_err();
        assert!(
            matches!(e, PrepareError::LooksLikeMillimetres { .. }),
            "{e}"
        );
        assert!(e.to_string().contains("look like millimetres"), "{e}");
        let far = vec![waypoint(1500.0, 0.0, 0), waypoint(1502.0, 0.0, 0)];
        assert!(matches!(
            prepare(tagged(&far), None),
            Err(PrepareError::LooksLikeMillimetres { .. })
        ));
        assert_eq!(
            prepare(tagged(&far), Some(Units::Metres)),
            Err(PrepareError::OutOfRange { index: 0 })
        );
        let m = prepare(tagged(&mm), Some(Units::Millimetres)).unwrap();
        assert_eq!(m.waypoints.len(), mm.len());
        for (a, b) in mm.iter().zip(&m.waypoints) {
            assert!((a.position * 1e-3 - b.position).norm() < 1e-7);
        }
        // A path 50 m across in metres is not millimetres.
        let wide = vec![waypoint(0.0, 0.0, 0), waypoint(50.0, 0.0, 1)];
        assert!(prepare(tagged(&wide), None).is_ok());
    }

    #[test]
    fn resampling_keeps_every_point_caps_the_step_and_slerps_unit_orientations() {
        // Invariant: an untagged path's strokes are resampled so that every step is at most
        // 2 mm; every input waypoint is still there, in order; new orientations are unit
        // quaternions, the midpoint of a 90° turn half way; transits are not resampled.
        let turn = Quat::from_axis_angle(&Vec3::z_axis(), std::f32::consts::FRAC_PI_2);
        let mut path = vec![
            waypoint(0.0, 0.0, 0),
            waypoint(0.3, 0.0, 0),
            waypoint(0.3, 0.0501, 0),
            waypoint(0.3011, 0.0501, 0),
            waypoint(1.0, 1.0, 1),
            waypoint(1.0, 1.1, 1),
        ];
        // Antipodal sign: the same rotation written as −q takes the short way.
        path[1].orientation = Quat::new_unchecked(-turn.into_inner());
        let prepared = prepare(path.clone(), None).unwrap();
        let out = &prepared.waypoints;
        let mut at = out.iter();
        let same = |p: &PlannedWaypoint, o: &PlannedWaypoint| {
            p.position == o.position
                && p.stroke == o.stroke
                && p.orientation.angle_to(&o.orientation) < 1e-6
        };
        assert!(
            path.iter().all(|p| at.any(|o| same(p, o))),
            "every input point kept, in order"
        );
        for pair in out.windows(2).filter(|p| p[0].stroke == p[1].stroke) {
            let step = f64::from((pair[1].position - pair[0].position).norm());
            assert!(step <= RESAMPLE_SPACING + 1e-6, "step {step}");
        }
        assert!(out
            .iter()
            .all(|w| (w.orientation.coords.norm() - 1.0).abs() < 1e-6));
        let mid = out[75].orientation;
        let half = Quat::from_axis_angle(&Vec3::z_axis(), std::f32::consts::FRAC_PI_4);
        assert!(
            mid.angle_to(&half) < 1e-4,
            "midpoint {:?}",
            mid.euler_angles()
        );
        assert_eq!(out.len(), 6 + 149 + 25 + 49);
        assert_eq!(
            prepared.notices,
            [Notice::Resampled {
                steps: 3,
                from: 6,
                to: out.len()
            }]
        );
        // A tagged path is taken as it is.
        assert_eq!(prepare(tagged(&path), None).unwrap().waypoints.len(), 6);
    }

    #[test]
    fn a_path_too_long_for_the_capacity_is_refused_with_the_reason() {
        // Invariant: no prepared path exceeds the capacity; when resampling is what made it too
        // long, the error says so and gives the strokes' length.
        let long = vec![waypoint(0.0, 0.0, 0), waypoint(40.0, 0.0, 0)];
        let e = prepare(long, None).unwrap_err();
        let text = e.to_string();
        assert!(
            text.contains("20001 waypoints") && text.contains("(16384 waypoints)"),
            "{text}"
        );
        assert!(
            text.contains("resampling its 2 waypoints") && text.contains("40.00 m"),
            "{text}"
        );
        let many: Vec<_> = (0..=CAPACITY)
            .map(|i| waypoint(0.001 * i as f32, 0.0, 0))
            .collect();
        let e = prepare(tagged(&many), None).unwrap_err();
        assert!(e.to_string().ends_with("(16384 waypoints)"), "{e}");
    }

    /// A small deterministic generator (no dependency for it).
    fn next(seed: &mut u64) -> f64 {
        *seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (*seed >> 11) as f64 / (1u64 << 53) as f64
    }

    #[test]
    fn what_the_core_refuses_is_refused_here_and_what_is_prepared_the_core_takes() {
        // Invariant: on paths at the edges of every core check (steps about 1 µm, coordinates
        // about 1000 m, quaternion norms about 1 ± 1e-3, stroke ids up and down), a prepared
        // path always builds into a core path, and the core's first refusal other than a
        // duplicate is this one's, at the same index.
        let mut seed = 7;
        let mut refused = 0;
        for _ in 0..3000 {
            let mut path = Vec::new();
            let x0 = if next(&mut seed) < 0.3 { 999.985 } else { 0.5 };
            let mut p = Vec3::new(x0, 0.0, 0.0);
            let mut stroke = 100u16;
            for _ in 0..8 {
                match next(&mut seed) {
                    r if r < 0.3 => p.y += 1e-6 * (0.5 + r as f32 / 0.3),
                    _ => p.x += 0.003,
                }
                stroke = match next(&mut seed) {
                    r if r < 0.05 => stroke - 1,
                    r if r < 0.2 => stroke + 1,
                    _ => stroke,
                };
                let off = match next(&mut seed) {
                    r if r < 0.05 => 9e-4 + 2e-4 * r as f32 / 0.05,
                    r if r < 0.1 => -9e-4 - 2e-4 * (r as f32 - 0.05) / 0.05,
                    _ => 0.0,
                };
                let mut w = waypoint(p.x, p.y, stroke);
                let q = nalgebra::Quaternion::new(1.0 + off, 0.0, 0.0, 0.0);
                w.orientation = Quat::new_unchecked(q);
                w.segment = Some(SegmentClass::Corner);
                path.push(w);
            }
            let core = Path::<64>::from_waypoints(
                path.iter().map(|w| w.with_segment(SegmentClass::Corner)),
            );
            match prepare(path, Some(Units::Metres)) {
                Ok(prepared) => {
                    let ws = prepared
                        .waypoints
                        .iter()
                        .map(|w| w.with_segment(SegmentClass::Corner));
                    assert!(Path::<64>::from_waypoints(ws).is_ok());
                    assert!(
                        matches!(core, Ok(_) | Err(PathError::Duplicate { .. })),
                        "{core:?}"
                    );
                }
                Err(e) => {
                    refused += 1;
                    let index = e.index().unwrap();
                    let core_index = match core {
                        Err(PathError::OutOfRange { index })
                        | Err(PathError::NotUnitQuaternion { index })
                        | Err(PathError::StrokeOrder { index }) => index,
                        // A duplicate the core stopped at before this refusal.
                        Err(PathError::Duplicate { index: d }) => {
                            assert!(d < index, "{e} after core {core:?}");
                            continue;
                        }
                        other => panic!("{e}, core {other:?}"),
                    };
                    assert_eq!(index, core_index, "{e} vs {core:?}");
                }
            }
        }
        assert!(
            refused > 300 && refused < 2700,
            "both outcomes exercised: {refused}"
        );
    }
}
