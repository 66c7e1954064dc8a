//! Meshes through real files: OBJ written and read back, STL read (through stl_io), PLY read in
//! every encoding, and a truncated, foreign or hostile file refused with the file named.

use knack_formats::{read_mesh, write_obj};
use knack_geometry::{workpiece, Family};

#[test]
fn obj_round_trips_and_stl_reads() {
    let dir = tempfile::tempdir().unwrap();
    let part = workpiece(Family::Tshape, 4);
    let obj = dir.path().join("part.obj");
    write_obj(&obj, &part.mesh).unwrap();
    let back = read_mesh(&obj).unwrap();
    assert_eq!(back.triangles.len(), part.mesh.triangles.len());
    assert!((back.area() - part.mesh.area()).abs() < 1e-6 * part.mesh.area());

    let stl = dir.path().join("part.stl");
    let triangles: Vec<stl_io::Triangle> = (0..part.mesh.triangles.len())
        .map(|i| {
            let c = part
                .mesh
                .corners(i)
                .map(|v| stl_io::Vertex::new(v.map(|x| x as f32)));
            stl_io::Triangle {
                normal: stl_io::Normal::new([0.0, 0.0, 1.0]),
                vertices: c,
            }
        })
        .collect();
    stl_io::write_stl(&mut std::fs::File::create(&stl).unwrap(), triangles.iter()).unwrap();
    let from_stl = read_mesh(&stl).unwrap();
    assert_eq!(from_stl.triangles.len(), part.mesh.triangles.len());
    assert!((from_stl.area() - part.mesh.area()).abs() < 1e-5 * part.mesh.area());
}

#[test]
fn broken_meshes_are_refused_with_the_file_named() {
    let dir = tempfile::tempdir().unwrap();
    let stl = dir.path().join("cut.stl");
    std::fs::write(&stl, [0u8; 90]).unwrap();
    let e = read_mesh(&stl).unwrap_err().to_string();
    assert!(e.contains("cut.stl"), "{e}");
    let obj = dir.path().join("empty.obj");
    std::fs::write(&obj, "# nothing\n").unwrap();
    assert!(read_mesh(&obj)
        .unwrap_err()
        .to_string()
        .contains("empty.obj: no triangles"));
    let txt = dir.path().join("part.3mf");
    std::fs::write(&txt, "PK\n").unwrap();
    assert!(read_mesh(&txt)
        .unwrap_err()
        .to_string()
        .contains("expected a .obj, .stl or .ply mesh"));
}

/// A PLY file of `mesh` as other tools write one: per-vertex normals and colours beside the
/// position, a face list, and an element knack does not use after it; ASCII or binary in either
/// byte order, positions as float or double.
fn ply_bytes(mesh: &knack_formats::Mesh, format: &str, double: bool) -> Vec<u8> {
    let scalar = if double { "double" } else { "float" };
    let mut out = format!(
        "ply\nformat {format} 1.0\ncomment written as a scanner would\nelement vertex {}\n\
         property {scalar} x\nproperty {scalar} y\nproperty {scalar} z\nproperty float nx\n\
         property float ny\nproperty float nz\nproperty uchar red\nelement face {}\n\
         property list uchar int vertex_indices\nelement edge 1\nproperty int vertex1\n\
         property int vertex2\nend_header\n",
        mesh.vertices.len(),
        mesh.triangles.len()
    )
    .into_bytes();
    let big = format == "binary_big_endian";
    let num = |out: &mut Vec<u8>, x: f64, as_double: bool| match (format, as_double) {
        ("ascii", _) => out.extend(format!("{x} ").bytes()),
        (_, true) if big => out.extend(x.to_be_bytes()),
        (_, true) => out.extend(x.to_le_bytes()),
        _ if big => out.extend((x as f32).to_be_bytes()),
        _ => out.extend((x as f32).to_le_bytes()),
    };
    for v in &mesh.vertices {
        v.iter().for_each(|&c| num(&mut out, c, double));
        [0.0, 0.0, 1.0]
            .iter()
            .for_each(|&n| num(&mut out, n, false));
        match format {
            "ascii" => out.extend(b"200\n"),
            _ => out.push(200),
        }
    }
    let int = |out: &mut Vec<u8>, i: u32| match format {
        "ascii" => out.extend(format!(" {i}").bytes()),
        _ if big => out.extend((i as i32).to_be_bytes()),
        _ => out.extend((i as i32).to_le_bytes()),
    };
    for t in &mesh.triangles {
        match format {
            "ascii" => out.push(b'3'),
            _ => out.push(3),
        }
        t.iter().for_each(|&i| int(&mut out, i));
        if format == "ascii" {
            out.push(b'\n');
        }
    }
    int(&mut out, 0);
    int(&mut out, 1);
    out
}

#[test]
fn ply_reads_in_every_encoding_and_bad_ply_is_refused() {
    // Invariant: a workpiece written as PLY (ASCII, binary little- and big-endian, float or
    // double positions, with normals, colours and an extra element) reads back to the same
    // triangles and area; a polygon face is split into a fan; a damaged or hostile PLY (a
    // missing coordinate, an index past the vertices, a cut, a header claiming 10^12 vertices)
    // is refused with the file named, never a panic or an abort.
    let dir = tempfile::tempdir().unwrap();
    let part = workpiece(Family::Window, 2);
    for (format, double) in [
        ("ascii", false),
        ("binary_little_endian", false),
        ("binary_big_endian", true),
    ] {
        let file = dir.path().join(format!("part-{format}.PLY"));
        std::fs::write(&file, ply_bytes(&part.mesh, format, double)).unwrap();
        let back = read_mesh(&file).unwrap_or_else(|e| panic!("{format}: {e}"));
        assert_eq!(back.triangles, part.mesh.triangles, "{format}");
        let tolerance = if double { 1e-12 } else { 1e-5 };
        assert!(
            (back.area() - part.mesh.area()).abs() < tolerance * part.mesh.area(),
            "{format}"
        );
    }
    let quad = dir.path().join("quad.ply");
    std::fs::write(
        &quad,
        "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\n\
         property float z\nelement face 1\nproperty list uchar uint vertex_index\nend_header\n\
         0 0 0\n2 0 0\n2 1 0\n0 1 0\n4 0 1 2 3\n",
    )
    .unwrap();
    let q = read_mesh(&quad).unwrap();
    assert_eq!(q.triangles, [[0, 1, 2], [0, 2, 3]]);
    assert!((q.area() - 2.0).abs() < 1e-12);

    let text = String::from_utf8(ply_bytes(&part.mesh, "ascii", false)).unwrap();
    let no_z = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n\
                element face 1\nproperty list uchar int vertex_indices\nend_header\n\
                0 0\n1 0\n0 1\n3 0 1 2\n"
        .to_string();
    let past = text.replacen("\n3 0 ", "\n3 999999 ", 1);
    let huge = text.replacen(
        &format!("element vertex {}", part.mesh.vertices.len()),
        "element vertex 1000000000000",
        1,
    );
    let binary = ply_bytes(&part.mesh, "binary_little_endian", false);
    let cut = binary[..binary.len() / 2].to_vec();
    for (name, bytes, why) in [
        ("no_z.ply", no_z.into_bytes(), "vertex 1 is not finite"),
        (
            "past.ply",
            past.into_bytes(),
            "refers to a vertex that does not exist",
        ),
        ("huge.ply", huge.into_bytes(), "not a readable PLY mesh"),
        ("cut.ply", cut, "not a readable PLY mesh"),
    ] {
        let file = dir.path().join(name);
        std::fs::write(&file, bytes).unwrap();
        let e = read_mesh(&file).expect_err(name).to_string();
        assert!(e.contains(name) && e.contains(why), "{name}: {e}");
    }
}
