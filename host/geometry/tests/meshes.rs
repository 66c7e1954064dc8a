//! Meshes through real files: OBJ written and read back, STL read (through stl_io), and a
//! truncated or foreign file refused with the file named.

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
    let txt = dir.path().join("part.ply");
    std::fs::write(&txt, "ply\n").unwrap();
    assert!(read_mesh(&txt)
        .unwrap_err()
        .to_string()
        .contains("expected a .obj or .stl mesh"));
}
