//! Workpieces: real triangle meshes with their planned paths, drawn from seeded families.
//!
//! Every family is a rectilinear plan extruded to a height (see [`plan`]). Paths run over the
//! top face at a standoff of 0.15 m, tool +Z pointing down at the surface and tool +X along the
//! travel direction at the start of each stroke, waypoints at most 2 mm apart. The ground-truth
//! class of a waypoint is `corner` when it lies within half a segmentation window (14 mm) of
//! arc length from a bend of its stroke, else `straight`.
//!
//! - `lshape`: a corner prism 40–80 mm square with its two arms extended by 100–500 mm; one to
//!   three passes follow the L at offsets across the arm.
//! - `window`: a frame 0.5–1.5 m across, members 40–100 mm wide, with 0–3 vertical and 0–3
//!   horizontal bars; one stroke around the frame, one along each bar through the crossings.
//! - `ushape`, `tshape` (held out from training): a U of two arms on a base, one or two passes;
//!   a T whose stem stroke turns onto the bar, and a stroke along the bar's other half.

pub mod plan;

use knack_core::{Quat, SegmentClass, Vec3};
use knack_formats::{Mesh, PlannedWaypoint};
use nalgebra::{Matrix3, Rotation3};
use plan::{extrude, Rect};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Distance from the top face to the tool-centre point, metres.
pub const STANDOFF: f64 = 0.15;
/// Largest waypoint spacing along a stroke, metres.
pub const SPACING: f64 = 0.002;
/// Half the default segmentation window: the reach of a bend's `corner` label, metres.
pub const CORNER_REACH: f64 = 0.014;

/// A workpiece family.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Family {
    Lshape,
    Window,
    Ushape,
    Tshape,
}

impl Family {
    /// Every family, in the order the docs list them.
    pub const ALL: [Family; 4] = [
        Family::Lshape,
        Family::Window,
        Family::Ushape,
        Family::Tshape,
    ];

    /// The name on the command line and in manifests.
    pub fn name(self) -> &'static str {
        match self {
            Family::Lshape => "lshape",
            Family::Window => "window",
            Family::Ushape => "ushape",
            Family::Tshape => "tshape",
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

/// A workpiece: its mesh and its planned strokes (plan polylines over the top face).
#[derive(Clone, Debug)]
pub struct Workpiece {
    pub family: Family,
    pub mesh: Mesh,
    /// Height of the top face, metres.
    pub top: f64,
    /// Each stroke as the corners of a polyline in the plan (x, y), metres.
    pub strokes: Vec<Vec<[f64; 2]>>,
}

/// The workpiece of `family` drawn with `seed`.
pub fn workpiece(family: Family, seed: u64) -> Workpiece {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (rects, strokes, top) = match family {
        Family::Lshape => lshape(&mut rng),
        Family::Window => window(&mut rng),
        Family::Ushape => ushape(&mut rng),
        Family::Tshape => tshape(&mut rng),
    };
    Workpiece {
        family,
        mesh: extrude(&rects, top),
        top,
        strokes,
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
    /// The planned path with each waypoint's ground-truth class.
    pub fn path(&self) -> Vec<PlannedWaypoint> {
        let z = self.top + STANDOFF;
        let mut out = Vec::new();
        for (id, corners) in self.strokes.iter().enumerate() {
            let orientation = tool_orientation(corners);
            let (points, bends) = sample(corners);
            for (p, s) in points {
                let near_bend = bends.iter().any(|b| (s - b).abs() < CORNER_REACH);
                out.push(PlannedWaypoint {
                    position: Vec3::new(p[0] as f32, p[1] as f32, z as f32),
                    orientation,
                    stroke: id as u16,
                    segment: Some(if near_bend {
                        SegmentClass::Corner
                    } else {
                        SegmentClass::Straight
                    }),
                });
            }
        }
        out
    }
}

/// Tool +Z down at the surface, +X along the stroke's first edge.
fn tool_orientation(corners: &[[f64; 2]]) -> Quat {
    let (a, b) = match corners {
        [a, b, ..] => (a, b),
        _ => (&[0.0, 0.0], &[1.0, 0.0]),
    };
    let d = nalgebra::Vector2::new(b[0] - a[0], b[1] - a[1]).normalize();
    let x = Vec3::new(d.x as f32, d.y as f32, 0.0);
    let z = Vec3::new(0.0, 0.0, -1.0);
    let y = z.cross(&x);
    Quat::from_rotation_matrix(&Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[
        x, y, z,
    ])))
}

/// Points at most [`SPACING`] apart along a polyline, with their arc length, and the arc length
/// of each interior corner (the bends).
fn sample(corners: &[[f64; 2]]) -> (Vec<([f64; 2], f64)>, Vec<f64>) {
    let mut points = Vec::new();
    let mut bends = Vec::new();
    let mut s = 0.0;
    for (k, pair) in corners.windows(2).enumerate() {
        let [a, b] = [pair[0], pair[1]];
        let len = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
        let n = (len / SPACING).ceil().max(1.0) as usize;
        if k > 0 {
            bends.push(s);
        }
        for i in 0..n {
            let t = i as f64 / n as f64;
            points.push((
                [a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t],
                s + len * t,
            ));
        }
        s += len;
    }
    if let Some(last) = corners.last() {
        points.push((*last, s));
    }
    (points, bends)
}
