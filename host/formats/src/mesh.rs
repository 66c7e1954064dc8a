//! Triangle meshes: OBJ and STL in (through `tobj` and `stl_io`), OBJ out. Metres.
//!
//! An OBJ's material libraries (`mtllib`) are never opened: knack uses the geometry only, and
//! a mesh file must not make knack read other files.

use crate::{open_regular, output, FileError};
use std::io::BufReader;
use std::path::Path;

/// An indexed triangle mesh, metres.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Mesh {
    pub vertices: Vec<[f64; 3]>,
    pub triangles: Vec<[u32; 3]>,
}

impl Mesh {
    /// Total surface area, m².
    pub fn area(&self) -> f64 {
        (0..self.triangles.len())
            .map(|i| self.triangle_area(i))
            .sum()
    }

    /// Corners of triangle `i`.
    pub fn corners(&self, i: usize) -> [[f64; 3]; 3] {
        let t = self.triangles.get(i).copied().unwrap_or([0; 3]);
        t.map(|v| self.vertices.get(v as usize).copied().unwrap_or([0.0; 3]))
    }

    /// Area of triangle `i`, m².
    pub fn triangle_area(&self, i: usize) -> f64 {
        let [a, b, c] = self.corners(i);
        let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
        let v = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
        let n = [
            u[1] * v[2] - u[2] * v[1],
            u[2] * v[0] - u[0] * v[2],
            u[0] * v[1] - u[1] * v[0],
        ];
        0.5 * (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt()
    }

    fn checked(self, file: &Path) -> Result<Mesh, FileError> {
        let bad = |what: String| FileError::unusable(file, what);
        if self.triangles.is_empty() {
            return Err(bad("no triangles".into()));
        }
        if let Some(v) = self
            .vertices
            .iter()
            .position(|v| v.iter().any(|c| !c.is_finite()))
        {
            return Err(bad(format!("vertex {} is not finite", v + 1)));
        }
        let reach = f64::from(knack_core::MAX_COORDINATE_M);
        if let Some(v) = self
            .vertices
            .iter()
            .position(|v| v.iter().any(|c| c.abs() > reach))
        {
            return Err(bad(format!(
                "vertex {}: a coordinate beyond ±{reach} m (meshes are read in metres)",
                v + 1
            )));
        }
        let n = self.vertices.len() as u32;
        if let Some(t) = self
            .triangles
            .iter()
            .position(|t| t.iter().any(|&i| i >= n))
        {
            return Err(bad(format!(
                "face {} refers to a vertex that does not exist",
                t + 1
            )));
        }
        Ok(self)
    }
}

/// Reads an OBJ or STL mesh, by extension.
pub fn read_mesh(file: &Path) -> Result<Mesh, FileError> {
    let ext = file.extension().map(|e| e.to_string_lossy().to_lowercase());
    match ext.as_deref() {
        Some("obj") => read_obj(file),
        Some("stl") => read_stl(file),
        _ => Err(FileError::unusable(file, "expected a .obj or .stl mesh")),
    }
}

fn read_obj(file: &Path) -> Result<Mesh, FileError> {
    let options = tobj::LoadOptions {
        triangulate: true,
        single_index: true,
        ..Default::default()
    };
    let mut reader = BufReader::new(open_regular(file)?);
    let no_materials = |_: &Path| Ok((Vec::new(), Default::default()));
    let (models, _) = tobj::load_obj_buf(&mut reader, &options, no_materials)
        .map_err(|e| FileError::unusable(file, format!("not a readable OBJ mesh: {e}")))?;
    let mut mesh = Mesh::default();
    for m in models {
        let base = mesh.vertices.len() as u32;
        mesh.vertices.extend(
            m.mesh
                .positions
                .chunks_exact(3)
                .map(|p| [p[0], p[1], p[2]].map(f64::from)),
        );
        mesh.triangles.extend(
            m.mesh
                .indices
                .chunks_exact(3)
                .map(|t| [base + t[0], base + t[1], base + t[2]]),
        );
    }
    mesh.checked(file)
}

fn read_stl(file: &Path) -> Result<Mesh, FileError> {
    let mut f = open_regular(file)?;
    let stl = stl_io::read_stl(&mut f)
        .map_err(|e| FileError::unusable(file, format!("not a readable STL mesh: {e}")))?;
    let mesh = Mesh {
        vertices: stl
            .vertices
            .iter()
            .map(|v| [v[0], v[1], v[2]].map(f64::from))
            .collect(),
        triangles: stl
            .faces
            .iter()
            .map(|f| f.vertices.map(|i| i as u32))
            .collect(),
    };
    mesh.checked(file)
}

/// Writes an OBJ mesh (vertices and triangular faces).
pub fn write_obj(file: &Path, mesh: &Mesh) -> Result<(), FileError> {
    output::write_to(file, |w| {
        writeln!(
            w,
            "# knack workpiece: {} vertices, {} triangles, metres",
            mesh.vertices.len(),
            mesh.triangles.len()
        )?;
        for v in &mesh.vertices {
            writeln!(w, "v {} {} {}", v[0], v[1], v[2])?;
        }
        for t in &mesh.triangles {
            writeln!(w, "f {} {} {}", t[0] + 1, t[1] + 1, t[2] + 1)?;
        }
        Ok(())
    })
}
