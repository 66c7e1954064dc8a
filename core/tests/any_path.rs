//! Any path finishes: turns up to a full reversal, U-turns and arcs down to 2 mm radius, runs
//! of very short segments, strokes over a cylinder with the tool along its normal, anywhere
//! within ±100 m of the origin, at every legal speed factor.
//!
//! Each case is checked against invariants, not against a recorded run:
//! - it finishes (`done`) within a bound derived from its length, the nominal speed and the
//!   slowest active factor, and is never reported stalled;
//! - away from turns and stroke ends (more than `turn_zone` of arc from any: 60 mm, or the
//!   distance covered in two decay times of the swing at the fastest factor) the tool stays
//!   within `CROSS_TRACK` of the path, plus `curve_bend / R` on a curve of radius R;
//! - while it follows a stroke, the executed tilt stays within `tilt_bound`: the largest
//!   commanded tilt, its overshoot when a turn reverses the lean, and the lag behind a
//!   surface the tool axis follows.
//!
//! `random_strokes_finish` draws `KNACK_ANY_PATH_CASES` (default 4,000) seeded strokes; the
//! long run sets it to 1,000,000 (BENCHMARKS.md), optionally split by `KNACK_ANY_PATH_SHARD`.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use knack_core::*;
use std::f32::consts::PI;

/// Largest distance from the path away from turns, metres.
const CROSS_TRACK: f32 = 0.003;
/// Least arc length either side of a bend, an arc's ends or a stroke's ends where the tool may
/// cut the corner or overshoot, metres; see [`turn_zone`].
const TURN_ZONE: f32 = 0.06;
/// Margin over the derived tilt overshoot and lag (see [`tilt_bound`]). The derivation is
/// linear; the gains switch at class boundaries, and a stiffer class entered mid-swing adds
/// energy: measured up to 1.12 times the linear overshoot over 60,000 strokes.
const TILT_MARGIN: f32 = 1.3;

/// Stack for a thread that builds a full-capacity path (about 0.7 MB) and copies it.
const STACK: usize = 16 << 20;

/// A 64-bit xorshift generator: seeded, platform-independent.
struct Draw(u64);

impl Draw {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }
    fn unit(&mut self) -> f32 {
        (self.next() >> 40) as f32 / (1u64 << 24) as f32
    }
    fn range(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * self.unit()
    }
    fn chance(&mut self, p: f32) -> bool {
        self.unit() < p
    }
}

/// One stroke's geometry as drawn: points with their tool orientation, the arc lengths where
/// it bends, and its curved stretches (from, to, radius).
#[derive(Clone)]
struct Stroke {
    points: Vec<(Vec3, Quat)>,
    bends: Vec<f32>,
    curves: Vec<(f32, f32, f32)>,
    /// Radius of the surface whose normal the tool axis follows (infinite: a fixed axis).
    surface: f32,
}

fn down_along(x: Vec3) -> Quat {
    let z = -Vec3::z();
    let x = (x - z * x.dot(&z)).normalize();
    let y = z.cross(&x);
    Quat::from_rotation_matrix(&nalgebra::Rotation3::from_matrix_unchecked(
        nalgebra::Matrix3::from_columns(&[x, y, z]),
    ))
}

/// A planar stroke of legs and arcs: legs 5 to 300 mm with turns uniform in 0..180 degrees
/// (either way), arcs of 2 mm to 0.3 m radius, waypoints every `spacing`.
fn planar(d: &mut Draw, pieces: usize, spacing: f32) -> Stroke {
    let mut heading = d.range(-PI, PI);
    let mut p = Vec3::zeros();
    let mut points = vec![p];
    let mut bends = Vec::new();
    let mut curves = Vec::new();
    let mut arc = 0.0f32;
    for k in 0..pieces {
        if k > 0 && d.chance(0.3) {
            let radius = if d.chance(0.3) {
                d.range(0.002, 0.01)
            } else {
                d.range(0.01, 0.3)
            };
            let sweep = d.range(0.2, PI) * if d.chance(0.5) { 1.0 } else { -1.0 };
            let n = ((radius * sweep.abs()) / spacing).ceil().max(2.0) as usize;
            let centre =
                p + Vec3::new(-heading.sin(), heading.cos(), 0.0) * radius * sweep.signum();
            let start = heading - PI / 2.0 * sweep.signum();
            bends.push(arc);
            let from = arc;
            for i in 1..=n {
                let a = start + sweep * i as f32 / n as f32;
                let q = centre + Vec3::new(a.cos(), a.sin(), 0.0) * radius;
                arc += (q - p).norm();
                p = q;
                points.push(p);
            }
            bends.push(arc);
            curves.push((from, arc, radius));
            heading += sweep;
        } else {
            if k > 0 {
                heading += d.range(0.0, PI) * if d.chance(0.5) { 1.0 } else { -1.0 };
                bends.push(arc);
            }
            let length = d.range(0.005, 0.3);
            let n = (length / spacing).ceil().max(1.0) as usize;
            let dir = Vec3::new(heading.cos(), heading.sin(), 0.0);
            for _ in 0..n {
                let q = p + dir * (length / n as f32);
                arc += (q - p).norm();
                p = q;
                points.push(p);
            }
        }
    }
    let first = points[1] - points[0];
    let q = down_along(first);
    Stroke {
        points: points.into_iter().map(|p| (p, q)).collect(),
        bends,
        curves,
        surface: f32::INFINITY,
    }
}

/// A stroke around a cylinder of radius 0.1 to 0.5 m (axis along x), the tool along the
/// surface normal 0.15 m out: a helix-like sweep with a climb.
fn cylindrical(d: &mut Draw, spacing: f32) -> Stroke {
    let radius = d.range(0.1, 0.5);
    let standoff = radius + 0.15;
    let sweep = d.range(0.5, 2.5);
    let climb = d.range(-0.2, 0.2);
    let length = standoff * sweep;
    let n = (length / spacing).ceil() as usize;
    let points = (0..=n)
        .map(|i| {
            let a = sweep * i as f32 / n as f32 - sweep / 2.0;
            let normal = Vec3::new(0.0, a.sin(), a.cos());
            let p = normal * standoff + Vec3::x() * climb * i as f32 / n as f32;
            let z = -normal;
            let x = Vec3::new(0.0, a.cos(), -a.sin());
            let y = z.cross(&x);
            let q = Quat::from_rotation_matrix(&nalgebra::Rotation3::from_matrix_unchecked(
                nalgebra::Matrix3::from_columns(&[x, y, z]),
            ));
            (p, q)
        })
        .collect();
    Stroke {
        points,
        bends: Vec::new(),
        // A helix's radius of curvature is at least its cylinder's.
        curves: vec![(0.0, f32::INFINITY, standoff)],
        surface: standoff,
    }
}

/// Random rules from the dataset's ranges: a velocity rule (p = 2/3, 0.1..0.9 or 1.1..3.0) and
/// a tilt rule (p = 1/2, ±0.1..0.5 rad), each on straights or corners.
fn rules(d: &mut Draw) -> Vec<Rule> {
    let mut out = Vec::new();
    let target = |d: &mut Draw| {
        if d.chance(0.5) {
            Target::Straight
        } else {
            Target::Corner
        }
    };
    if d.chance(2.0 / 3.0) {
        let value = if d.chance(0.5) {
            d.range(0.1, 0.9)
        } else {
            d.range(1.1, 3.0)
        };
        out.push(Rule {
            kind: RuleKind::VelocityScale,
            target: target(d),
            value,
            threshold: 0.0,
        });
    }
    if d.chance(0.5) {
        let value = d.range(0.1, 0.5) * if d.chance(0.5) { 1.0 } else { -1.0 };
        out.push(Rule {
            kind: RuleKind::OrientationOffset,
            target: target(d),
            value,
            threshold: 0.0,
        });
    }
    out
}

struct Case {
    path: Path<16_384>,
    rules: RuleSet,
    /// Per stroke: its bends (its two ends included) and curved stretches.
    strokes: Vec<Stroke>,
    /// Per waypoint: its arc length within its stroke.
    arcs: Vec<f64>,
}

/// Segment classes by curvature: a waypoint within 14 mm of arc of a bend is a corner.
fn build(strokes: &[Stroke], offset: Vec3, rules: &[Rule]) -> Case {
    let mut waypoints = Vec::new();
    let mut marks = Vec::new();
    let mut gap = Vec3::zeros();
    for (id, s) in strokes.iter().enumerate() {
        let mut mark = Stroke {
            points: Vec::new(),
            bends: s.bends.clone(),
            curves: s.curves.clone(),
            surface: s.surface,
        };
        let mut arc = 0.0f32;
        let mut last = s.points[0].0;
        for (p, q) in &s.points {
            arc += (p - last).norm();
            last = *p;
            let corner = s.bends.iter().any(|b| (arc - b).abs() < 0.014);
            waypoints.push(Waypoint {
                position: p + gap + offset,
                orientation: *q,
                stroke: id as u16,
                segment: if corner {
                    SegmentClass::Corner
                } else {
                    SegmentClass::Straight
                },
                proximity: Proximity::NONE,
            });
        }
        mark.bends.extend([0.0, arc]);
        marks.push(mark);
        gap += Vec3::new(0.0, 0.05, 0.0);
    }
    let path = Path::from_waypoints(waypoints).expect("a valid path");
    let mut arcs = vec![0.0f64; path.len()];
    for i in 1..path.len() {
        let (a, b) = (path.waypoint(i - 1).unwrap(), path.waypoint(i).unwrap());
        if a.stroke == b.stroke {
            arcs[i] = arcs[i - 1] + f64::from((b.position - a.position).norm());
        }
    }
    Case {
        arcs,
        path,
        rules: RuleSet::new(rules).expect("valid rules"),
        strokes: marks,
    }
}

#[derive(Debug, Default)]
struct Run {
    ticks: u64,
    cross_track: f32,
    /// Where the largest cross-track error was: tick, waypoint, arc length in its stroke.
    cross_at: (u64, u32, f64),
    tilt: f32,
    /// Where the largest tilt was: tick, stroke, class.
    tilt_at: (u64, u16, Option<SegmentClass>),
    stalled: bool,
    done: bool,
}

/// Distance from `p` to the polyline of stroke `stroke` of `path` near waypoint `at`, and the
/// arc length (within that stroke) of the nearest point. Only the stroke being followed
/// counts: the end of the one before may lie close by.
fn off_path(case: &Case, stroke: u16, at: usize, p: &Vec3) -> (f32, f64) {
    let path = &case.path;
    let mut best = (f32::INFINITY, 0.0);
    let lo = at.saturating_sub(12);
    let hi = (at + 12).min(path.len() - 1);
    for i in lo..hi {
        let (a, b) = (path.waypoint(i).unwrap(), path.waypoint(i + 1).unwrap());
        if a.stroke != stroke || b.stroke != stroke {
            continue;
        }
        let chord = b.position - a.position;
        let t = ((p - a.position).dot(&chord) / chord.norm_squared()).clamp(0.0, 1.0);
        let d = (p - (a.position + chord * t)).norm();
        if d < best.0 {
            let arc = case.arcs[i] + f64::from(chord.norm() * t);
            best = (d, arc);
        }
    }
    best
}

/// The steady cut of pure pursuit on a curve of radius R is `curve_bend / R`: the chord to the
/// lookahead point sags by lookahead² / 2R, and the centripetal force m v² / R needs a lateral
/// error of m v² / (R · s · kp) at effort s and speed v = s · nominal. Taken at the largest
/// legal factor (3), with a margin of 1.5 for the body's transient.
fn curve_bend(params: &ControlParams) -> f32 {
    let s = 3.0;
    let v = s * params.nominal_speed();
    1.5 * (params.lookahead.powi(2) / 2.0 + params.body.mass * v * v / (s * params.kp_linear))
}

/// Arc length either side of a bend where the swing after it may still exceed `CROSS_TRACK`:
/// at least `TURN_ZONE`, and the distance the tool covers at its fastest (the largest factor
/// times the nominal speed) in two time constants of the lateral swing's decay, 2m / (c + kd).
/// The swing decays in time, so a faster rule carries it further along the path.
fn turn_zone(params: &ControlParams, rules: &RuleSet) -> f32 {
    let fastest = fastest_factor(rules);
    let decay = 2.0 * params.body.mass / (params.body.linear_damping + params.kd_linear);
    TURN_ZONE.max(2.0 * decay * fastest * params.nominal_speed())
}

fn run(case: &Case, params: ControlParams, max_seconds: f32) -> Run {
    let mut c = Controller::at_start(params, &case.path).unwrap();
    let mut r = Run::default();
    let max = (max_seconds * params.rate_hz as f32) as u64;
    let bend = curve_bend(&params);
    let zone = f64::from(turn_zone(&params, &case.rules));
    for _ in 0..max {
        let o = c.step(&case.path, &case.rules);
        r.ticks = o.tick;
        r.stalled |= o.stalled;
        // Every fourth tick: the tool moves at most 0.5 mm and turns at most 5 mrad in four.
        if !o.tick.is_multiple_of(4) && !o.done {
            continue;
        }
        // The tilt rule acts on strokes; a transit turns the tool to the next stroke's start.
        let tilt = angle_between(&o.pose.tool_axis(), &o.reference.tool_axis());
        if o.segment.is_some() && tilt > r.tilt {
            (r.tilt, r.tilt_at) = (tilt, (o.tick, o.stroke, o.segment));
        }
        if o.segment.is_some() {
            let at = o.waypoint as usize;
            let (d, arc) = off_path(case, o.stroke, at, &o.pose.position);
            let stroke = &case.strokes[o.stroke as usize];
            let near_turn = stroke
                .bends
                .iter()
                .any(|b| (f64::from(*b) - arc).abs() < zone);
            // On a curve of radius R the tool runs inside by up to `bend / R`.
            let inside = stroke
                .curves
                .iter()
                .filter(|(from, to, _)| (f64::from(*from)..=f64::from(*to)).contains(&arc))
                .map(|(_, _, radius)| bend / radius)
                .fold(0.0, f32::max);
            let error = d - inside;
            if !near_turn && error > r.cross_track {
                (r.cross_track, r.cross_at) = (error, (o.tick, o.waypoint, arc));
            }
        }
        if o.done {
            r.done = true;
            break;
        }
    }
    r
}

fn largest_tilt(rules: &RuleSet) -> f32 {
    rules
        .rules()
        .iter()
        .filter(|r| r.kind == RuleKind::OrientationOffset && r.target != Target::None)
        .map(|r| r.value.abs())
        .fold(0.0, f32::max)
}

/// The largest angle the tool axis may make with the untilted reference's, radians:
/// - the commanded tilt θ;
/// - its overshoot: the rotation is a second-order mode with damping ratio
///   ζ = (c + kd) / (2 √(kp I)) at every effort (the controller adds damping above 1, and
///   below 1 ζ only grows), which overshoots a step by M = exp(−π ζ / √(1 − ζ²)) of its size;
///   the largest step is a reversal of the lean at a hairpin, 2θ;
/// - on a stroke whose tool axis follows a surface of radius R, the lag of a mode driven at
///   the rate v / R: (v / R) · √s (c + kd) / (s kp) at the fastest factor s, v = s · nominal,
///   times the peak of that lag when the ramp starts from rest ([`ramp_peak`]).
///
/// The overshoot and lag get `TILT_MARGIN`.
fn tilt_bound(params: &ControlParams, case: &Case) -> f32 {
    let damping = params.body.angular_damping + params.kd_angular;
    let inertia = params.body.inertia.iter().copied().fold(0.0, f32::max);
    let zeta = (damping / (2.0 * (params.kp_angular * inertia).sqrt())).min(1.0);
    let m = (-PI * zeta / (1.0 - zeta * zeta).sqrt()).exp();
    let theta = largest_tilt(&case.rules);
    let s = fastest_factor(&case.rules);
    let radius = case
        .strokes
        .iter()
        .map(|k| k.surface)
        .fold(f32::INFINITY, f32::min);
    let rate = s * params.nominal_speed() / radius;
    let lag = rate * s.sqrt() * damping / (s * params.kp_angular) * ramp_peak(zeta);
    theta + TILT_MARGIN * (2.0 * m * theta + lag)
}

/// The largest tracking error of a second-order mode of damping ratio `zeta`, at rest until
/// its target starts a ramp, over its steady error (1.40 at ζ = 0.45): integrated here
/// (semi-implicit Euler, ω = 1, 1,000 steps per unit time) rather than recalled.
fn ramp_peak(zeta: f32) -> f32 {
    let dt = 1e-3f64;
    let zeta = f64::from(zeta);
    let (mut x, mut v, mut peak) = (0.0f64, 0.0f64, 0.0f64);
    for i in 1..=60_000 {
        let e = i as f64 * dt - x;
        v += (e - 2.0 * zeta * v) * dt;
        x += v * dt;
        peak = peak.max(e);
    }
    (peak / (2.0 * zeta)) as f32
}

/// The largest velocity factor of `rules`, at least 1.
fn fastest_factor(rules: &RuleSet) -> f32 {
    rules
        .rules()
        .iter()
        .filter(|r| r.kind == RuleKind::VelocityScale && r.target != Target::None)
        .map(|r| r.value)
        .fold(1.0, f32::max)
}

/// Checks one case against every invariant; returns the run.
fn check(case: &Case, label: &str) -> Run {
    verify(case).unwrap_or_else(|broken| panic!("{label}: {broken}"))
}

/// The run of one case, or the first invariant it breaks.
fn verify(case: &Case) -> Result<Run, String> {
    let params = ControlParams::default();
    let bound = time_bound(&params, &case.path, &case.rules);
    let r = run(case, params, bound);
    let rules = case.rules.rules();
    if !r.done {
        return Err(format!(
            "not finished after {bound:.0} s (the bound), stalled: {}",
            r.stalled
        ));
    }
    if r.stalled {
        return Err(format!("reported stalled, rules {rules:?}"));
    }
    if r.cross_track > CROSS_TRACK {
        return Err(format!(
            "{:.4} m off the path away from turns at (tick, waypoint, arc) {:?}, rules {rules:?}",
            r.cross_track, r.cross_at
        ));
    }
    let tilt = largest_tilt(&case.rules);
    let bound = tilt_bound(&params, case);
    if r.tilt > bound {
        return Err(format!(
            "tilt {:.3} rad (bound {bound:.3}) for a commanded {tilt:.3} at {:?}, rules {rules:?}",
            r.tilt, r.tilt_at
        ));
    }
    Ok(r)
}

/// Runs `f` on a thread with room for a full-capacity path on its stack.
fn on_a_large_stack<T: Send>(f: impl FnOnce() -> T + Send) -> T {
    std::thread::scope(|s| {
        std::thread::Builder::new()
            .stack_size(STACK)
            .spawn_scoped(s, f)
            .unwrap()
            .join()
            .unwrap()
    })
}

fn two_legs(turn_deg: f32, radius: f32) -> Stroke {
    let mut points = Vec::new();
    let turn = turn_deg.to_radians();
    for i in 0..=100 {
        points.push(Vec3::new(0.002 * i as f32, 0.0, 0.0));
    }
    let corner = Vec3::new(0.2, 0.0, 0.0);
    let mut bends = vec![0.2];
    let dir = Vec3::new(turn.cos(), turn.sin(), 0.0);
    if radius > 0.0 {
        // A U-turn: a half circle of `radius`, then back along -x.
        let n = ((PI * radius) / 0.0005).ceil() as usize;
        for i in 1..=n {
            let a = -PI / 2.0 + PI * i as f32 / n as f32;
            points.push(corner + Vec3::new(radius * a.cos(), radius + radius * a.sin(), 0.0));
        }
        bends.push(0.2 + PI * radius);
        let back = corner + Vec3::new(0.0, 2.0 * radius, 0.0);
        for i in 1..=100 {
            points.push(back - Vec3::new(0.002 * i as f32, 0.0, 0.0));
        }
    } else {
        for i in 1..=100 {
            points.push(corner + dir * (0.002 * i as f32));
        }
    }
    let q = down_along(Vec3::x());
    Stroke {
        points: points.into_iter().map(|p| (p, q)).collect(),
        bends,
        curves: if radius > 0.0 {
            vec![(0.2, 0.2 + PI * radius, radius)]
        } else {
            Vec::new()
        },
        surface: f32::INFINITY,
    }
}

#[test]
fn every_turn_angle_up_to_a_full_reversal_finishes() {
    on_a_large_stack(|| {
        for deg in (0..=18).map(|k| k as f32 * 10.0) {
            let case = build(&[two_legs(deg, 0.0)], Vec3::zeros(), &[]);
            let r = check(&case, &format!("{deg} degree turn"));
            // A slow-down at a sharp turn is physical; the run stays within twice nominal.
            assert!(r.ticks < 2 * 10_600 + 5_000, "{deg}: {} ticks", r.ticks);
        }
    });
}

/// A full reversal's legs coincide, so the tool can come to rest where the lookahead point on
/// the way back is the tool's own position. Far from the origin, rounding parts the two legs
/// by micrometres and the forward search may win the tie by that much; under a slowing corner
/// rule the tool creeps up to that rest point and, before the fix, stayed there (random case
/// 530212 of the million-stroke run). Invariant: every such run finishes within its bound.
#[test]
fn full_reversals_under_a_slow_corner_rule_finish_far_out() {
    on_a_large_stack(|| {
        let mut d = Draw(0x5eed_0f01d);
        for k in 0..24 {
            let offset = Vec3::new(
                d.range(-100.0, 100.0),
                d.range(-100.0, 100.0),
                d.range(-100.0, 100.0),
            );
            let rules = [Rule {
                kind: RuleKind::VelocityScale,
                target: Target::Corner,
                value: d.range(0.1, 0.9),
                threshold: 0.0,
            }];
            let case = build(&[two_legs(180.0, 0.0)], offset, &rules);
            check(
                &case,
                &format!("reversal {k} at {offset:?}, rules {rules:?}"),
            );
        }
    });
}

#[test]
fn u_turns_down_to_two_millimetres_finish() {
    on_a_large_stack(|| {
        for radius in [0.002, 0.003, 0.004, 0.0045, 0.01, 0.05] {
            let case = build(&[two_legs(180.0, radius)], Vec3::zeros(), &[]);
            check(&case, &format!("U-turn of radius {radius} m"));
        }
    });
}

#[test]
fn slow_strokes_finish_anywhere_within_100_m_and_run_alike() {
    on_a_large_stack(|| {
        let rules = [Rule {
            kind: RuleKind::VelocityScale,
            target: Target::Straight,
            value: 0.2,
            threshold: 0.0,
        }];
        let line = || Stroke {
            points: (0..=500)
                .map(|i| (Vec3::new(0.002 * i as f32, 0.0, 0.0), down_along(Vec3::x())))
                .collect(),
            bends: Vec::new(),
            curves: Vec::new(),
            surface: f32::INFINITY,
        };
        let mut runs = Vec::new();
        for offset in [
            Vec3::zeros(),
            Vec3::new(10.0, 0.0, 0.0),
            Vec3::new(20.0, -3.0, 1.0),
            Vec3::new(50.0, 50.0, 0.0),
            Vec3::new(-100.0, 100.0, -100.0),
            Vec3::new(99.9, -99.9, 99.9),
        ] {
            let case = build(&[line()], offset, &rules);
            let r = check(&case, &format!("1 m at 0.2 x nominal, offset {offset:?}"));
            runs.push(r.ticks);
        }
        let (lo, hi) = (runs.iter().min().unwrap(), runs.iter().max().unwrap());
        assert!(hi - lo <= 2, "the same stroke takes {lo} to {hi} ticks");
    });
}

#[test]
fn a_stroke_at_the_path_capacity_finishes_slowly_far_out() {
    on_a_large_stack(|| {
        // 16,384 waypoints 2 mm apart (32.8 m) in one stroke at 0.2 x nominal: the tick's 8 µm of
        // progress against 32 m of arc.
        let points: Vec<(Vec3, Quat)> = (0..16_384)
            .map(|i| (Vec3::new(0.002 * i as f32, 0.0, 0.0), down_along(Vec3::x())))
            .collect();
        let case = build(
            &[Stroke {
                points,
                bends: Vec::new(),
                curves: Vec::new(),
                surface: f32::INFINITY,
            }],
            Vec3::new(-50.0, 20.0, 3.0),
            &[Rule {
                kind: RuleKind::VelocityScale,
                target: Target::Straight,
                value: 0.2,
                threshold: 0.0,
            }],
        );
        check(&case, "32.8 m at 0.2 x nominal from x = -50 m");
    });
}

#[test]
fn runs_of_very_short_segments_finish() {
    on_a_large_stack(|| {
        // 0.05 mm spacing for 5 cm, then 2 mm.
        let mut points = Vec::new();
        for i in 0..=1000 {
            points.push(Vec3::new(0.00005 * i as f32, 0.0, 0.0));
        }
        for i in 1..=100 {
            points.push(Vec3::new(0.05 + 0.002 * i as f32, 0.0, 0.0));
        }
        let q = down_along(Vec3::x());
        let case = build(
            &[Stroke {
                points: points.into_iter().map(|p| (p, q)).collect(),
                bends: Vec::new(),
                curves: Vec::new(),
                surface: f32::INFINITY,
            }],
            Vec3::zeros(),
            &[],
        );
        check(&case, "very short segments");
    });
}

#[test]
fn strokes_over_a_cylinder_finish_with_the_tool_along_its_normal() {
    on_a_large_stack(|| {
        let mut d = Draw(0x1234_5678_9abc_def1);
        for k in 0..20 {
            let stroke = cylindrical(&mut d, 0.002);
            let rules = rules(&mut d);
            let case = build(&[stroke], Vec3::zeros(), &rules);
            check(&case, &format!("cylinder {k}"));
        }
    });
}

#[test]
fn random_strokes_finish() {
    let cases: u64 = std::env::var("KNACK_ANY_PATH_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(4_000);
    // KNACK_ANY_PATH_CASE=k reruns case k alone (the failure message names it).
    let only: Option<u64> = std::env::var("KNACK_ANY_PATH_CASE")
        .ok()
        .and_then(|v| v.parse().ok());
    let cases = only.map_or(cases, |k| cases.max(k + 1));
    // KNACK_ANY_PATH_SHARD=i/n runs only the cases k with k mod n = i: a long run split over
    // processes (each pinned to a core, say) that can be paused and resumed one at a time.
    let (shard, shards): (u64, u64) = std::env::var("KNACK_ANY_PATH_SHARD").map_or((0, 1), |v| {
        v.split_once('/')
            .and_then(|(i, n)| Some((i.parse().ok()?, n.parse().ok()?)))
            .filter(|(i, n)| i < n)
            .unwrap_or_else(|| panic!("KNACK_ANY_PATH_SHARD={v}: expected i/n with i < n"))
    });
    let started = std::time::Instant::now();
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get()) as u64;
    let tally = std::thread::scope(|s| {
        let handles: Vec<_> = (0..threads)
            .map(|t| {
                std::thread::Builder::new()
                    .stack_size(STACK)
                    .spawn_scoped(s, move || {
                        let mut tally = Tally::default();
                        let first = shard + t * shards;
                        for case in (first..cases).step_by((threads * shards) as usize) {
                            if only.is_none_or(|only| only == case) {
                                tally.add(case, &random_case(case));
                            }
                        }
                        tally
                    })
                    .unwrap()
            })
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().unwrap())
            .fold(Tally::default(), Tally::merge)
    });
    eprintln!(
        "{} random strokes (shard {shard}/{shards} of {cases}) in {:.1} s: worst cross-track away from turns {:.5} m (bound {CROSS_TRACK}), worst tilt overshoot {:.3} rad, at most {:.0} % of its case's allowance; {} broke an invariant",
        tally.run,
        started.elapsed().as_secs_f32(),
        tally.cross_track,
        tally.overshoot,
        100.0 * tally.allowance_used,
        tally.failures.len()
    );
    assert!(
        tally.failures.is_empty(),
        "{} of {cases} strokes broke an invariant:\n{}",
        tally.failures.len(),
        tally.failures.join("\n")
    );
}

/// Random case `case`: 1 to 3 planar strokes or one over a cylinder, random spacing, rules
/// and offset, all drawn from a generator seeded by the case number.
fn random_case(case: u64) -> Case {
    let mut d = Draw(0x9e37_79b9_7f4a_7c15 ^ (case + 1).wrapping_mul(0xd1b5_4a32_d192_ed03));
    let spacing = if d.chance(0.2) {
        d.range(0.0005, 0.002)
    } else {
        d.range(0.002, 0.005)
    };
    // Planar strokes share the tool axis, so a transit between two of them turns the tool
    // about its axis only; a cylindrical stroke runs alone (its axis follows the surface).
    let strokes: Vec<Stroke> = if d.chance(0.15) {
        vec![cylindrical(&mut d, spacing)]
    } else {
        (0..1 + d.next() % 3)
            .map(|_| {
                let pieces = 1 + (d.next() % 4) as usize;
                planar(&mut d, pieces, spacing)
            })
            .collect()
    };
    let offset = Vec3::new(
        d.range(-100.0, 100.0),
        d.range(-100.0, 100.0),
        d.range(-100.0, 100.0),
    );
    let rules = rules(&mut d);
    build(&strokes, offset, &rules)
}

/// What a batch of random cases measured, and the ones that broke an invariant.
#[derive(Default)]
struct Tally {
    /// Cases run.
    run: u64,
    cross_track: f32,
    overshoot: f32,
    /// The largest share of its case's tilt allowance (bound − commanded) a run used.
    allowance_used: f32,
    failures: Vec<String>,
}

impl Tally {
    fn add(&mut self, case: u64, data: &Case) {
        self.run += 1;
        match verify(data) {
            Ok(r) => {
                let commanded = largest_tilt(&data.rules);
                let allowance = tilt_bound(&ControlParams::default(), data) - commanded;
                self.cross_track = self.cross_track.max(r.cross_track);
                self.overshoot = self.overshoot.max(r.tilt - commanded);
                self.allowance_used = self.allowance_used.max((r.tilt - commanded) / allowance);
            }
            Err(broken) => self.failures.push(format!("random case {case}: {broken}")),
        }
    }

    fn merge(mut self, other: Tally) -> Tally {
        self.run += other.run;
        self.cross_track = self.cross_track.max(other.cross_track);
        self.overshoot = self.overshoot.max(other.overshoot);
        self.allowance_used = self.allowance_used.max(other.allowance_used);
        self.failures.extend(other.failures);
        self
    }
}
