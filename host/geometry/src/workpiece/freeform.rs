//! The `freeform` family: the paths a paint line sees, not right angles on a flat top.
//!
//! A draw picks a surface and lays stroke patterns on it, drawn in the surface's own plan
//! coordinates (u across, v along a curved profile; arc length on the surface):
//!
//! - **Patterns.** `polyline`: 2–6 legs of 40–250 mm, each turning by any angle up to 180°
//!   either way (a full reversal included). `arc`: 2–5 pieces, each a straight of 30–200 mm
//!   then an arc of radius 2 mm–0.5 m (log-uniform) sweeping 20–270° (at most 0.4 m of arc),
//!   either way, with a sharp bend between pieces one time in three. `raster`: 3–6 passes of
//!   100–350 mm at a pitch of 6–60 mm, joined by hairpins that are either two right-angle bends
//!   or a half circle. Every pattern is turned to a random heading.
//! - **Surfaces.** `plate`: a box 20–80 mm thick under 1–3 patterns laid side by side. The
//!   `polyline`, `arc` and `raster` kinds are these. `cylinder`: a closed cylinder of radius
//!   80–500 mm (larger when the pattern needs it) along x, with one polyline or raster pattern
//!   over its top. `sheet`: a plate 10 mm thick bent by 30–120° at an inner radius of
//!   30–400 mm, convex side up, with one polyline or raster pattern across the bend. `frame`:
//!   a convex ring of four or five bars meeting at 75–125°, with up to two bars across it at
//!   oblique angles (junctions and crossings no window has); one stroke round the ring and one
//!   along each bar across, over the bars' centre lines. The only kind with a skeleton.
//!
//! The tool stands off the surface by [`STANDOFF`] along its normal, its +Z pointing at the
//! surface, its +X along the surface image of the stroke's first direction. Waypoints are at
//! most [`SPACING`] apart in space. Classes are the definition of a corner (`segment` module)
//! applied exactly to the waypoints, so a stroke over a curved surface is straight where its
//! own direction turns by less than 30° over 28 mm, whatever the tool's orientation does.

use super::{Stroke, MARGIN, SPACING, STANDOFF};
use crate::skeleton::{crossing, distance, Skeleton};
use knack_core::{Quat, Vec3};
use knack_formats::Mesh;
use nalgebra::{Matrix3, Rotation3};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use std::f64::consts::{FRAC_PI_2, PI, TAU};

/// The shape kinds a freeform draw reports, in the order of the docs.
pub const KINDS: [&str; 6] = ["polyline", "arc", "raster", "cylinder", "sheet", "frame"];

type Plan = Vec<[f64; 2]>;

/// A freeform draw: its mesh, its strokes and its skeleton (a frame's bars; none for the
/// other kinds, whose parts have no bars).
pub(super) fn freeform(rng: &mut ChaCha8Rng) -> (Mesh, Vec<Stroke>, Skeleton) {
    let none = |(mesh, strokes)| (mesh, strokes, Skeleton::default());
    match rng.random_range(0..6u32) {
        0..=2 => none(plate(rng)),
        3 => none(cylinder(rng)),
        4 => none(sheet(rng)),
        _ => frame(rng),
    }
}

fn plate(rng: &mut ChaCha8Rng) -> (Mesh, Vec<Stroke>) {
    let top = rng.random_range(0.02..0.08);
    let surface = Surface::Plate { top };
    let mut strokes = Vec::new();
    let mut v = 0.0;
    let mut u_max: f64 = 0.0;
    for _ in 0..rng.random_range(1..=3) {
        let (kind, plan) = match rng.random_range(0..3u32) {
            0 => ("polyline", polyline(rng)),
            1 => ("arc", arcs(rng)),
            _ => ("raster", raster(rng)),
        };
        let (lo, hi) = bounds(&plan);
        let placed = shift(&plan, [-lo[0], v - lo[1]]);
        u_max = u_max.max(hi[0] - lo[0]);
        v += hi[1] - lo[1] + 0.03;
        strokes.push(surface.stroke(kind, &placed));
    }
    let rect = super::plan::Rect::new(-MARGIN, -MARGIN, u_max + MARGIN, v - 0.03 + MARGIN);
    (super::plan::extrude(&[rect], top), strokes)
}

fn cylinder(rng: &mut ChaCha8Rng) -> (Mesh, Vec<Stroke>) {
    let plan = surface_pattern(rng);
    let (lo, hi) = bounds(&plan);
    // Centred on the top (v = 0); within 80° of it either way.
    let span = hi[1] - lo[1];
    let radius = rng
        .random_range(0.08f64..0.5)
        .max(span / 2.0 / 80f64.to_radians());
    let placed = shift(&plan, [-lo[0], -(lo[1] + hi[1]) / 2.0]);
    let surface = Surface::Cylinder { radius };
    let mesh = prism(
        &circle(radius, 96),
        -MARGIN,
        hi[0] - lo[0] + MARGIN,
        Cap::Fan,
    );
    (mesh, vec![surface.stroke("cylinder", &placed)])
}

fn sheet(rng: &mut ChaCha8Rng) -> (Mesh, Vec<Stroke>) {
    let plan = surface_pattern(rng);
    let (lo, hi) = bounds(&plan);
    let radius = rng.random_range(0.03..0.4);
    let bend = rng.random_range(30f64..120.0).to_radians();
    let arc = radius * bend;
    // The pattern's middle within a quarter of its span of the bend's middle.
    let span = hi[1] - lo[1];
    let centre = rng.random_range(-0.25..0.25) * span;
    let placed = shift(&plan, [-lo[0], centre - (lo[1] + hi[1]) / 2.0 + arc / 2.0]);
    let (near, far) = bounds(&placed);
    let from = near[1].min(0.0) - MARGIN;
    let to = far[1].max(arc) + MARGIN;
    let surface = Surface::Sheet { radius, bend };
    let section = surface.section(from, to, 0.01);
    let mesh = prism(&section, -MARGIN, hi[0] - lo[0] + MARGIN, Cap::Strip);
    (mesh, vec![surface.stroke("sheet", &placed)])
}

/// A `frame`: a convex ring of four or five bars 30–80 mm wide with sides of 0.15–1.2 m,
/// its inside angles 75–125° (so each bend turns the path by 55–105° and the skeleton traced
/// from the mesh keeps it as a node), and up to two bars across it from side to side at 50–130°
/// to the sides, crossing each other at 45° or more where they cross: oblique junctions, which
/// a window's right angles never show. A box 20–80 mm thick; one stroke round the ring along
/// the bars' centre lines, one along each bar across. Its skeleton is the centre lines'.
fn frame(rng: &mut ChaCha8Rng) -> (Mesh, Vec<Stroke>, Skeleton) {
    let width = rng.random_range(0.03..0.08);
    let top = rng.random_range(0.02..0.08);
    let ring = ring(rng);
    let mut bars = bars_across(rng, &ring, width);
    let inner = offset(&ring, -0.5 * width);
    let outer = offset(&ring, 0.5 * width);
    // Each bar across opens one more hole, and a crossing one more: a bar cutting off a corner
    // too small to leave a hole is dropped (the part would be solid there), as is one whose
    // faces would not triangulate whole (none seen; a ring with one opening always does).
    let mesh = loop {
        let openings = holes(&inner, &bars, width);
        let fits = openings.len() == 1 + bars.len() + crossings(&bars);
        if let Some(mesh) = fits.then(|| slab(&outer, &openings, top)).flatten() {
            break mesh;
        }
        if bars.pop().is_none() {
            // Not even the ring alone: a convex plate, which always triangulates.
            break slab(&outer, &[], top).unwrap_or_default();
        }
    };
    let n = ring.len();
    let mut lines: Vec<Segment> = (0..n).map(|i| [ring[i], ring[(i + 1) % n]]).collect();
    lines.extend(bars.iter().copied());
    let surface = Surface::Plate { top };
    // Round the ring from its first corner, ending half a bar short of it.
    let last = ring[n - 1];
    let back = distance(ring[0], last);
    let mut round: Plan = ring.clone();
    round.push(lerp(ring[0], last, 0.5 * width / back));
    let mut strokes = vec![surface.stroke("frame", &round)];
    strokes.extend(bars.iter().map(|b| surface.stroke("frame", &b.to_vec())));
    (mesh, strokes, Skeleton::of_lines(&lines))
}

/// How many pairs of `bars` cross.
fn crossings(bars: &[Segment]) -> usize {
    (0..bars.len())
        .map(|i| {
            bars[i + 1..]
                .iter()
                .filter(|b| crossing(&bars[i], b).is_some())
                .count()
        })
        .sum()
}

type Segment = [[f64; 2]; 2];

fn lerp(a: [f64; 2], b: [f64; 2], t: f64) -> [f64; 2] {
    [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]
}

/// The corners of a convex ring, counter-clockwise: inside angles of 75–125° and sides of
/// 0.15–1.2 m (all but the last two drawn, those two closing it), redrawn until they fit.
fn ring(rng: &mut ChaCha8Rng) -> Plan {
    loop {
        let n = rng.random_range(4..=5usize);
        let turns: Vec<f64> = (0..n).map(|_| rng.random_range(55f64..105.0)).collect();
        let scale = 360.0 / turns.iter().sum::<f64>();
        let turns: Vec<f64> = turns.iter().map(|t| (t * scale).to_radians()).collect();
        if turns
            .iter()
            .any(|t| !(55f64..=105.0).contains(&t.to_degrees()))
        {
            continue;
        }
        let mut heading = rng.random_range(0.0..TAU);
        let mut directions = Vec::with_capacity(n);
        for t in &turns {
            directions.push([heading.cos(), heading.sin()]);
            heading += t;
        }
        let mut sides: Vec<f64> = (0..n - 2).map(|_| rng.random_range(0.25..0.9)).collect();
        // The last two sides close the ring: a + s·d[n-2] + t·d[n-1] = 0.
        let open = (0..n - 2).fold([0.0, 0.0], |p, i| {
            [
                p[0] + sides[i] * directions[i][0],
                p[1] + sides[i] * directions[i][1],
            ]
        });
        let [d, e] = [directions[n - 2], directions[n - 1]];
        let det = d[0] * e[1] - d[1] * e[0];
        let s = (-open[0] * e[1] + open[1] * e[0]) / det;
        let t = (-d[0] * open[1] + d[1] * open[0]) / det;
        if !(0.15..=1.2).contains(&s) || !(0.15..=1.2).contains(&t) {
            continue;
        }
        sides.extend([s, t]);
        let mut p = [0.0, 0.0];
        let mut corners = Vec::with_capacity(n);
        for (side, dir) in sides.iter().zip(&directions) {
            corners.push(p);
            p = [p[0] + side * dir[0], p[1] + side * dir[1]];
        }
        return corners;
    }
}

/// Up to two bars across `ring` (centre lines from side to side), each end at least two bar
/// widths from a corner and 50–130° to its side; a second bar is dropped where it would meet
/// the first within three bar widths of the ring or at under 45°, or end within three widths
/// of the first's ends.
fn bars_across(rng: &mut ChaCha8Rng, ring: &Plan, width: f64) -> Vec<Segment> {
    let n = ring.len();
    let mut bars: Vec<Segment> = Vec::new();
    let count = rng.random_range(0..=2usize);
    for _ in 0..count * 20 {
        if bars.len() == count {
            break;
        }
        let (i, j) = (rng.random_range(0..n), rng.random_range(0..n));
        if i == j {
            continue;
        }
        let on = |k: usize, t: f64| lerp(ring[k], ring[(k + 1) % n], t);
        let bar = [
            on(i, rng.random_range(0.2..0.8)),
            on(j, rng.random_range(0.2..0.8)),
        ];
        let fits = [(i, bar[0]), (j, bar[1])].iter().all(|&(k, p)| {
            let side = [ring[k], ring[(k + 1) % n]];
            let ends = distance(p, side[0]).min(distance(p, side[1]));
            ends >= 2.0 * width && (50.0..=130.0).contains(&angle(side, bar))
        });
        let apart = bars.iter().all(|other| {
            let ends_apart = bar
                .iter()
                .all(|p| other.iter().all(|q| distance(*p, *q) >= 3.0 * width));
            let meeting = crossing(&bar, other).is_none_or(|x| {
                let inside = bar
                    .iter()
                    .chain(other)
                    .all(|p| distance(x, *p) >= 3.0 * width);
                inside && (45.0..=135.0).contains(&angle(*other, bar))
            });
            ends_apart && meeting
        });
        if fits && apart {
            bars.push(bar);
        }
    }
    bars
}

/// The angle between two segments' directions, degrees (0 to 180).
fn angle(a: Segment, b: Segment) -> f64 {
    let (u, v) = (
        [a[1][0] - a[0][0], a[1][1] - a[0][1]],
        [b[1][0] - b[0][0], b[1][1] - b[0][1]],
    );
    (u[0] * v[1] - u[1] * v[0])
        .atan2(u[0] * v[0] + u[1] * v[1])
        .abs()
        .to_degrees()
}

/// A convex counter-clockwise polygon with every side moved `by` outwards (inwards where
/// negative): the corners where the moved sides meet.
fn offset(polygon: &Plan, by: f64) -> Plan {
    let n = polygon.len();
    let moved = |i: usize| {
        let [a, b] = [polygon[i], polygon[(i + 1) % n]];
        let length = distance(a, b);
        // Outward is to the right of a counter-clockwise side.
        let normal = [(b[1] - a[1]) / length, -(b[0] - a[0]) / length];
        let shift = |p: [f64; 2]| [p[0] + by * normal[0], p[1] + by * normal[1]];
        [shift(a), shift(b)]
    };
    (0..n)
        .map(|i| {
            let [p, q] = [moved((i + n - 1) % n), moved(i)];
            line_meet(p, q)
        })
        .collect()
}

/// Where the lines through two segments meet (not parallel: a convex ring's neighbours).
fn line_meet(a: Segment, b: Segment) -> [f64; 2] {
    let r = [a[1][0] - a[0][0], a[1][1] - a[0][1]];
    let s = [b[1][0] - b[0][0], b[1][1] - b[0][1]];
    let q = [b[0][0] - a[0][0], b[0][1] - a[0][1]];
    let t = (q[0] * s[1] - q[1] * s[0]) / (r[0] * s[1] - r[1] * s[0]);
    lerp(a[0], a[1], t)
}

/// The openings of a frame whose ring's inner edge is `inner` and whose bars across have centre
/// lines `bars` and width `width`: the inner polygon less each bar's strip, one convex piece per
/// side of each bar (none where empty).
fn holes(inner: &Plan, bars: &[Segment], width: f64) -> Vec<Plan> {
    let mut pieces = vec![inner.clone()];
    for bar in bars {
        let length = distance(bar[0], bar[1]);
        let normal = [
            -(bar[1][1] - bar[0][1]) / length,
            (bar[1][0] - bar[0][0]) / length,
        ];
        let level = normal[0] * bar[0][0] + normal[1] * bar[0][1];
        pieces = pieces
            .iter()
            .flat_map(|piece| {
                [1.0, -1.0].map(|side: f64| {
                    // Keep side · (n · p − level) ≥ width / 2.
                    let keep = |p: [f64; 2]| {
                        side * (normal[0] * p[0] + normal[1] * p[1] - level) - 0.5 * width
                    };
                    clip(piece, keep)
                })
            })
            .filter(|piece| piece.len() >= 3 && area(piece) > 4.0 * width * width)
            .collect();
    }
    pieces
}

/// The part of a convex polygon where `keep` is not negative (Sutherland–Hodgman).
fn clip(polygon: &Plan, keep: impl Fn([f64; 2]) -> f64) -> Plan {
    let n = polygon.len();
    let mut out = Vec::with_capacity(n + 1);
    for i in 0..n {
        let (a, b) = (polygon[i], polygon[(i + 1) % n]);
        let (ka, kb) = (keep(a), keep(b));
        if ka >= 0.0 {
            out.push(a);
        }
        if (ka >= 0.0) != (kb >= 0.0) {
            out.push(lerp(a, b, ka / (ka - kb)));
        }
    }
    // A corner on the line comes out twice: once as itself, once as the crossing.
    out.dedup_by(|p, q| distance(*p, *q) < 1e-9);
    if out.len() > 1 && distance(out[0], out[out.len() - 1]) < 1e-9 {
        out.pop();
    }
    out
}

/// The signed area of a polygon (positive counter-clockwise).
fn area(polygon: &Plan) -> f64 {
    let n = polygon.len();
    0.5 * (0..n)
        .map(|i| {
            let (a, b) = (polygon[i], polygon[(i + 1) % n]);
            a[0] * b[1] - b[0] * a[1]
        })
        .sum::<f64>()
}

/// The solid between `outer` and its `holes` (convex, counter-clockwise, inside it) from z = 0
/// to `top`, as a closed mesh: the faces triangulated by ear clipping, a wall on every edge.
fn slab(outer: &Plan, holes: &[Plan], top: f64) -> Option<Mesh> {
    // Boundaries with the solid on their left: the outer one counter-clockwise, holes clockwise.
    let mut rings: Vec<Plan> = vec![outer.clone()];
    rings.extend(holes.iter().map(|h| h.iter().rev().copied().collect()));
    let flat: Vec<f64> = rings.iter().flatten().flatten().copied().collect();
    let mut starts = Vec::new();
    let mut count = 0;
    for r in &rings {
        starts.push(count);
        count += r.len();
    }
    let points = count as u32;
    let mut mesh = Mesh::default();
    for k in [0.0, top] {
        mesh.vertices
            .extend(rings.iter().flatten().map(|p| [p[0], p[1], k]));
    }
    let faces = earcutr::earcut(&flat, &starts[1..], 2).ok()?;
    // A polygon of `count` corners with `holes` holes has that many triangles, or some are
    // missing.
    if faces.len() / 3 != count + 2 * holes.len() - 2 {
        return None;
    }
    // Ear clipping winds every triangle the same way (a sliver's own sign is rounding): turn
    // them all counter-clockwise together.
    let twice_area = |t: &[usize]| {
        let [pa, pb, pc] = [t[0], t[1], t[2]].map(|i| rings_point(&flat, i as u32));
        (pb[0] - pa[0]) * (pc[1] - pa[1]) - (pb[1] - pa[1]) * (pc[0] - pa[0])
    };
    let ccw = faces.chunks_exact(3).map(twice_area).sum::<f64>() > 0.0;
    for t in faces.chunks_exact(3) {
        let [a, b, c] = [t[0], t[1], t[2]].map(|i| i as u32);
        let [a, b, c] = if ccw { [a, b, c] } else { [a, c, b] };
        mesh.triangles.push([a + points, b + points, c + points]);
        mesh.triangles.push([a, c, b]);
    }
    for (r, &start) in rings.iter().zip(&starts) {
        let n = r.len() as u32;
        let start = start as u32;
        for i in 0..n {
            let (a, b) = (start + i, start + (i + 1) % n);
            mesh.triangles.push([a, b, b + points]);
            mesh.triangles.push([a, b + points, a + points]);
        }
    }
    Some(mesh)
}

fn rings_point(flat: &[f64], i: u32) -> [f64; 2] {
    let i = i as usize * 2;
    [flat[i], flat[i + 1]]
}

fn surface_pattern(rng: &mut ChaCha8Rng) -> Plan {
    if rng.random_bool(0.5) {
        raster(rng)
    } else {
        polyline(rng)
    }
}

/// A polyline whose legs turn by any angle up to 180° either way.
fn polyline(rng: &mut ChaCha8Rng) -> Plan {
    let mut heading = rng.random_range(0.0..TAU);
    let mut p = [0.0, 0.0];
    let mut plan = vec![p];
    for leg in 0..rng.random_range(2..=6) {
        if leg > 0 {
            heading += rng.random_range(-PI..=PI);
        }
        let length = rng.random_range(0.04..0.25);
        p = [p[0] + length * heading.cos(), p[1] + length * heading.sin()];
        plan.push(p);
    }
    plan
}

/// Straights and arcs of random radius and sweep.
fn arcs(rng: &mut ChaCha8Rng) -> Plan {
    let mut heading = rng.random_range(0.0..TAU);
    let mut plan = vec![[0.0, 0.0]];
    for piece in 0..rng.random_range(2..=5) {
        if piece > 0 && rng.random_bool(1.0 / 3.0) {
            heading += rng.random_range(-PI..=PI);
        }
        let length = rng.random_range(0.03..0.2);
        let p = plan[plan.len() - 1];
        plan.push([p[0] + length * heading.cos(), p[1] + length * heading.sin()]);
        let radius = rng.random_range(0.002f64.ln()..0.5f64.ln()).exp();
        let sweep = rng
            .random_range(20f64..270.0)
            .to_radians()
            .min(0.4 / radius);
        let side = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
        heading = arc_to(&mut plan, heading, radius, side * sweep);
    }
    plan
}

/// Appends an arc leaving the last point at `heading`, turning by `turn` (left when
/// positive), with chords of at most [`SPACING`]; returns the heading at its end.
fn arc_to(plan: &mut Plan, heading: f64, radius: f64, turn: f64) -> f64 {
    let p = plan[plan.len() - 1];
    let left = heading + FRAC_PI_2 * turn.signum();
    let centre = [p[0] + radius * left.cos(), p[1] + radius * left.sin()];
    let step = 2.0 * (SPACING / (2.0 * radius)).min(1.0).asin();
    let n = (turn.abs() / step).ceil().max(1.0) as usize;
    let start = left + PI;
    for i in 1..=n {
        let a = start + turn * i as f64 / n as f64;
        plan.push([centre[0] + radius * a.cos(), centre[1] + radius * a.sin()]);
    }
    heading + turn
}

/// Passes joined by hairpins: two right-angle bends, or a half circle.
fn raster(rng: &mut ChaCha8Rng) -> Plan {
    let passes = rng.random_range(3..=6);
    let length = rng.random_range(0.1..0.35);
    let pitch = rng.random_range(0.006..0.06);
    let round = rng.random_bool(0.5);
    let mut plan = vec![[0.0, 0.0]];
    for k in 0..passes {
        let x = if k % 2 == 0 { length } else { 0.0 };
        let y = k as f64 * pitch;
        plan.push([x, y]);
        if k + 1 == passes {
            break;
        }
        if round {
            let heading = if k % 2 == 0 { 0.0 } else { PI };
            let side = if k % 2 == 0 { 1.0 } else { -1.0 };
            arc_to(&mut plan, heading, pitch / 2.0, side * PI);
        } else {
            plan.push([x, y + pitch]);
        }
    }
    rotate(&plan, rng.random_range(0.0..TAU))
}

fn rotate(plan: &Plan, angle: f64) -> Plan {
    let (s, c) = angle.sin_cos();
    plan.iter()
        .map(|p| [c * p[0] - s * p[1], s * p[0] + c * p[1]])
        .collect()
}

fn shift(plan: &Plan, by: [f64; 2]) -> Plan {
    plan.iter().map(|p| [p[0] + by[0], p[1] + by[1]]).collect()
}

fn bounds(plan: &Plan) -> ([f64; 2], [f64; 2]) {
    plan.iter().fold(
        ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]),
        |(lo, hi), p| {
            (
                [lo[0].min(p[0]), lo[1].min(p[1])],
                [hi[0].max(p[0]), hi[1].max(p[1])],
            )
        },
    )
}

/// A surface in plan coordinates: u along x, v the arc length across (metres).
#[derive(Clone, Copy, Debug)]
enum Surface {
    /// The top of a box, at height `top`.
    Plate { top: f64 },
    /// A cylinder along x through the origin; v = 0 on its top.
    Cylinder { radius: f64 },
    /// Flat for v < 0, bent down by `bend` at `radius` for 0 ≤ v ≤ radius · bend, then flat.
    Sheet { radius: f64, bend: f64 },
}

/// A point of a surface: position, outward unit normal, unit tangents along u and v.
struct Frame {
    point: [f64; 3],
    normal: [f64; 3],
    along_u: [f64; 3],
    along_v: [f64; 3],
}

impl Surface {
    fn frame(&self, u: f64, v: f64) -> Frame {
        let (y, z, ty, tz) = match *self {
            Surface::Plate { top } => (v, top, 1.0, 0.0),
            Surface::Cylinder { radius } => {
                let a = v / radius;
                (radius * a.sin(), radius * a.cos(), a.cos(), -a.sin())
            }
            Surface::Sheet { radius, bend } => {
                let a = (v / radius).clamp(0.0, bend);
                let beyond = v - radius * a;
                let (s, c) = a.sin_cos();
                (
                    radius * s + beyond * c,
                    radius * (c - 1.0) - beyond * s,
                    c,
                    -s,
                )
            }
        };
        Frame {
            point: [u, y, z],
            // The tangent (ty, tz) turned a quarter left: the outward normal.
            normal: [0.0, -tz, ty],
            along_u: [1.0, 0.0, 0.0],
            along_v: [0.0, ty, tz],
        }
    }

    /// The least radius of curvature of the tool's offset path over a curved part.
    fn stretch(&self) -> f64 {
        match *self {
            Surface::Plate { .. } => 1.0,
            Surface::Cylinder { radius } | Surface::Sheet { radius, .. } => {
                (radius + STANDOFF) / radius
            }
        }
    }

    /// A stroke over the surface along a plan polyline.
    fn stroke(&self, kind: &'static str, plan: &Plan) -> Stroke {
        let dense = subdivide(plan, SPACING / self.stretch());
        let first = first_direction(&dense);
        let waypoints = dense
            .iter()
            .map(|&[u, v]| {
                let f = self.frame(u, v);
                let position = std::array::from_fn(|k| f.point[k] + STANDOFF * f.normal[k]);
                let x = std::array::from_fn(|k| first[0] * f.along_u[k] + first[1] * f.along_v[k]);
                (position, tool_facing(f.normal, x))
            })
            .collect();
        Stroke { kind, waypoints }
    }

    /// The sheet's cross-section between plan v = `from` and `to`: the surface, then the
    /// surface offset by `thickness` inwards, back. Counter-clockwise seen from +x.
    fn section(&self, from: f64, to: f64, thickness: f64) -> Vec<[f64; 2]> {
        let n = ((to - from) / 0.005).ceil().max(2.0) as usize;
        let at = |i: usize| from + (to - from) * i as f64 / n as f64;
        let outer = (0..=n).map(|i| {
            let f = self.frame(0.0, at(i));
            [f.point[1], f.point[2]]
        });
        let inner = (0..=n).rev().map(|i| {
            let f = self.frame(0.0, at(i));
            [
                f.point[1] - thickness * f.normal[1],
                f.point[2] - thickness * f.normal[2],
            ]
        });
        let mut section: Vec<[f64; 2]> = outer.chain(inner).collect();
        section.reverse();
        section
    }
}

/// Points at most `spacing` apart along the plan polyline, its corners kept.
fn subdivide(plan: &Plan, spacing: f64) -> Plan {
    let mut out = vec![plan[0]];
    for pair in plan.windows(2) {
        let [a, b] = [pair[0], pair[1]];
        let length = (b[0] - a[0]).hypot(b[1] - a[1]);
        let n = (length / spacing).ceil().max(1.0) as usize;
        out.extend((1..=n).map(|i| {
            let t = i as f64 / n as f64;
            [a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t]
        }));
    }
    out
}

fn first_direction(plan: &Plan) -> [f64; 2] {
    let a = plan[0];
    let b = plan.get(1).copied().unwrap_or([a[0] + 1.0, a[1]]);
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let n = dx.hypot(dy).max(1e-12);
    [dx / n, dy / n]
}

/// The tool's orientation: +Z into the surface (against `normal`), +X along `x`.
pub(super) fn tool_facing(normal: [f64; 3], x: [f64; 3]) -> Quat {
    let z = Vec3::new(-normal[0] as f32, -normal[1] as f32, -normal[2] as f32);
    let x = Vec3::new(x[0] as f32, x[1] as f32, x[2] as f32);
    let x = (x - z * z.dot(&x)).normalize();
    let y = z.cross(&x);
    Quat::from_rotation_matrix(&Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[
        x, y, z,
    ])))
}

/// A circle of `n` points in the (y, z) plane, counter-clockwise seen from +x.
fn circle(radius: f64, n: usize) -> Vec<[f64; 2]> {
    (0..n)
        .map(|i| {
            let a = TAU * i as f64 / n as f64;
            [radius * a.cos(), radius * a.sin()]
        })
        .collect()
}

/// How a prism's end faces are cut into triangles.
#[derive(Clone, Copy)]
enum Cap {
    /// A fan from the first point: for a convex section.
    Fan,
    /// Quads across a strip whose first half runs opposite its second half.
    Strip,
}

/// The closed section (counter-clockwise in (y, z) seen from +x) swept from x0 to x1: a
/// closed triangle mesh, wound counter-clockwise seen from outside.
fn prism(section: &[[f64; 2]], x0: f64, x1: f64, cap: Cap) -> Mesh {
    let n = section.len();
    let mut mesh = Mesh::default();
    for x in [x0, x1] {
        mesh.vertices
            .extend(section.iter().map(|&[y, z]| [x, y, z]));
    }
    let (near, far) = (|i: usize| (i % n) as u32, |i: usize| (n + i % n) as u32);
    for i in 0..n {
        let (a, b, c, d) = (near(i), near(i + 1), far(i + 1), far(i));
        mesh.triangles.push([a, c, d]);
        mesh.triangles.push([a, b, c]);
    }
    let faces: Vec<[usize; 3]> = match cap {
        Cap::Fan => (1..n - 1).map(|i| [0, i, i + 1]).collect(),
        Cap::Strip => (0..n / 2 - 1)
            .flat_map(|i| {
                let (o0, o1) = (i, i + 1);
                let (i1, i0) = (n - 2 - i, n - 1 - i);
                [[o0, o1, i1], [o0, i1, i0]]
            })
            .collect(),
    };
    for [a, b, c] in faces {
        mesh.triangles.push([far(a), far(b), far(c)]);
        mesh.triangles.push([near(a), near(c), near(b)]);
    }
    mesh
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use std::collections::HashMap;

    /// Every directed edge has exactly one twin running the other way.
    fn closed(mesh: &Mesh) -> bool {
        let mut edges = HashMap::new();
        for t in &mesh.triangles {
            for k in 0..3 {
                *edges.entry((t[k], t[(k + 1) % 3])).or_insert(0) += 1;
            }
        }
        edges
            .iter()
            .all(|(&(a, b), &n)| n == 1 && edges.get(&(b, a)) == Some(&1))
    }

    /// Signed volume of a closed mesh: positive when wound outwards.
    fn volume(mesh: &Mesh) -> f64 {
        mesh.triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|v| mesh.vertices[v as usize]);
                (a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0])
                    + a[2] * (b[0] * c[1] - b[1] * c[0]))
                    / 6.0
            })
            .sum()
    }

    #[test]
    fn every_draw_is_closed_outward_and_its_path_stands_off_the_surface() {
        for seed in 0..200 {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let (mesh, strokes, _) = freeform(&mut rng);
            assert!(closed(&mesh), "seed {seed}: mesh not closed");
            assert!(volume(&mesh) > 0.0, "seed {seed}: mesh wound inwards");
            for s in &strokes {
                for pair in s.waypoints.windows(2) {
                    let d = sub3(pair[1].0, pair[0].0);
                    assert!(
                        norm3(d) <= SPACING * 1.0001,
                        "seed {seed}: step {}",
                        norm3(d)
                    );
                }
            }
        }
    }

    /// Invariant: a frame's skeleton traced from its mesh alone has the plan's nodes. Over 200
    /// frames: in at least 190 each kind is as many (an oblique crossing of two bars traced as
    /// two forks a little apart is the miss: 5 of 200), and there every node lies within 40 mm
    /// of the plan's of its kind and every plan node within 40 mm of a traced one, within 15 mm
    /// in 95 % of the frames (the raster is 2 mm; a frame's farthest node: 95th percentile
    /// 12.9 mm, largest 35 mm; the median node 1.7 mm).
    #[test]
    fn a_frames_skeleton_from_its_mesh_is_its_plans() {
        use crate::skeleton::{NodeKind, SKELETON_CELL};
        let (mut frames, mut agreeing, mut worst) = (0, 0, Vec::new());
        for seed in 0..2000 {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let (mesh, _, plan) = freeform(&mut rng);
            if plan.nodes.is_empty() {
                continue;
            }
            frames += 1;
            let traced = Skeleton::of_mesh(&mesh, SKELETON_CELL).unwrap();
            // In the part's x-y plane: the plan's skeleton lies at z = 0, the mesh's at its
            // middle depth.
            let points = |s: &Skeleton, kind: NodeKind| -> Vec<[f64; 3]> {
                let at = |n: &crate::skeleton::Node| {
                    let [x, y, _] = s.point(n);
                    [x, y, 0.0]
                };
                s.nodes
                    .iter()
                    .filter(|n| n.kind() == kind)
                    .map(at)
                    .collect()
            };
            let kinds = [NodeKind::Edge, NodeKind::Crossing]
                .map(|k| (points(&plan, k), points(&traced, k)));
            if kinds.iter().all(|(want, got)| want.len() == got.len()) {
                agreeing += 1;
                let nearest = |p: &[f64; 3], got: &[[f64; 3]]| {
                    got.iter()
                        .map(|q| norm3(sub3(*p, *q)))
                        .fold(f64::INFINITY, f64::min)
                };
                // Both ways: every plan node near a traced one, and every traced one near a
                // plan node (so no two plan nodes share one traced node).
                let far = kinds
                    .iter()
                    .flat_map(|(want, got)| {
                        let there = want.iter().map(|p| nearest(p, got));
                        there.chain(got.iter().map(|q| nearest(q, want)))
                    })
                    .fold(0.0, f64::max);
                assert!(far < 0.04, "seed {seed}: a node {far} m from the plan's");
                worst.push(far);
            }
            if frames == 200 {
                break;
            }
        }
        assert_eq!(frames, 200);
        assert!(
            agreeing >= 190,
            "{agreeing} of 200 frames trace the plan's nodes"
        );
        worst.sort_by(f64::total_cmp);
        let p95 = worst[worst.len() * 95 / 100];
        assert!(p95 < 0.015, "95th percentile {p95} m");
    }

    #[test]
    fn the_tool_points_at_the_surface_from_the_standoff() {
        let surface = Surface::Sheet {
            radius: 0.05,
            bend: 1.5,
        };
        for v in [-0.05, 0.0, 0.03, 0.075, 0.2] {
            let f = surface.frame(0.1, v);
            let q = tool_facing(f.normal, f.along_u);
            let z = q * Vec3::z();
            let n = Vec3::new(f.normal[0] as f32, f.normal[1] as f32, f.normal[2] as f32);
            assert!((z + n).norm() < 1e-5, "v {v}");
            assert!((norm3(f.along_v) - 1.0).abs() < 1e-12);
        }
    }

    fn sub3(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
        [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
    }

    fn norm3(a: [f64; 3]) -> f64 {
        (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt()
    }
}
