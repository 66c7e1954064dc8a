//! Cross-track error and time over nominal by turn angle: one stroke of two 0.2 m legs (2 mm
//! apart, tool down) that turns by 30 to 180 degrees, and U-turns and quarter arcs of several
//! radii, each at speed factors 1 and 3 (a velocity rule on straights: every waypoint is one). Prints a Markdown
//! table for BENCHMARKS.md.
//!
//! - worst cross-track: the largest distance of the tool from the path over the whole run (the
//!   corner it cuts included);
//! - away from the turn: the same, more than 60 mm of arc from the turn and the stroke's ends;
//! - time over nominal: the run's time against that of a straight stroke of the same length at
//!   the same factor.
//!
//! Run: `cargo run --release -p knack-bench --bin turns`.

use knack_core::*;
use std::f32::consts::PI;

const LEG: f32 = 0.2;
const SPACING: f32 = 0.002;
const ZONE: f32 = 0.06;

fn down() -> Quat {
    Quat::from_axis_angle(&Vec3::x_axis(), PI)
}

/// A stroke's points and the arc lengths where its turn starts and ends.
type Stroke = (Vec<Vec3>, (f32, f32));

/// Points of the stroke and the arc lengths where it turns (start, end of the turn).
fn two_legs(turn_deg: f32) -> Stroke {
    let turn = turn_deg.to_radians();
    let n = (LEG / SPACING).round() as usize;
    let mut points: Vec<Vec3> = (0..=n).map(|i| Vec3::x() * (SPACING * i as f32)).collect();
    let corner = Vec3::x() * LEG;
    let dir = Vec3::new(turn.cos(), turn.sin(), 0.0);
    points.extend((1..=n).map(|i| corner + dir * (SPACING * i as f32)));
    (points, (LEG, LEG))
}

/// A leg, an arc of `sweep` radians and `radius` (waypoints 0.5 mm apart on it), a leg.
fn arc(radius: f32, sweep: f32) -> Stroke {
    let n = (LEG / SPACING).round() as usize;
    let mut points: Vec<Vec3> = (0..=n).map(|i| Vec3::x() * (SPACING * i as f32)).collect();
    let corner = Vec3::x() * LEG;
    let centre = corner + Vec3::y() * radius;
    let m = ((radius * sweep) / 0.0005).ceil().max(2.0) as usize;
    for i in 1..=m {
        let a = -PI / 2.0 + sweep * i as f32 / m as f32;
        points.push(centre + Vec3::new(a.cos(), a.sin(), 0.0) * radius);
    }
    let end = *points.last().unwrap_or(&corner);
    let dir = Vec3::new(sweep.cos(), sweep.sin(), 0.0);
    points.extend((1..=n).map(|i| end + dir * (SPACING * i as f32)));
    (points, (LEG, LEG + radius * sweep))
}

fn path_of(points: &[Vec3]) -> Box<Path<4096>> {
    let mut path: Box<Path<4096>> = Box::default();
    for p in points {
        path.push(Waypoint {
            position: *p,
            orientation: down(),
            stroke: 0,
            segment: SegmentClass::Straight,
            proximity: Proximity::NONE,
        })
        .expect("a valid stroke");
    }
    path
}

struct Run {
    seconds: f32,
    worst: f32,
    away: f32,
}

/// Distance from `p` to the polyline, and the arc length of the nearest point.
fn off_path(points: &[Vec3], arcs: &[f32], p: &Vec3) -> (f32, f32) {
    let mut best = (f32::INFINITY, 0.0);
    for (i, pair) in points.windows(2).enumerate() {
        let (a, b) = (pair[0], pair[1]);
        let chord = b - a;
        let t = ((p - a).dot(&chord) / chord.norm_squared()).clamp(0.0, 1.0);
        let d = (p - (a + chord * t)).norm();
        if d < best.0 {
            best = (d, arcs[i] + chord.norm() * t);
        }
    }
    best
}

fn run(points: &[Vec3], turn: (f32, f32), factor: f32) -> Run {
    let path = path_of(points);
    let rules = RuleSet::new(&[Rule {
        kind: RuleKind::VelocityScale,
        target: Target::Straight,
        value: factor,
        threshold: 0.0,
    }])
    .expect("a legal factor");
    let params = ControlParams::default();
    let mut arcs = vec![0.0f32];
    for pair in points.windows(2) {
        arcs.push(arcs.last().copied().unwrap_or(0.0) + (pair[1] - pair[0]).norm());
    }
    let length = arcs.last().copied().unwrap_or(0.0);
    let mut c = Controller::at_start(params, &*path).expect("valid parameters");
    let bound = (time_bound(&params, &*path, &rules) * params.rate_hz as f32) as u64;
    let (mut worst, mut away) = (0.0f32, 0.0f32);
    for _ in 0..bound {
        let o = c.step(&*path, &rules);
        if o.tick.is_multiple_of(5) {
            let (d, at) = off_path(points, &arcs, &o.pose.position);
            worst = worst.max(d);
            let near_turn = at > turn.0 - ZONE && at < turn.1 + ZONE;
            let near_end = at < ZONE || at > length - ZONE;
            if !near_turn && !near_end {
                away = away.max(d);
            }
        }
        if o.done {
            return Run {
                seconds: o.tick as f32 / params.rate_hz as f32,
                worst,
                away,
            };
        }
    }
    panic!("a stroke did not finish within its time bound");
}

fn straight(length: f32) -> Vec<Vec3> {
    let n = (length / SPACING).round() as usize;
    (0..=n)
        .map(|i| Vec3::x() * (length * i as f32 / n as f32))
        .collect()
}

fn main() {
    let mut cases: Vec<(String, Stroke)> = [30.0, 60.0, 90.0, 120.0, 150.0, 180.0]
        .iter()
        .map(|deg| (format!("{deg}° turn"), two_legs(*deg)))
        .collect();
    for radius in [0.002, 0.005, 0.01, 0.05] {
        cases.push((
            format!("U-turn, radius {} mm", radius * 1000.0),
            arc(radius, PI),
        ));
    }
    for radius in [0.01, 0.1] {
        cases.push((
            format!("90° arc, radius {} mm", radius * 1000.0),
            arc(radius, PI / 2.0),
        ));
    }
    println!("| stroke | factor | time (s) | time over nominal | worst cross-track (mm) | away from the turn (mm) |");
    println!("| --- | --- | --- | --- | --- | --- |");
    for (name, (points, turn)) in &cases {
        let length: f32 = points.windows(2).map(|p| (p[1] - p[0]).norm()).sum();
        for factor in [1.0, 3.0] {
            let r = run(points, *turn, factor);
            let nominal = run(&straight(length), (-1.0, -1.0), factor);
            println!(
                "| {name} | {factor} | {:.2} | {:+.1} % | {:.2} | {:.3} |",
                r.seconds,
                100.0 * (r.seconds / nominal.seconds - 1.0),
                r.worst * 1000.0,
                r.away * 1000.0
            );
        }
    }
}
