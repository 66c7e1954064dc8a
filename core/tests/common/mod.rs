//! Paths and runners shared by the core's tests.
#![allow(dead_code)]

use knack_core::*;

pub const SPACING: f32 = 0.002;

/// Tool pointing straight down (-Z world), travel along +X.
pub fn down() -> Quat {
    Quat::from_axis_angle(&Vec3::x_axis(), core::f32::consts::PI)
}

/// Straight 0.4 m along +X (straight), a 90° arc of radius 0.3 m (corner), straight 0.4 m along
/// +Y (straight). Returns the path and the station (arc length) where each region starts.
pub fn straight_arc_straight() -> (Path<1024>, [f32; 3]) {
    let (l, r) = (0.4f32, 0.3f32);
    let arc_len = r * core::f32::consts::FRAC_PI_2;
    let total = 2.0 * l + arc_len;
    let n = (total / SPACING).round() as usize;
    let at = |s: f32| -> (Vec3, SegmentClass) {
        if s <= l {
            (Vec3::new(s, 0.0, 0.0), SegmentClass::Straight)
        } else if s <= l + arc_len {
            let a = (s - l) / r;
            (
                Vec3::new(l + r * a.sin(), r - r * a.cos(), 0.0),
                SegmentClass::Corner,
            )
        } else {
            (
                Vec3::new(l + r, r + (s - l - arc_len), 0.0),
                SegmentClass::Straight,
            )
        }
    };
    let path = Path::from_waypoints((0..=n).map(|i| {
        let (position, segment) = at(total * i as f32 / n as f32);
        Waypoint {
            position,
            orientation: down(),
            stroke: 0,
            segment,
            proximity: Proximity::NONE,
        }
    }))
    .expect("valid path");
    (path, [0.0, l, l + arc_len])
}

/// An L of two arms of `arm` metres (+X then +Y), corner-tagged within 20 mm of the bend.
pub fn l_path(arm: f32) -> Path<1024> {
    let per_arm = (arm / SPACING).round() as usize;
    let waypoints = (0..=2 * per_arm).map(|i| {
        let position = if i <= per_arm {
            Vec3::new(i as f32 * SPACING, 0.0, 0.0)
        } else {
            Vec3::new(arm, (i - per_arm) as f32 * SPACING, 0.0)
        };
        let segment = if i.abs_diff(per_arm) <= 10 {
            SegmentClass::Corner
        } else {
            SegmentClass::Straight
        };
        Waypoint {
            position,
            orientation: down(),
            stroke: 0,
            segment,
            proximity: Proximity::NONE,
        }
    });
    Path::from_waypoints(waypoints).expect("valid path")
}

pub fn rules(list: &[(RuleKind, Target, f32)]) -> RuleSet {
    let rules: Vec<Rule> = list
        .iter()
        .map(|&(kind, target, value)| Rule::new(kind, target, value))
        .collect();
    RuleSet::new(&rules).expect("valid rules")
}

/// Runs until done (or `max_ticks`) and returns every output.
pub fn run<const N: usize>(
    path: &Path<N>,
    rules: &RuleSet,
    params: ControlParams,
    max_ticks: usize,
) -> Vec<Output> {
    let mut c = Controller::at_start(params, path).expect("valid params");
    let mut out = Vec::new();
    for _ in 0..max_ticks {
        let o = c.step(path, rules);
        out.push(o);
        if o.done {
            break;
        }
    }
    out
}

/// Station (arc length along the polyline) of the point nearest to `p`, and the distance.
pub fn station<const N: usize>(path: &Path<N>, p: &Vec3) -> (f32, f32) {
    let pts: Vec<Vec3> = path.waypoints().map(|w| w.position).collect();
    let mut best = (0.0f32, f32::INFINITY);
    let mut s0 = 0.0;
    for w in pts.windows(2) {
        let d = w[1] - w[0];
        let len = d.norm();
        let t = ((p - w[0]).dot(&d) / (len * len)).clamp(0.0, 1.0);
        let dist = (p - (w[0] + d * t)).norm();
        if dist < best.1 {
            best = (s0 + t * len, dist);
        }
        s0 += len;
    }
    best
}

pub fn mean(xs: impl IntoIterator<Item = f32>) -> f32 {
    let v: Vec<f32> = xs.into_iter().collect();
    assert!(!v.is_empty(), "no samples in window");
    v.iter().sum::<f32>() / v.len() as f32
}
