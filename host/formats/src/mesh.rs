//! Triangle meshes: OBJ, STL and PLY in (through `tobj`, `stl_io` and `ply-rs-bw`), OBJ out.
//! Metres.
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

/// The mesh file extensions knack reads.
pub const MESH_EXTENSIONS: [&str; 3] = ["obj", "stl", "ply"];

/// Whether `file` is named as a mesh knack reads (`.obj`, `.stl` or `.ply`, any case).
pub fn is_mesh_file(file: &Path) -> bool {
    file.extension()
        .is_some_and(|e| MESH_EXTENSIONS.contains(&e.to_string_lossy().to_lowercase().as_str()))
}

/// Reads an OBJ, STL or PLY mesh, by extension; its numbers are metres.
pub fn read_mesh(file: &Path) -> Result<Mesh, FileError> {
    read_mesh_scaled(file, 1.0)
}

/// Reads an OBJ, STL or PLY mesh whose numbers are in a unit of `metres_per_unit` metres
/// (0.001: millimetres), in metres; the checks apply to the metres.
pub fn read_mesh_scaled(file: &Path, metres_per_unit: f64) -> Result<Mesh, FileError> {
    let ext = file.extension().map(|e| e.to_string_lossy().to_lowercase());
    let mut mesh = match ext.as_deref() {
        Some("obj") => read_obj(file),
        Some("stl") => read_stl(file),
        Some("ply") => read_ply(file),
        _ => Err(FileError::unusable(
            file,
            "expected a .obj, .stl or .ply mesh",
        )),
    }?;
    if metres_per_unit != 1.0 {
        let scale = |v: &mut [f64; 3]| *v = v.map(|c| c * metres_per_unit);
        mesh.vertices.iter_mut().for_each(scale);
    }
    mesh.checked(file)
}

/// Reads a PLY mesh (ASCII or binary): the `vertex` element's `x`, `y`, `z` and the `face`
/// element's index list (`vertex_indices` or `vertex_index`), polygons split into fans. Other
/// elements and properties (normals, colours, edges) are skipped.
fn read_ply(file: &Path) -> Result<Mesh, FileError> {
    use ply_rs_bw::parser::{Parser, Reader};
    let bad = |e: ply_rs_bw::parser::ParseError| {
        let why = crate::json::cut(&e.to_string());
        FileError::unusable(file, format!("not a readable PLY mesh: {why}"))
    };
    let mut reader = Reader::new(BufReader::new(open_regular(file)?));
    let header = Parser::<ply::Skip>::new()
        .read_header(&mut reader)
        .map_err(bad)?;
    let mut mesh = Mesh::default();
    for element in header.elements.values() {
        match element.name.as_str() {
            "vertex" => {
                let vertices = Parser::<ply::Vertex>::new()
                    .read_payload_for_element(&mut reader, element, &header)
                    .map_err(bad)?;
                mesh.vertices.extend(vertices.iter().map(|v| v.0));
            }
            "face" => {
                let faces = Parser::<ply::Face>::new()
                    .read_payload_for_element(&mut reader, element, &header)
                    .map_err(bad)?;
                for (k, f) in faces.iter().enumerate() {
                    let Some((&first, rest)) = f.0.split_first() else {
                        return Err(FileError::unusable(
                            file,
                            format!("face {} has no vertices", k + 1),
                        ));
                    };
                    mesh.triangles
                        .extend(rest.windows(2).map(|w| [first, w[0], w[1]]));
                }
            }
            _ => {
                Parser::<ply::Skip>::new()
                    .read_payload_for_element(&mut reader, element, &header)
                    .map_err(bad)?;
            }
        }
    }
    Ok(mesh)
}

/// The PLY elements knack reads, as `ply-rs-bw` fills them.
mod ply {
    use ply_rs_bw::ply::{PropertyAccess, PropertyAccessResult};

    /// A vertex's position; NaN until its property is read, so a missing coordinate is refused.
    pub struct Vertex(pub [f64; 3]);

    impl Vertex {
        fn set(&mut self, name: &str, value: f64) -> PropertyAccessResult {
            match name {
                "x" => self.0[0] = value,
                "y" => self.0[1] = value,
                "z" => self.0[2] = value,
                _ => return PropertyAccessResult::Ignored,
            }
            PropertyAccessResult::Set
        }
    }

    impl PropertyAccess for Vertex {
        fn new() -> Self {
            Self([f64::NAN; 3])
        }
        fn set_float(&mut self, name: &str, value: f32) -> PropertyAccessResult {
            self.set(name, f64::from(value))
        }
        fn set_double(&mut self, name: &str, value: f64) -> PropertyAccessResult {
            self.set(name, value)
        }
        fn set_int(&mut self, name: &str, value: i32) -> PropertyAccessResult {
            self.set(name, f64::from(value))
        }
        fn set_short(&mut self, name: &str, value: i16) -> PropertyAccessResult {
            self.set(name, f64::from(value))
        }
    }

    /// A face's vertex indices; a negative index becomes one past any mesh, so it is refused.
    pub struct Face(pub Vec<u32>);

    impl Face {
        fn set(&mut self, name: &str, indices: Vec<u32>) -> PropertyAccessResult {
            match name {
                "vertex_indices" | "vertex_index" => self.0 = indices,
                _ => return PropertyAccessResult::Ignored,
            }
            PropertyAccessResult::Set
        }
    }

    impl PropertyAccess for Face {
        fn new() -> Self {
            Self(Vec::new())
        }
        fn set_list_int(&mut self, name: &str, value: Vec<i32>) -> PropertyAccessResult {
            let indices = value.iter().map(|&i| u32::try_from(i).unwrap_or(u32::MAX));
            self.set(name, indices.collect())
        }
        fn set_list_uint(&mut self, name: &str, value: Vec<u32>) -> PropertyAccessResult {
            self.set(name, value)
        }
        fn set_list_ushort(&mut self, name: &str, value: Vec<u16>) -> PropertyAccessResult {
            self.set(name, value.into_iter().map(u32::from).collect())
        }
        fn set_list_uchar(&mut self, name: &str, value: Vec<u8>) -> PropertyAccessResult {
            self.set(name, value.into_iter().map(u32::from).collect())
        }
    }

    /// An element knack does not use: every property is read and dropped.
    pub struct Skip;

    impl PropertyAccess for Skip {
        fn new() -> Self {
            Self
        }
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
    Ok(mesh)
}

fn read_stl(file: &Path) -> Result<Mesh, FileError> {
    let mut f = open_regular(file)?;
    let stl = stl_io::read_stl(&mut f)
        .map_err(|e| FileError::unusable(file, format!("not a readable STL mesh: {e}")))?;
    Ok(Mesh {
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
    })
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
