//! The workpiece skeleton: the graph of a frame-like part's bars, for rules conditioned on the
//! tool's proximity to structural features. A node of degree 2 or less is an `edge` node (a
//! bar's end, a bend); one of degree 3 or more a `crossing` (where bars meet). Positions are in
//! the part's plan ([`Plan`]): for a mesh, the plane of its two principal axes of largest
//! spread, so a part in any pose has its own skeleton.
//!
//! Two sources, which must agree:
//! - [`Skeleton::of_bars`]: a generator's plan, the centre lines of its bars, each ending half
//!   a bar width short of the bar's end (where a rectangle's medial axis forks to its corners);
//! - [`Skeleton::of_mesh`]: the mesh alone, as the reference derives it from a cross-section:
//!   the section at middle depth, rasterised, thinned to one-cell lines (Zhang–Suen, then
//!   the staircase cells of oblique lines taken out), whose ends, junctions and bends are the
//!   nodes; spurs shorter than the bar's width are pruned, a bend's turn is measured between
//!   lines fitted half a bar's width to 2.5 widths away, and an oblique crossing thinned into two nearby forks is
//!   one node.

use crate::workpiece::plan::Rect;
use knack_formats::Mesh;

/// What a node is to a proximity rule.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NodeKind {
    /// Degree 2 or less: a bar's end or a bend.
    Edge,
    /// Degree 3 or more: bars meet.
    Crossing,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Node {
    /// In the plan, metres.
    pub position: [f64; 2],
    pub degree: usize,
}

impl Node {
    pub fn kind(&self) -> NodeKind {
        if self.degree >= 3 {
            NodeKind::Crossing
        } else {
            NodeKind::Edge
        }
    }
}

/// The plane a skeleton lies in: an origin and two orthonormal axes, in the part's frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plan {
    pub origin: [f64; 3],
    pub axes: [[f64; 3]; 2],
}

impl Plan {
    /// The plane of two of the part's axes (0 x, 1 y, 2 z) through its origin.
    pub fn of_axes(a: usize, b: usize) -> Self {
        let unit = |k: usize| std::array::from_fn(|i| f64::from(u8::from(i == k)));
        Self {
            origin: [0.0; 3],
            axes: [unit(a), unit(b)],
        }
    }

    /// A point's coordinates in the plan (its projection onto the plane).
    pub fn coordinates(&self, p: [f64; 3]) -> [f64; 2] {
        let d: [f64; 3] = std::array::from_fn(|k| p[k] - self.origin[k]);
        self.axes.map(|a| dot(a, d))
    }

    /// The point of the plane at plan coordinates `q`.
    pub fn point(&self, q: [f64; 2]) -> [f64; 3] {
        std::array::from_fn(|k| self.origin[k] + q[0] * self.axes[0][k] + q[1] * self.axes[1][k])
    }

    /// The plane of `mesh`'s two principal axes of largest spread (its surface's second
    /// moments, area-weighted, about its centroid), and the third axis, the depth: a flat
    /// part's plane whatever its pose. `None` for a mesh of no area.
    fn principal(mesh: &Mesh) -> Option<(Self, [f64; 3])> {
        let mut weighted: Vec<(f64, [f64; 3])> = Vec::with_capacity(mesh.triangles.len());
        for t in &mesh.triangles {
            let p = t.map(|i| mesh.vertices.get(i as usize).copied().unwrap_or_default());
            let (a, b): ([f64; 3], [f64; 3]) = (
                std::array::from_fn(|k| p[1][k] - p[0][k]),
                std::array::from_fn(|k| p[2][k] - p[0][k]),
            );
            let area = 0.5 * norm(cross(a, b));
            weighted.push((
                area,
                std::array::from_fn(|k| (p[0][k] + p[1][k] + p[2][k]) / 3.0),
            ));
        }
        let total: f64 = weighted.iter().map(|w| w.0).sum();
        if total <= EPS * EPS {
            return None;
        }
        let centre: [f64; 3] =
            std::array::from_fn(|k| weighted.iter().map(|(w, c)| w * c[k]).sum::<f64>() / total);
        let mut m = nalgebra::Matrix3::<f64>::zeros();
        for (w, c) in &weighted {
            let d = nalgebra::Vector3::from(std::array::from_fn::<f64, 3, _>(|k| c[k] - centre[k]));
            m += d * d.transpose() * (*w / total);
        }
        let eigen = nalgebra::SymmetricEigen::new(m);
        let mut order = [0usize, 1, 2];
        order.sort_by(|&a, &b| eigen.eigenvalues[b].total_cmp(&eigen.eigenvalues[a]));
        // Each axis signed so that its largest component is positive: the same plane and axes
        // for the same mesh, on every machine.
        let axis = |k: usize| {
            let v: [f64; 3] = std::array::from_fn(|i| eigen.eigenvectors[(i, order[k])]);
            let big = (0..3).fold(0, |b, i| if v[i].abs() > v[b].abs() { i } else { b });
            v.map(|x| if v[big] < 0.0 { -x } else { x })
        };
        let (u, v) = (axis(0), axis(1));
        Some((
            Self {
                origin: centre,
                axes: [u, v],
            },
            cross(u, v),
        ))
    }
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn norm(a: [f64; 3]) -> f64 {
    dot(a, a).sqrt()
}

/// Nodes and the edges between them, in a plan of the part.
#[derive(Clone, Debug, PartialEq)]
pub struct Skeleton {
    pub nodes: Vec<Node>,
    pub edges: Vec<[usize; 2]>,
    /// The plane the nodes' two coordinates are in.
    pub plan: Plan,
}

impl Default for Skeleton {
    /// No nodes, in the x-y plan.
    fn default() -> Self {
        Self {
            nodes: Vec::new(),
            edges: Vec::new(),
            plan: Plan::of_axes(0, 1),
        }
    }
}

/// Why a mesh has no skeleton.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SkeletonError {
    #[error("the mesh has no triangles")]
    Empty,
    #[error("the mesh is {0:.3} m across: too small for a {1} m raster")]
    Small(f64, f64),
    #[error(
        "the mesh's section at middle depth is {0} × {1} cells: over the raster's {MAX_CELLS}"
    )]
    Large(usize, usize),
}

/// The raster cell a part's skeleton is traced at from its mesh, metres: the generated
/// families' skeletons agree with their plans at it.
pub const SKELETON_CELL: f64 = 0.002;

/// Largest raster [`Skeleton::of_mesh`] builds, cells.
const MAX_CELLS: usize = 16_000_000;
const EPS: f64 = 1e-9;

type Segment = [[f64; 2]; 2];

impl Skeleton {
    /// The skeleton of bars `rects` (axis-aligned, each longer than wide).
    pub fn of_bars(rects: &[Rect]) -> Self {
        let lines: Vec<Segment> = rects.iter().map(centre_line).collect();
        Self::of_lines(&lines)
    }

    /// The skeleton of bars whose centre lines are `lines` (plan segments, metres): their ends
    /// and the points where they cross or meet are the nodes.
    pub fn of_lines(lines: &[[[f64; 2]; 2]]) -> Self {
        let mut points: Vec<[f64; 2]> = lines.iter().flatten().copied().collect();
        for (k, a) in lines.iter().enumerate() {
            points.extend(lines[k + 1..].iter().filter_map(|b| crossing(a, b)));
        }
        let mut nodes: Vec<[f64; 2]> = Vec::new();
        for p in points {
            if !nodes.iter().any(|q| distance(p, *q) < EPS) {
                nodes.push(p);
            }
        }
        let mut edges = Vec::new();
        for line in lines {
            let mut on: Vec<(f64, usize)> = nodes
                .iter()
                .enumerate()
                .filter(|(_, p)| to_segment(**p, line) < EPS)
                .map(|(k, p)| (distance(*p, line[0]), k))
                .collect();
            on.sort_by(|a, b| a.0.total_cmp(&b.0));
            for pair in on.windows(2) {
                let e = [pair[0].1.min(pair[1].1), pair[0].1.max(pair[1].1)];
                if e[0] != e[1] && !edges.contains(&e) {
                    edges.push(e);
                }
            }
        }
        Self::from_graph(&nodes, edges)
    }

    /// The skeleton of `mesh` alone, rasterised at `cell` metres, in the plane of the mesh's
    /// two principal axes of largest spread (so in any pose).
    pub fn of_mesh(mesh: &Mesh, cell: f64) -> Result<Self, SkeletonError> {
        if mesh.triangles.is_empty() || mesh.vertices.is_empty() {
            return Err(SkeletonError::Empty);
        }
        let (plan, depth) = Plan::principal(mesh).ok_or(SkeletonError::Empty)?;
        let local = Mesh {
            vertices: mesh
                .vertices
                .iter()
                .map(|&v| {
                    let [x, y] = plan.coordinates(v);
                    [
                        x,
                        y,
                        dot(depth, std::array::from_fn(|k| v[k] - plan.origin[k])),
                    ]
                })
                .collect(),
            triangles: mesh.triangles.clone(),
        };
        let raster = Raster::section(&local, cell)?;
        let thin = raster.thinned();
        let mut skeleton = thin.graph(&raster);
        skeleton.plan = plan;
        Ok(skeleton)
    }

    /// A node's position in the part's frame, in the skeleton's plane.
    pub fn point(&self, node: &Node) -> [f64; 3] {
        self.plan.point(node.position)
    }

    /// How many nodes of each kind: `[edge, crossing]`.
    pub fn counts(&self) -> [usize; 2] {
        let crossings = self
            .nodes
            .iter()
            .filter(|n| n.kind() == NodeKind::Crossing)
            .count();
        [self.nodes.len() - crossings, crossings]
    }

    fn from_graph(points: &[[f64; 2]], edges: Vec<[usize; 2]>) -> Self {
        let mut nodes: Vec<Node> = points
            .iter()
            .map(|&position| Node {
                position,
                degree: 0,
            })
            .collect();
        for e in &edges {
            for &k in e {
                nodes[k].degree += 1;
            }
        }
        Self {
            nodes,
            edges,
            plan: Plan::of_axes(0, 1),
        }
    }

    /// For each point of the part's frame, the plan distance to the nearest node of each kind
    /// (`[edge, crossing]`, metres; infinite where the skeleton has no such node): the
    /// per-waypoint tags a proximity rule reads.
    pub fn proximity(&self, points: impl IntoIterator<Item = [f64; 3]>) -> Vec<[f32; 2]> {
        points
            .into_iter()
            .map(|p| {
                let d = self.distances(self.plan.coordinates(p));
                d.map(|d| d.map_or(f32::INFINITY, |d| d as f32))
            })
            .collect()
    }

    /// Tags every waypoint with its plan distances to the nodes ([`Self::proximity`]).
    pub fn tag(&self, waypoints: &mut [knack_core::Waypoint]) {
        let points: Vec<[f64; 3]> = waypoints
            .iter()
            .map(|w| w.position.map(f64::from).into())
            .collect();
        for (w, [edge, crossing]) in waypoints.iter_mut().zip(self.proximity(points)) {
            w.proximity = knack_core::Proximity { edge, crossing };
        }
    }

    /// The plan distance from `p` to the nearest node of each kind (`None`: no such node).
    pub fn distances(&self, p: [f64; 2]) -> [Option<f64>; 2] {
        let nearest = |kind: NodeKind| {
            self.nodes
                .iter()
                .filter(|n| n.kind() == kind)
                .map(|n| distance(p, n.position))
                .min_by(f64::total_cmp)
        };
        [nearest(NodeKind::Edge), nearest(NodeKind::Crossing)]
    }
}

pub(crate) fn distance(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

fn to_segment(p: [f64; 2], s: &Segment) -> f64 {
    let d = [s[1][0] - s[0][0], s[1][1] - s[0][1]];
    let len2 = d[0] * d[0] + d[1] * d[1];
    let t = if len2 > 0.0 {
        (((p[0] - s[0][0]) * d[0] + (p[1] - s[0][1]) * d[1]) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    distance(p, [s[0][0] + t * d[0], s[0][1] + t * d[1]])
}

/// A bar's centre line along its long side, half its width short of each end.
fn centre_line(r: &Rect) -> Segment {
    let (w, h) = (r.x1 - r.x0, r.y1 - r.y0);
    let (cx, cy) = ((r.x0 + r.x1) / 2.0, (r.y0 + r.y1) / 2.0);
    if w >= h {
        [[r.x0 + h / 2.0, cy], [r.x1 - h / 2.0, cy]]
    } else {
        [[cx, r.y0 + w / 2.0], [cx, r.y1 - w / 2.0]]
    }
}

/// Where two segments cross, if they do (not parallel).
pub(crate) fn crossing(a: &Segment, b: &Segment) -> Option<[f64; 2]> {
    let r = [a[1][0] - a[0][0], a[1][1] - a[0][1]];
    let s = [b[1][0] - b[0][0], b[1][1] - b[0][1]];
    let denom = r[0] * s[1] - r[1] * s[0];
    if denom.abs() < EPS {
        return None;
    }
    let q = [b[0][0] - a[0][0], b[0][1] - a[0][1]];
    let t = (q[0] * s[1] - q[1] * s[0]) / denom;
    let u = (q[0] * r[1] - q[1] * r[0]) / denom;
    let inside = |v: f64| (-EPS..=1.0 + EPS).contains(&v);
    (inside(t) && inside(u)).then(|| [a[0][0] + t * r[0], a[0][1] + t * r[1]])
}

/// The in-plane rotation that lays a part's bars along the raster's rows and columns: the
/// raster is traced in the turned frame, its points handed back in the plan's.
#[derive(Clone, Copy, Debug)]
struct Turn {
    pivot: [f64; 2],
    cos: f64,
    sin: f64,
}

impl Turn {
    /// The dominant direction of `segments` modulo 90°, by the length-weighted circular mean
    /// of 4φ: rectilinear bars give their own direction whatever the part's heading.
    fn of(segments: &[Segment]) -> Self {
        let (mut c, mut s, mut pivot, mut total) = (0.0, 0.0, [0.0, 0.0], 0.0);
        for [a, b] in segments {
            let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
            let length = dx.hypot(dy);
            let phi = dy.atan2(dx);
            c += length * (4.0 * phi).cos();
            s += length * (4.0 * phi).sin();
            pivot = [
                pivot[0] + length * (a[0] + b[0]) / 2.0,
                pivot[1] + length * (a[1] + b[1]) / 2.0,
            ];
            total += length;
        }
        let angle = if c.hypot(s) > EPS {
            s.atan2(c) / 4.0
        } else {
            0.0
        };
        let pivot = if total > 0.0 {
            [pivot[0] / total, pivot[1] / total]
        } else {
            pivot
        };
        Self {
            pivot,
            cos: angle.cos(),
            sin: angle.sin(),
        }
    }

    /// A plan point in the turned frame (rotated by −angle about the pivot).
    fn to_turned(self, p: [f64; 2]) -> [f64; 2] {
        let (x, y) = (p[0] - self.pivot[0], p[1] - self.pivot[1]);
        [
            self.pivot[0] + self.cos * x + self.sin * y,
            self.pivot[1] - self.sin * x + self.cos * y,
        ]
    }

    /// A turned point back in the plan.
    fn to_plan(self, p: [f64; 2]) -> [f64; 2] {
        let (x, y) = (p[0] - self.pivot[0], p[1] - self.pivot[1]);
        [
            self.pivot[0] + self.cos * x - self.sin * y,
            self.pivot[1] + self.sin * x + self.cos * y,
        ]
    }
}

/// A boolean raster of the plan, traced in the [`Turn`]ed frame.
#[derive(Clone)]
struct Raster {
    turn: Turn,
    nx: usize,
    ny: usize,
    origin: [f64; 2],
    cell: f64,
    solid: Vec<bool>,
}

impl Raster {
    /// The section at middle depth (along z) of a mesh in its plan's coordinates, filled by
    /// the even-odd rule, one empty cell around it.
    fn section(mesh: &Mesh, cell: f64) -> Result<Self, SkeletonError> {
        let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
        for v in &mesh.vertices {
            for k in 0..3 {
                lo[k] = lo[k].min(v[k]);
                hi[k] = hi[k].max(v[k]);
            }
        }
        let extent = [hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]];
        let (u, v, depth) = (0, 1, 2);
        if extent[u].min(extent[v]) < 4.0 * cell {
            return Err(SkeletonError::Small(extent[u].min(extent[v]), cell));
        }
        // Off the middle by a hair, so that no vertex of an extruded part lies on the plane.
        let level = lo[depth] + extent[depth] * (0.5 + 1e-7);
        let mut segments: Vec<Segment> = Vec::new();
        for t in &mesh.triangles {
            let p = t.map(|i| mesh.vertices.get(i as usize).copied().unwrap_or_default());
            let mut cut = Vec::with_capacity(2);
            for (a, b) in [(p[0], p[1]), (p[1], p[2]), (p[2], p[0])] {
                let (da, db) = (a[depth] - level, b[depth] - level);
                if (da < 0.0) != (db < 0.0) {
                    let s = da / (da - db);
                    cut.push([a[u] + s * (b[u] - a[u]), a[v] + s * (b[v] - a[v])]);
                }
            }
            if let [a, b] = cut[..] {
                segments.push([a, b]);
            }
        }
        let turn = Turn::of(&segments);
        for s in &mut segments {
            *s = s.map(|p| turn.to_turned(p));
        }
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for p in segments.iter().flatten() {
            for k in 0..2 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        if segments.is_empty() {
            return Err(SkeletonError::Small(0.0, cell));
        }
        let nx = ((hi[0] - lo[0]) / cell).ceil() as usize + 3;
        let ny = ((hi[1] - lo[1]) / cell).ceil() as usize + 3;
        if nx.saturating_mul(ny) > MAX_CELLS {
            return Err(SkeletonError::Large(nx, ny));
        }
        let origin = [lo[0] - cell, lo[1] - cell];
        let mut solid = vec![false; nx * ny];
        let mut xs = Vec::new();
        for j in 0..ny {
            let y = origin[1] + (j as f64 + 0.5) * cell;
            xs.clear();
            for s in &segments {
                let (a, b) = (s[0], s[1]);
                if (a[1] <= y) != (b[1] <= y) {
                    xs.push(a[0] + (y - a[1]) / (b[1] - a[1]) * (b[0] - a[0]));
                }
            }
            xs.sort_by(f64::total_cmp);
            for pair in xs.chunks_exact(2) {
                let i0 = ((pair[0] - origin[0]) / cell - 0.5).ceil().max(0.0) as usize;
                let i1 = ((pair[1] - origin[0]) / cell - 0.5).floor().max(-1.0);
                if i1 < 0.0 {
                    continue;
                }
                for i in i0..=(i1 as usize).min(nx - 1) {
                    solid[j * nx + i] = true;
                }
            }
        }
        Ok(Self {
            turn,
            nx,
            ny,
            origin,
            cell,
            solid,
        })
    }

    fn at(&self, i: isize, j: isize) -> bool {
        i >= 0
            && j >= 0
            && (i as usize) < self.nx
            && (j as usize) < self.ny
            && self.solid[j as usize * self.nx + i as usize]
    }

    /// The 8 neighbours of (i, j), clockwise from north, as Zhang–Suen numbers them.
    fn ring(&self, i: usize, j: usize) -> [bool; 8] {
        let (i, j) = (i as isize, j as isize);
        [
            self.at(i, j + 1),
            self.at(i + 1, j + 1),
            self.at(i + 1, j),
            self.at(i + 1, j - 1),
            self.at(i, j - 1),
            self.at(i - 1, j - 1),
            self.at(i - 1, j),
            self.at(i - 1, j + 1),
        ]
    }

    /// Zhang–Suen thinning: one-cell-wide lines along the middle of each bar.
    fn thinned(&self) -> Self {
        let mut r = self.clone();
        loop {
            let mut changed = false;
            for pass in 0..2 {
                let mut remove = Vec::new();
                for j in 1..r.ny - 1 {
                    for i in 1..r.nx - 1 {
                        if !r.solid[j * r.nx + i] {
                            continue;
                        }
                        let p = r.ring(i, j);
                        let b = p.iter().filter(|&&x| x).count();
                        let a = (0..8).filter(|&k| !p[k] && p[(k + 1) % 8]).count();
                        let (n, e, s, w) = (p[0], p[2], p[4], p[6]);
                        let keep = if pass == 0 {
                            e && s && (n || w)
                        } else {
                            n && w && (e || s)
                        };
                        if (2..=6).contains(&b) && a == 1 && !keep {
                            remove.push(j * r.nx + i);
                        }
                    }
                }
                changed |= !remove.is_empty();
                for k in remove {
                    r.solid[k] = false;
                }
            }
            if !changed {
                r.drop_staircases();
                return r;
            }
        }
    }

    /// Takes out the cells an oblique thinned line keeps where it steps as a staircase: a cell
    /// with three or more neighbours, or two on its sides, whose removal changes no connection (its Yokoi
    /// 8-connectivity number is 1), one at a time in raster order until none is left. A line's
    /// cells then have two neighbours wherever it runs, so only its ends, junctions and bends
    /// become nodes (a right-angled bar's straight line has none to take out).
    fn drop_staircases(&mut self) {
        loop {
            let mut changed = false;
            for j in 1..self.ny - 1 {
                for i in 1..self.nx - 1 {
                    if !self.solid[j * self.nx + i] {
                        continue;
                    }
                    let p = self.ring(i, j);
                    let open = p.map(|x| u8::from(!x));
                    let connectivity: u8 = (0..8)
                        .step_by(2)
                        .map(|k| open[k] - open[k] * open[(k + 1) % 8] * open[(k + 2) % 8])
                        .sum();
                    // Three or more neighbours, or two on its sides (a corner of the line);
                    // never a line's end, whose two neighbours are a side and a diagonal.
                    let count = p.iter().filter(|&&x| x).count();
                    let sides = (0..8).step_by(2).filter(|&k| p[k]).count();
                    if (count >= 3 || (count == 2 && sides == 2)) && connectivity == 1 {
                        self.solid[j * self.nx + i] = false;
                        changed = true;
                    }
                }
            }
            if !changed {
                return;
            }
        }
    }

    /// The centre of cell `k`, in the plan.
    fn position(&self, k: usize) -> [f64; 2] {
        let (i, j) = (k % self.nx, k / self.nx);
        self.turn.to_plan([
            self.origin[0] + (i as f64 + 0.5) * self.cell,
            self.origin[1] + (j as f64 + 0.5) * self.cell,
        ])
    }

    fn neighbours(&self, k: usize) -> Vec<usize> {
        let (i, j) = ((k % self.nx) as isize, (k / self.nx) as isize);
        let mut out = Vec::with_capacity(8);
        for dj in -1..=1 {
            for di in -1..=1 {
                if (di, dj) != (0, 0) && self.at(i + di, j + dj) {
                    out.push((j + dj) as usize * self.nx + (i + di) as usize);
                }
            }
        }
        out
    }

    /// The graph of thinned lines: clusters of cells with other than two neighbours are the
    /// nodes; the chains between them the edges. Spurs shorter than the local bar width are
    /// pruned, and bends of a chain become nodes.
    fn graph(&self, full: &Raster) -> Skeleton {
        let cells: Vec<usize> = (0..self.solid.len()).filter(|&k| self.solid[k]).collect();
        let mut cluster = vec![usize::MAX; self.solid.len()];
        let mut centres: Vec<Vec<usize>> = Vec::new();
        for &k in &cells {
            if cluster[k] != usize::MAX || self.neighbours(k).len() == 2 {
                continue;
            }
            let id = centres.len();
            let mut members = vec![k];
            cluster[k] = id;
            let mut next = 0;
            while next < members.len() {
                for n in self.neighbours(members[next]) {
                    if cluster[n] == usize::MAX && self.neighbours(n).len() != 2 {
                        cluster[n] = id;
                        members.push(n);
                    }
                }
                next += 1;
            }
            centres.push(members);
        }
        let mut chains: Vec<(usize, usize, Vec<[f64; 2]>)> = Vec::new();
        let mut seen = vec![false; self.solid.len()];
        let (mut id, mut unvisited, mut ring_starts) = (0, 0, Vec::new());
        loop {
            if id == centres.len() {
                // A closed line with no junction (a ring of bars alone): a node at its first
                // cell in raster order, its lowest (a corner of a convex polygon ring), kept
                // only where the ring bends. The cells before
                // `unvisited` are all traced already, so the search is linear over the raster.
                while unvisited < cells.len()
                    && (seen[cells[unvisited]] || cluster[cells[unvisited]] != usize::MAX)
                {
                    unvisited += 1;
                }
                match cells.get(unvisited) {
                    Some(&k) => {
                        cluster[k] = id;
                        centres.push(vec![k]);
                        ring_starts.push(id);
                    }
                    None => break,
                }
            }
            for m in centres[id].clone() {
                for start in self.neighbours(m) {
                    if cluster[start] != usize::MAX || seen[start] {
                        continue;
                    }
                    let (mut prev, mut at) = (m, start);
                    let mut line = vec![self.position(m)];
                    let end = loop {
                        seen[at] = true;
                        line.push(self.position(at));
                        if cluster[at] != usize::MAX {
                            break Some(cluster[at]);
                        }
                        let step = self
                            .neighbours(at)
                            .into_iter()
                            .find(|&n| n != prev && (cluster[n] != usize::MAX || !seen[n]));
                        match step {
                            Some(n) => (prev, at) = (at, n),
                            None => break None,
                        }
                    };
                    if let Some(end) = end {
                        if end != id || line.len() > 3 {
                            chains.push((id, end, line));
                        }
                    }
                }
            }
            id += 1;
        }
        let centre = |members: &[usize]| {
            let n = members.len() as f64;
            let s = members.iter().fold([0.0, 0.0], |s, &k| {
                let p = self.position(k);
                [s[0] + p[0], s[1] + p[1]]
            });
            [s[0] / n, s[1] / n]
        };
        let mut points: Vec<[f64; 2]> = centres.iter().map(|m| centre(m)).collect();
        let half_width = |p: [f64; 2]| full.half_width(p);
        prune_spurs(&mut chains, &points, half_width);
        split_bends(&mut chains, &mut points, 3.0 * self.cell, half_width);
        // A ring with no bend (round) has no node: its start was only where tracing began.
        chains.retain(|c| !(c.0 == c.1 && ring_starts.contains(&c.0)));
        join_split_crossings(&mut chains, &mut points, half_width);
        place_on_centre_lines(&mut points, &chains, half_width);
        let mut used: Vec<usize> = chains.iter().flat_map(|c| [c.0, c.1]).collect();
        used.sort_unstable();
        used.dedup();
        let renumber = |k: usize| used.binary_search(&k).unwrap_or(0);
        let edges = chains
            .iter()
            .map(|c| [renumber(c.0), renumber(c.1)])
            .collect();
        let kept: Vec<[f64; 2]> = used.iter().map(|&k| points[k]).collect();
        let mut skeleton = Skeleton::from_graph(&kept, edges);
        skeleton.merge_straight_through();
        skeleton
    }

    /// Half the width of the solid around plan point `p`: the distance to the nearest empty
    /// cell.
    fn half_width(&self, p: [f64; 2]) -> f64 {
        let p = self.turn.to_turned(p);
        let i = ((p[0] - self.origin[0]) / self.cell) as isize;
        let j = ((p[1] - self.origin[1]) / self.cell) as isize;
        for r in 1..(self.nx.max(self.ny) as isize) {
            let ring = (-r..=r).flat_map(|d| {
                [
                    (i + d, j - r),
                    (i + d, j + r),
                    (i - r, j + d),
                    (i + r, j + d),
                ]
            });
            if ring.into_iter().any(|(a, b)| !self.at(a, b)) {
                return r as f64 * self.cell;
            }
        }
        0.0
    }
}

type Chain = (usize, usize, Vec<[f64; 2]>);

/// The cosine of the turn at `q` between the steps p → q and q → r.
fn turn_cos(p: [f64; 2], q: [f64; 2], r: [f64; 2]) -> f64 {
    let (u, v) = ([q[0] - p[0], q[1] - p[1]], [r[0] - q[0], r[1] - q[1]]);
    (u[0] * v[0] + u[1] * v[1]) / (u[0].hypot(u[1]) * v[0].hypot(v[1]))
}

fn length(line: &[[f64; 2]]) -> f64 {
    line.windows(2).map(|w| distance(w[0], w[1])).sum()
}

/// How many chain ends meet at node `k` (a loop counts twice).
fn degree(k: usize, chains: &[Chain]) -> usize {
    chains
        .iter()
        .map(|c| usize::from(c.0 == k) + usize::from(c.1 == k))
        .sum()
}

/// Removes chains from a junction to a free end shorter than twice the bar's half width there,
/// until none is left.
fn prune_spurs(chains: &mut Vec<Chain>, points: &[[f64; 2]], half_width: impl Fn([f64; 2]) -> f64) {
    loop {
        let spur = chains.iter().position(|c| {
            let (d0, d1) = (degree(c.0, chains), degree(c.1, chains));
            let junction = match (d0, d1) {
                (1, d) if d >= 3 => c.1,
                (d, 1) if d >= 3 => c.0,
                _ => return false,
            };
            length(&c.2) < 2.0 * half_width(points[junction])
        });
        match spur {
            Some(k) => {
                chains.remove(k);
            }
            None => return,
        }
    }
}

/// Splits each chain at its bends, adding a node at each: the vertices Douglas–Peucker keeps
/// at `tolerance` where the chain turns by over 45° between a bar's width before and a bar's
/// width after them. A thinned line rounds an oblique bend off over a bar's width, which
/// Douglas–Peucker keeps as two or three vertices of smaller turns; measured so, they are one
/// bend, kept at the vertex of the sharpest turn. A turn within a bar's half width of a
/// chain's end is where thinning bends the line into a junction, not a bend of the part.
fn split_bends(
    chains: &mut Vec<Chain>,
    points: &mut Vec<[f64; 2]>,
    tolerance: f64,
    half_width: impl Fn([f64; 2]) -> f64,
) {
    let mut out = Vec::with_capacity(chains.len());
    for (a, b, line) in chains.drain(..) {
        let keep = simplify(&line, tolerance);
        let (first, end) = (line[0], line[line.len() - 1]);
        let mut bends: Vec<(usize, f64)> = Vec::new();
        for &k in keep.iter().skip(1).take(keep.len().saturating_sub(2)) {
            let q = line[k];
            let hw = half_width(q);
            let reach = 2.0 * hw;
            let cos = match [direction(&line[..k], q, hw), direction(&line[k..], q, hw)] {
                [Some(u), Some(v)] => -(u[0] * v[0] + u[1] * v[1]),
                _ => 1.0,
            };
            let inside =
                distance(q, first) > half_width(first) && distance(q, end) > half_width(end);
            if cos >= std::f64::consts::FRAC_1_SQRT_2 || !inside {
                continue;
            }
            match bends.last_mut() {
                Some(last) if distance(line[last.0], q) < reach => {
                    if cos < last.1 {
                        *last = (k, cos);
                    }
                }
                _ => bends.push((k, cos)),
            }
        }
        let (mut from, mut last) = (a, 0);
        for (k, _) in bends {
            points.push(line[k]);
            let node = points.len() - 1;
            out.push((from, node, line[last..=k].to_vec()));
            (from, last) = (node, k);
        }
        out.push((from, b, line[last..].to_vec()));
    }
    *chains = out;
}

/// Makes one node of two junctions joined by a chain shorter than half the bar's width (twice
/// the half width at the chain's middle), or shorter than the width and not along a bar that
/// goes on through either (a window's T-junction and the next crossing are a width or more
/// apart, along a bar):
/// thinning draws an oblique crossing of two bars as two forks a short way apart.
fn join_split_crossings(
    chains: &mut Vec<Chain>,
    points: &mut [[f64; 2]],
    half_width: impl Fn([f64; 2]) -> f64,
) {
    let half_width = &half_width;
    // Whether a chain other than `chains[i]` leaves node `k` along `d` (within 15°): a bar
    // going on straight through, as a window's does from a T-junction to the next crossing.
    let goes_on = |chains: &[Chain], points: &[[f64; 2]], i: usize, k: usize, d: [f64; 2]| {
        let p = points[k];
        let out = 2.0 * half_width(p);
        chains.iter().enumerate().any(|(j, c)| {
            let far = match (j != i, c.0 == k, c.1 == k) {
                (true, true, _) => c.2.iter().find(|&&q| distance(q, p) > out),
                (true, _, true) => c.2.iter().rev().find(|&&q| distance(q, p) > out),
                _ => None,
            };
            far.is_some_and(|q| {
                let e = [q[0] - p[0], q[1] - p[1]];
                (d[0] * e[0] + d[1] * e[1])
                    > 15f64.to_radians().cos() * d[0].hypot(d[1]) * e[0].hypot(e[1])
            })
        })
    };
    while let Some(i) = chains.iter().enumerate().position(|(i, c)| {
        if c.0 == c.1 || degree(c.0, chains) < 3 || degree(c.1, chains) < 3 {
            return false;
        }
        let (long, width) = (length(&c.2), 2.0 * half_width(c.2[c.2.len() / 2]));
        if long >= width {
            return false;
        }
        let (a, b) = (points[c.0], points[c.1]);
        let d = [b[0] - a[0], b[1] - a[1]];
        let through =
            goes_on(chains, points, i, c.1, d) || goes_on(chains, points, i, c.0, [-d[0], -d[1]]);
        long < 0.5 * width || !through
    }) {
        let (keep, gone, _) = chains.remove(i);
        points[keep] = [
            0.5 * (points[keep][0] + points[gone][0]),
            0.5 * (points[keep][1] + points[gone][1]),
        ];
        for c in chains.iter_mut() {
            if c.0 == gone {
                c.0 = keep;
            }
            if c.1 == gone {
                c.1 = keep;
            }
        }
        // A second short chain between the two is a loop on the one node now: no bar.
        chains.retain(|c| {
            !(c.0 == keep && c.1 == keep && length(&c.2) < 4.0 * half_width(points[keep]))
        });
    }
}

/// The direction the line `cells` (a chain's cells) runs away from `q`, fitted as
/// [`line_near`] fits it (the thinned line rounds a bend off nearer).
fn direction(cells: &[[f64; 2]], q: [f64; 2], hw: f64) -> Option<[f64; 2]> {
    let (c, d) = line_near(cells, q, hw)?;
    let away = [c[0] - q[0], c[1] - q[1]];
    let sign = if away[0] * d[0] + away[1] * d[1] < 0.0 {
        -1.0
    } else {
        1.0
    };
    Some([sign * d[0], sign * d[1]])
}

/// Moves each node where two or more bars meet to where their centre lines cross: the least
/// squares point of the lines fitted to its chains, from one to five half widths out (the
/// thinned cells nearer a node bend towards it). A node with fewer than two such lines, or
/// whose lines are near parallel, stays.
fn place_on_centre_lines(
    points: &mut [[f64; 2]],
    chains: &[Chain],
    half_width: impl Fn([f64; 2]) -> f64,
) {
    for (k, point) in points.iter_mut().enumerate() {
        let node = *point;
        let hw = half_width(node);
        let lines: Vec<([f64; 2], [f64; 2])> = chains
            .iter()
            .filter(|c| c.0 == k || c.1 == k)
            .filter_map(|c| line_near(&c.2, node, hw))
            .collect();
        if lines.len() < 2 {
            continue;
        }
        // Σ (I − d dᵀ) x = Σ (I − d dᵀ) c.
        let (mut a, mut b) = ([0.0; 3], [0.0; 2]);
        for (c, d) in &lines {
            let m = [1.0 - d[0] * d[0], -d[0] * d[1], 1.0 - d[1] * d[1]];
            a = [a[0] + m[0], a[1] + m[1], a[2] + m[2]];
            b = [
                b[0] + m[0] * c[0] + m[1] * c[1],
                b[1] + m[1] * c[0] + m[2] * c[1],
            ];
        }
        let det = a[0] * a[2] - a[1] * a[1];
        if det < 0.25 {
            continue;
        }
        let x = [
            (a[2] * b[0] - a[1] * b[1]) / det,
            (a[0] * b[1] - a[1] * b[0]) / det,
        ];
        if distance(x, node) < 2.0 * hw {
            *point = x;
        }
    }
}

/// The line fitted to the `cells` from 1 to 5 half widths `hw` from `q` (the thinned cells
/// nearer a node bend towards it): a point on it and its direction; none over fewer than four.
fn line_near(cells: &[[f64; 2]], q: [f64; 2], hw: f64) -> Option<([f64; 2], [f64; 2])> {
    let near: Vec<[f64; 2]> = cells
        .iter()
        .copied()
        .filter(|&p| (hw..=5.0 * hw).contains(&distance(p, q)))
        .collect();
    (near.len() >= 4).then(|| fitted_line(&near))
}

/// A point on and the direction of the line through `points` (their principal axis).
fn fitted_line(points: &[[f64; 2]]) -> ([f64; 2], [f64; 2]) {
    let n = points.len() as f64;
    let c = points
        .iter()
        .fold([0.0, 0.0], |s, p| [s[0] + p[0] / n, s[1] + p[1] / n]);
    let (mut xx, mut xy, mut yy) = (0.0, 0.0, 0.0);
    for p in points {
        let (x, y) = (p[0] - c[0], p[1] - c[1]);
        (xx, xy, yy) = (xx + x * x, xy + x * y, yy + y * y);
    }
    let angle = 0.5 * (2.0 * xy).atan2(xx - yy);
    (c, [angle.cos(), angle.sin()])
}

/// Indices of `line` kept by Douglas–Peucker at `tolerance`.
fn simplify(line: &[[f64; 2]], tolerance: f64) -> Vec<usize> {
    fn rec(line: &[[f64; 2]], lo: usize, hi: usize, tolerance: f64, out: &mut Vec<usize>) {
        let s = [line[lo], line[hi]];
        let far = (lo + 1..hi)
            .map(|k| (to_segment(line[k], &s), k))
            .max_by(|a, b| a.0.total_cmp(&b.0));
        if let Some((d, k)) = far {
            if d > tolerance {
                rec(line, lo, k, tolerance, out);
                out.push(k);
                rec(line, k, hi, tolerance, out);
            }
        }
    }
    if line.len() < 3 {
        return (0..line.len()).collect();
    }
    let mut out = vec![0];
    rec(line, 0, line.len() - 1, tolerance, &mut out);
    out.push(line.len() - 1);
    out
}

impl Skeleton {
    /// Degree-2 nodes whose two chains go on straight (a junction whose spur was pruned, on a
    /// straight bar) are no nodes of the part: merged away.
    fn merge_straight_through(&mut self) {
        loop {
            let straight = (0..self.nodes.len()).find(|&k| {
                let around: Vec<usize> = self
                    .edges
                    .iter()
                    .filter_map(|e| match e {
                        [a, b] if *a == k => Some(*b),
                        [a, b] if *b == k => Some(*a),
                        _ => None,
                    })
                    .collect();
                let [x, y] = around[..] else {
                    return false;
                };
                let cos = turn_cos(
                    self.nodes[x].position,
                    self.nodes[k].position,
                    self.nodes[y].position,
                );
                x != y && cos > std::f64::consts::FRAC_1_SQRT_2
            });
            let Some(k) = straight else {
                return;
            };
            let ends: Vec<usize> = self
                .edges
                .iter()
                .filter(|e| e.contains(&k))
                .map(|e| if e[0] == k { e[1] } else { e[0] })
                .collect();
            self.edges.retain(|e| !e.contains(&k));
            self.edges
                .push([ends[0].min(ends[1]), ends[0].max(ends[1])]);
            self.nodes.remove(k);
            for e in &mut self.edges {
                for v in e.iter_mut() {
                    if *v > k {
                        *v -= 1;
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    /// Invariant: a mesh that is no part at all (a soup of random triangles, open, crossing
    /// itself, some degenerate) gives a skeleton or an error, never a panic, and every node it
    /// gives lies finite and inside the mesh's span (the sphere about its vertices' centre
    /// through the farthest, a cell of margin). Some soups give one.
    #[test]
    fn a_triangle_soup_gives_a_skeleton_or_an_error() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(41);
        let mut given = 0;
        for _ in 0..40 {
            let n = rng.random_range(1..60usize);
            let mut v = || -> [f64; 3] { std::array::from_fn(|_| rng.random_range(-0.3..0.3)) };
            let mesh = Mesh {
                vertices: (0..3 * n).map(|_| v()).collect(),
                triangles: (0..n as u32)
                    .map(|t| [3 * t, 3 * t + 1, 3 * t + 2])
                    .collect(),
            };
            if let Ok(s) = Skeleton::of_mesh(&mesh, SKELETON_CELL) {
                given += usize::from(!s.nodes.is_empty());
                // Inside the sphere about the vertices' centre through the farthest of them.
                let n = mesh.vertices.len() as f64;
                let centre: [f64; 3] =
                    std::array::from_fn(|k| mesh.vertices.iter().map(|v| v[k]).sum::<f64>() / n);
                let from = |p: [f64; 3]| {
                    let d: [f64; 3] = std::array::from_fn(|k| p[k] - centre[k]);
                    dot(d, d).sqrt()
                };
                let radius = mesh.vertices.iter().map(|&v| from(v)).fold(0.0, f64::max);
                for node in &s.nodes {
                    let p = s.point(node);
                    assert!(p.iter().all(|x| x.is_finite()), "{p:?}");
                    assert!(from(p) <= radius + SKELETON_CELL, "{p:?} beyond {radius}");
                }
            }
        }
        assert!(given > 0, "no soup gave a skeleton");
    }

    use super::*;
    use crate::workpiece::{workpiece, Family};

    /// The plan of a window with one bar each way: 4 corners (degree 2), 4 T-junctions and one
    /// cross (degree 3 and 4).
    #[test]
    fn a_window_plan_has_its_corners_junctions_and_cross() {
        let (w, h, m) = (1.0, 0.8, 0.06);
        let rects = [
            Rect::new(0.0, 0.0, w, m),
            Rect::new(0.0, h - m, w, h),
            Rect::new(0.0, 0.0, m, h),
            Rect::new(w - m, 0.0, w, h),
            Rect::new(0.47, 0.0, 0.53, h),
            Rect::new(0.0, 0.37, w, 0.43),
        ];
        let s = Skeleton::of_bars(&rects);
        assert_eq!(s.counts(), [4, 5], "{s:?}");
        let mut degrees: Vec<usize> = s.nodes.iter().map(|n| n.degree).collect();
        degrees.sort_unstable();
        assert_eq!(degrees, [2, 2, 2, 2, 3, 3, 3, 3, 4]);
        let [edge, crossing] = s.distances([0.5, 0.4]);
        assert!(crossing.is_some_and(|d| d < 1e-9));
        assert!(edge.is_some_and(|d| d > 0.3));
    }

    fn degrees(s: &Skeleton) -> Vec<usize> {
        let mut d: Vec<usize> = s.nodes.iter().map(|n| n.degree).collect();
        d.sort_unstable();
        d
    }

    /// Each of `plan`'s nodes (moved by `to`) has a node of the mesh's skeleton of the same
    /// kind within `within` metres (`[edge, crossing]` nodes), and the degrees agree node for
    /// node.
    fn agree(
        plan: &Skeleton,
        mesh: &Skeleton,
        to: impl Fn([f64; 3]) -> [f64; 3],
        within: [f64; 2],
        what: &str,
    ) {
        assert_eq!(degrees(mesh), degrees(plan), "{what}: {mesh:?} vs {plan:?}");
        assert_eq!(mesh.edges.len(), plan.edges.len(), "{what}");
        for n in &plan.nodes {
            let near = mesh
                .nodes
                .iter()
                .filter(|m| m.kind() == n.kind())
                .map(|m| distance(m.position, mesh.plan.coordinates(to(plan.point(n)))))
                .fold(f64::INFINITY, f64::min);
            let within = within[usize::from(n.kind() == NodeKind::Crossing)];
            assert!(near < within, "{what}: node {n:?} {near} m from the mesh's");
        }
    }

    /// Invariant: for every rectilinear family, the skeleton from the mesh alone (2 mm raster)
    /// is the generator's plan: the same degrees node for node, the same edge count, each node
    /// within 5 mm. 20 parts per family.
    #[test]
    fn the_mesh_skeleton_equals_the_generators_plan() {
        for family in [
            Family::Lshape,
            Family::Ushape,
            Family::Tshape,
            Family::Window,
        ] {
            for seed in 0..20 {
                let part = workpiece(family, seed);
                let mesh = Skeleton::of_mesh(&part.mesh, 0.002).unwrap();
                agree(
                    &part.skeleton,
                    &mesh,
                    |p| p,
                    [0.005; 2],
                    &format!("{family:?} seed {seed}"),
                );
            }
        }
    }

    /// Invariant: a part of any family with bars, in any pose (a rotation drawn uniformly from
    /// SO(3), Shoemake's method, and a translation of up to 2 m: a wall, a ceiling, another
    /// heading, as an imported file may hold it), has its plan's skeleton moved with it: the
    /// same degrees node for node, the same edge count, each node within 5 mm of the moved
    /// plan's. 15 parts per family.
    #[test]
    fn a_part_in_any_pose_keeps_its_skeleton() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(19);
        for family in [
            Family::Lshape,
            Family::Ushape,
            Family::Tshape,
            Family::Window,
        ] {
            for seed in 0..15 {
                let part = workpiece(family, 300 + seed);
                let [u1, u2, u3]: [f64; 3] = std::array::from_fn(|_| rng.random());
                let tau = std::f64::consts::TAU;
                let q = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
                    (1.0 - u1).sqrt() * (tau * u2).sin(),
                    (1.0 - u1).sqrt() * (tau * u2).cos(),
                    u1.sqrt() * (tau * u3).sin(),
                    u1.sqrt() * (tau * u3).cos(),
                ));
                let shift: [f64; 3] = std::array::from_fn(|_| rng.random_range(-2.0..2.0));
                let pose = |p: [f64; 3]| {
                    let r = q * nalgebra::Vector3::from(p);
                    [r.x + shift[0], r.y + shift[1], r.z + shift[2]]
                };
                let what = format!("{family:?} seed {} at {q:?} + {shift:?}", 300 + seed);
                agrees_moved(&part, pose, &what);
            }
        }
    }

    /// The skeleton of `part`'s mesh moved by `pose` agrees with its plan's moved alike, each
    /// node within 5 mm.
    fn agrees_moved(
        part: &crate::workpiece::Workpiece,
        pose: impl Fn([f64; 3]) -> [f64; 3],
        what: &str,
    ) {
        let mut mesh = part.mesh.clone();
        for v in &mut mesh.vertices {
            *v = pose(*v);
        }
        let skeleton = Skeleton::of_mesh(&mesh, 0.002).unwrap();
        agree(&part.skeleton, &skeleton, pose, [0.005; 2], what);
    }

    /// Invariant: a window as an imported file might hold it, standing upright (depth along
    /// y, the plan in x and z), has the same skeleton.
    #[test]
    fn an_upright_window_has_the_same_skeleton() {
        for seed in 0..8u64 {
            let part = workpiece(Family::Window, 100 + seed);
            agrees_moved(&part, |p| [p[0], p[2], p[1]], &format!("seed {seed}"));
        }
    }

    /// Invariant: a window's strokes run along its bars, so every node of its skeleton has a
    /// waypoint within 1.5 mm in plan (the path's 2 mm spacing), by the proximity tags; a
    /// freeform part, with no skeleton, tags every waypoint infinitely far.
    #[test]
    fn every_window_node_has_a_waypoint_on_it() {
        for seed in 0..10 {
            let part = workpiece(Family::Window, seed);
            let path = part.path();
            let points = path.iter().map(|w| w.position.map(f64::from).into());
            let tags = part.skeleton.proximity(points);
            assert_eq!(tags.len(), path.len());
            for kind in [0, 1] {
                let present = part.skeleton.counts()[kind] > 0;
                let nearest = tags.iter().map(|t| t[kind]).fold(f32::INFINITY, f32::min);
                assert_eq!(
                    nearest < 0.0015,
                    present,
                    "seed {seed}, kind {kind}: {nearest}"
                );
            }
            // Each node in turn: the waypoint nearest it.
            for n in &part.skeleton.nodes {
                let near = path
                    .iter()
                    .map(|w| distance([w.position.x as f64, w.position.y as f64], n.position))
                    .fold(f64::INFINITY, f64::min);
                assert!(
                    near < 0.0015,
                    "seed {seed}: {n:?} is {near} m from the path"
                );
            }
        }
        let free = workpiece(Family::Freeform, 3);
        let tags = free
            .skeleton
            .proximity(free.path().iter().map(|w| w.position.map(f64::from).into()));
        assert!(tags
            .iter()
            .all(|t| t[0].is_infinite() && t[1].is_infinite()));
    }

    #[test]
    fn a_mesh_too_small_or_empty_is_refused() {
        assert_eq!(
            Skeleton::of_mesh(&Mesh::default(), 0.002),
            Err(SkeletonError::Empty)
        );
        let part = workpiece(Family::Lshape, 0);
        assert!(matches!(
            Skeleton::of_mesh(&part.mesh, 0.2),
            Err(SkeletonError::Small(..))
        ));
    }
}
