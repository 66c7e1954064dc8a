//! Workpieces: real triangle meshes with their planned paths, drawn from seeded families.
//!
//! The first four families are rectilinear plans extruded to a height (see [`plan`]). Their
//! paths run over the top face at a standoff of 0.15 m, tool +Z pointing down at the surface
//! and tool +X along the travel direction at the start of each stroke. `freeform` draws any
//! turn, arcs, rasters and curved surfaces (see [`freeform`]). Waypoints are at most 2 mm
//! apart. The ground-truth class of a waypoint is the definition of a corner (see
//! [`crate::segment`]) applied exactly to its stroke: `corner` where the stroke's direction
//! 14 mm before and 14 mm after differ by 30° or more. On the rectilinear families, that is
//! within 14 mm of arc length of a bend.
//!
//! - `lshape`: a corner prism 40–80 mm square with its two arms extended by 100–500 mm; one to
//!   three passes follow the L at offsets across the arm.
//! - `window`: a frame 0.5–1.5 m across, members 40–100 mm wide, with 0–3 vertical and 0–3
//!   horizontal bars; one stroke around the frame, one along each bar through the crossings.
//! - `ushape`, `tshape` (held out from training): a U of two arms on a base, one or two passes;
//!   a T whose stem stroke turns onto the bar, and a stroke along the bar's other half.
//! - `freeform`: polylines, arcs, rasters with hairpins on plates, patterns on cylinders and
//!   bent sheets with the tool following the surface normal, and frames of oblique bars.

pub mod freeform;
pub mod plan;

use crate::segment::{corner_truth, CORNER_TURN, WINDOW};
use crate::skeleton::Skeleton;
use knack_core::{Proximity, Quat, Vec3};
use knack_formats::{Mesh, PlannedWaypoint};
use plan::{extrude, Rect};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Distance from the top face to the tool-centre point, metres.
pub const STANDOFF: f64 = 0.15;
/// Largest waypoint spacing along a stroke, metres.
pub const SPACING: f64 = 0.002;

/// A workpiece family.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Family {
    Lshape,
    Window,
    Ushape,
    Tshape,
    Freeform,
}

impl Family {
    /// Every family, in the order the docs list them.
    pub const ALL: [Family; 5] = [
        Family::Lshape,
        Family::Window,
        Family::Ushape,
        Family::Tshape,
        Family::Freeform,
    ];

    /// The name on the command line and in manifests.
    pub fn name(self) -> &'static str {
        match self {
            Family::Lshape => "lshape",
            Family::Window => "window",
            Family::Ushape => "ushape",
            Family::Tshape => "tshape",
            Family::Freeform => "freeform",
        }
    }
}

impl std::fmt::Display for Family {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Family {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        Family::ALL
            .into_iter()
            .find(|f| f.name() == s)
            .ok_or_else(|| {
                let names: Vec<&str> = Family::ALL.iter().map(|f| f.name()).collect();
                format!(
                    "unknown family {s:?}; the families are {}",
                    names.join(", ")
                )
            })
    }
}

/// A workpiece: its mesh and its planned strokes.
#[derive(Clone, Debug)]
pub struct Workpiece {
    pub family: Family,
    pub mesh: Mesh,
    pub strokes: Vec<Stroke>,
    /// The skeleton of its bars, from the generator's plan (empty for freeform parts other
    /// than frames).
    pub skeleton: Skeleton,
}

/// One stroke: its waypoints (tool-centre position, metres, and tool orientation), at most
/// [`SPACING`] apart.
#[derive(Clone, Debug)]
pub struct Stroke {
    /// The shape kind: the family's name, or a freeform kind (`freeform::KINDS`).
    pub kind: &'static str,
    pub waypoints: Vec<([f64; 3], Quat)>,
}

/// The workpiece of `family` drawn with `seed`.
pub fn workpiece(family: Family, seed: u64) -> Workpiece {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let rectilinear = match family {
        Family::Lshape => lshape(&mut rng),
        Family::Window => window(&mut rng),
        Family::Ushape => ushape(&mut rng),
        Family::Tshape => tshape(&mut rng),
        Family::Freeform => {
            let (mesh, strokes, skeleton) = freeform::freeform(&mut rng);
            return Workpiece {
                family,
                mesh,
                strokes,
                skeleton,
            };
        }
    };
    let (rects, plans, top) = rectilinear;
    Workpiece {
        family,
        skeleton: Skeleton::of_bars(&rects),
        mesh: extrude(&rects, top),
        strokes: plans
            .iter()
            .map(|corners| over_top(family.name(), corners, top))
            .collect(),
    }
}

/// A stroke along plan corners over a flat top at `top`, tool pointing down, +X along the
/// first edge.
fn over_top(kind: &'static str, corners: &[[f64; 2]], top: f64) -> Stroke {
    let orientation = tool_orientation(corners);
    let z = top + STANDOFF;
    Stroke {
        kind,
        waypoints: sample(corners)
            .into_iter()
            .map(|p| ([p[0], p[1], z], orientation))
            .collect(),
    }
}

type Drawn = (Vec<Rect>, Vec<Vec<[f64; 2]>>, f64);

const MARGIN: f64 = 0.01;

/// Alternates the direction of successive passes so that transits stay short.
fn boustrophedon(mut strokes: Vec<Vec<[f64; 2]>>) -> Vec<Vec<[f64; 2]>> {
    for (i, s) in strokes.iter_mut().enumerate() {
        if i % 2 == 1 {
            s.reverse();
        }
    }
    strokes
}

fn lshape(rng: &mut ChaCha8Rng) -> Drawn {
    let c = rng.random_range(0.04..0.08);
    let (a, b) = (rng.random_range(0.1..0.5), rng.random_range(0.1..0.5));
    let height = rng.random_range(0.03..0.08);
    let passes = rng.random_range(1..=3);
    let rects = vec![Rect::new(0.0, 0.0, c + a, c), Rect::new(0.0, 0.0, c, c + b)];
    let strokes = (0..passes)
        .map(|k| {
            let o = c * (k as f64 + 0.5) / passes as f64;
            vec![[c + a - MARGIN, o], [o, o], [o, c + b - MARGIN]]
        })
        .collect();
    (rects, boustrophedon(strokes), height)
}

fn ushape(rng: &mut ChaCha8Rng) -> Drawn {
    let c = rng.random_range(0.04..0.08);
    let (base, arm) = (rng.random_range(0.3..0.8), rng.random_range(0.2..0.5));
    let height = rng.random_range(0.03..0.08);
    let passes = rng.random_range(1..=2);
    let rects = vec![
        Rect::new(0.0, 0.0, base, c),
        Rect::new(0.0, 0.0, c, arm),
        Rect::new(base - c, 0.0, base, arm),
    ];
    let strokes = (0..passes)
        .map(|k| {
            let o = c * (k as f64 + 0.5) / passes as f64;
            vec![
                [o, arm - MARGIN],
                [o, o],
                [base - o, o],
                [base - o, arm - MARGIN],
            ]
        })
        .collect();
    (rects, boustrophedon(strokes), height)
}

fn tshape(rng: &mut ChaCha8Rng) -> Drawn {
    let c = rng.random_range(0.04..0.08);
    let (bar, stem) = (rng.random_range(0.3..0.8), rng.random_range(0.2..0.5));
    let height = rng.random_range(0.03..0.08);
    let mid = bar / 2.0;
    let y = stem - c / 2.0;
    let rects = vec![
        Rect::new(0.0, stem - c, bar, stem),
        Rect::new(mid - c / 2.0, 0.0, mid + c / 2.0, stem),
    ];
    let strokes = vec![
        vec![[mid, MARGIN], [mid, y], [MARGIN, y]],
        vec![[mid + c / 2.0, y], [bar - MARGIN, y]],
    ];
    (rects, strokes, height)
}

fn window(rng: &mut ChaCha8Rng) -> Drawn {
    let (w, h) = (rng.random_range(0.5..1.5), rng.random_range(0.5..1.5));
    let m = rng.random_range(0.04..0.1);
    let height = rng.random_range(0.03..0.08);
    let (nv, nh) = (rng.random_range(0..=3usize), rng.random_range(0..=3usize));
    let mut rects = vec![
        Rect::new(0.0, 0.0, w, m),
        Rect::new(0.0, h - m, w, h),
        Rect::new(0.0, 0.0, m, h),
        Rect::new(w - m, 0.0, w, h),
    ];
    let half = m / 2.0;
    let mut strokes = vec![vec![
        [half, half],
        [w - half, half],
        [w - half, h - half],
        [half, h - half],
        [half, m],
    ]];
    let mut bars = Vec::new();
    for i in 0..nv {
        let x = w * (i + 1) as f64 / (nv + 1) as f64;
        rects.push(Rect::new(x - half, 0.0, x + half, h));
        bars.push(vec![[x, half], [x, h - half]]);
    }
    let mut across = Vec::new();
    for j in 0..nh {
        let y = h * (j + 1) as f64 / (nh + 1) as f64;
        rects.push(Rect::new(0.0, y - half, w, y + half));
        across.push(vec![[half, y], [w - half, y]]);
    }
    strokes.extend(boustrophedon(bars));
    strokes.extend(boustrophedon(across));
    (rects, strokes, height)
}

impl Workpiece {
    /// The planned path with each waypoint's ground-truth class and its distances to the
    /// skeleton's nodes.
    pub fn path(&self) -> Vec<PlannedWaypoint> {
        let mut out = Vec::new();
        for (id, stroke) in self.strokes.iter().enumerate() {
            let points: Vec<[f64; 3]> = stroke.waypoints.iter().map(|w| w.0).collect();
            let truth = corner_truth(&points, &vec![0; points.len()], WINDOW, CORNER_TURN);
            let near = self.skeleton.proximity(points.iter().copied());
            for ((&(p, orientation), class), [edge, crossing]) in
                stroke.waypoints.iter().zip(truth).zip(near)
            {
                out.push(PlannedWaypoint {
                    position: Vec3::new(p[0] as f32, p[1] as f32, p[2] as f32),
                    orientation,
                    stroke: id as u16,
                    segment: Some(class),
                    proximity: Proximity { edge, crossing },
                });
            }
        }
        out
    }

    /// The shape kind of each waypoint of [`Workpiece::path`].
    pub fn kinds(&self) -> Vec<&'static str> {
        self.strokes
            .iter()
            .flat_map(|s| std::iter::repeat_n(s.kind, s.waypoints.len()))
            .collect()
    }
}

/// Tool +Z down at the surface, +X along the stroke's first edge.
fn tool_orientation(corners: &[[f64; 2]]) -> Quat {
    let (a, b) = match corners {
        [a, b, ..] => (a, b),
        _ => (&[0.0, 0.0], &[1.0, 0.0]),
    };
    let d = nalgebra::Vector2::new(b[0] - a[0], b[1] - a[1]).normalize();
    freeform::tool_facing([0.0, 0.0, 1.0], [d.x, d.y, 0.0])
}

/// Points at most [`SPACING`] apart along a polyline, its corners kept.
fn sample(corners: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let mut points = Vec::new();
    for pair in corners.windows(2) {
        let [a, b] = [pair[0], pair[1]];
        let len = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
        let n = (len / SPACING).ceil().max(1.0) as usize;
        for i in 0..n {
            let t = i as f64 / n as f64;
            points.push([a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t]);
        }
    }
    points.extend(corners.last());
    points
}

/// `path` with independent Gaussian noise of standard deviation `sigma` metres added to every
/// coordinate of every waypoint (seeded), classes kept: a path as a scan or a recording gives
/// it.
pub fn with_noise(path: &[PlannedWaypoint], sigma: f64, seed: u64) -> Vec<PlannedWaypoint> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut gaussian = move || {
        // Box–Muller: two uniforms to one standard normal.
        let u: f64 = 1.0 - rng.random::<f64>();
        let v: f64 = rng.random();
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    };
    path.iter()
        .map(|w| PlannedWaypoint {
            position: w
                .position
                .map(|x| (f64::from(x) + sigma * gaussian()) as f32),
            ..*w
        })
        .collect()
}
