//! A rectilinear plan (a union of axis-aligned rectangles) extruded into a watertight mesh.
//!
//! The rectangles' edges cut the plane into a grid; a cell is solid when its centre lies in any
//! rectangle. Solid cells give the top and bottom faces; a wall stands on every cell edge that
//! separates solid from empty. All faces share the grid's vertices, so the mesh is closed.

use knack_formats::Mesh;
use std::collections::HashMap;

/// An axis-aligned rectangle [x0, x1] × [y0, y1], metres.
#[derive(Clone, Copy, Debug)]
pub struct Rect {
    pub x0: f64,
    pub y0: f64,
    pub x1: f64,
    pub y1: f64,
}

impl Rect {
    pub fn new(x0: f64, y0: f64, x1: f64, y1: f64) -> Self {
        Self {
            x0: x0.min(x1),
            y0: y0.min(y1),
            x1: x0.max(x1),
            y1: y0.max(y1),
        }
    }

    fn contains(&self, x: f64, y: f64) -> bool {
        x > self.x0 && x < self.x1 && y > self.y0 && y < self.y1
    }
}

/// The solid `rects` from z = 0 to z = `height`, as a closed triangle mesh.
pub fn extrude(rects: &[Rect], height: f64) -> Mesh {
    let breaks = |f: &dyn Fn(&Rect) -> [f64; 2]| {
        let mut v: Vec<f64> = rects.iter().flat_map(f).collect();
        v.sort_by(f64::total_cmp);
        v.dedup_by(|a, b| (*a - *b).abs() < 1e-12);
        v
    };
    let xs = breaks(&|r| [r.x0, r.x1]);
    let ys = breaks(&|r| [r.y0, r.y1]);
    let (nx, ny) = (xs.len().saturating_sub(1), ys.len().saturating_sub(1));
    let solid = |i: isize, j: isize| -> bool {
        if i < 0 || j < 0 || i as usize >= nx || j as usize >= ny {
            return false;
        }
        let (i, j) = (i as usize, j as usize);
        let cx = 0.5 * (xs[i] + xs[i + 1]);
        let cy = 0.5 * (ys[j] + ys[j + 1]);
        rects.iter().any(|r| r.contains(cx, cy))
    };
    let mut mesh = Mesh::default();
    let mut index: HashMap<(usize, usize, usize), u32> = HashMap::new();
    let mut vertex = |mesh: &mut Mesh, i: usize, j: usize, k: usize| -> u32 {
        *index.entry((i, j, k)).or_insert_with(|| {
            mesh.vertices
                .push([xs[i], ys[j], if k == 1 { height } else { 0.0 }]);
            (mesh.vertices.len() - 1) as u32
        })
    };
    // Quads as two triangles, wound counter-clockwise seen from outside.
    let mut quad = |mesh: &mut Mesh, c: [(usize, usize, usize); 4]| {
        let v = c.map(|(i, j, k)| vertex(mesh, i, j, k));
        mesh.triangles.push([v[0], v[1], v[2]]);
        mesh.triangles.push([v[0], v[2], v[3]]);
    };
    for i in 0..nx {
        for j in 0..ny {
            let (si, sj) = (i as isize, j as isize);
            if !solid(si, sj) {
                continue;
            }
            quad(
                &mut mesh,
                [(i, j, 1), (i + 1, j, 1), (i + 1, j + 1, 1), (i, j + 1, 1)],
            );
            quad(
                &mut mesh,
                [(i, j, 0), (i, j + 1, 0), (i + 1, j + 1, 0), (i + 1, j, 0)],
            );
            if !solid(si, sj - 1) {
                quad(
                    &mut mesh,
                    [(i, j, 0), (i + 1, j, 0), (i + 1, j, 1), (i, j, 1)],
                );
            }
            if !solid(si, sj + 1) {
                quad(
                    &mut mesh,
                    [
                        (i + 1, j + 1, 0),
                        (i, j + 1, 0),
                        (i, j + 1, 1),
                        (i + 1, j + 1, 1),
                    ],
                );
            }
            if !solid(si - 1, sj) {
                quad(
                    &mut mesh,
                    [(i, j + 1, 0), (i, j, 0), (i, j, 1), (i, j + 1, 1)],
                );
            }
            if !solid(si + 1, sj) {
                quad(
                    &mut mesh,
                    [
                        (i + 1, j, 0),
                        (i + 1, j + 1, 0),
                        (i + 1, j + 1, 1),
                        (i + 1, j, 1),
                    ],
                );
            }
        }
    }
    mesh
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_l_plan_extrudes_to_a_closed_mesh_of_the_right_area() {
        let rects = [Rect::new(0.0, 0.0, 0.5, 0.1), Rect::new(0.0, 0.0, 0.1, 0.3)];
        let mesh = extrude(&rects, 0.05);
        let plan_area = 0.5 * 0.1 + 0.1 * 0.2;
        let perimeter = 2.0 * (0.5 + 0.3);
        let expected = 2.0 * plan_area + perimeter * 0.05;
        assert!(
            (mesh.area() - expected).abs() < 1e-12,
            "{} vs {expected}",
            mesh.area()
        );
        // Closed: every edge is shared by exactly two triangles, in opposite directions.
        let mut edges = HashMap::new();
        for t in &mesh.triangles {
            for k in 0..3 {
                *edges.entry((t[k], t[(k + 1) % 3])).or_insert(0) += 1;
            }
        }
        for (&(a, b), &n) in &edges {
            assert_eq!(n, 1);
            assert_eq!(edges.get(&(b, a)), Some(&1), "edge {a}-{b} has no twin");
        }
    }
}
