//! `knack generate --from DIR`: a data set on a folder of the user's own parts.
//!
//! Invariants: the files are byte-identical for any thread count; every demonstration asked
//! for is written, on the parts named in the manifest with the digests of their files; the rule
//! labels lie in the ranges the rules are drawn from; a folder that cannot be used is refused
//! before anything is written, naming the file at fault.

use knack_core::Fnv64;
use knack_formats::{output, path_csv, write_obj, Mesh};
use knack_geometry::{workpiece, Family, Units};
use knack_learning::dataset::{generate_from, read_parts, read_split, PartsSpec};
use std::path::Path;

const FILES: [&str; 4] = ["train.npz", "val.npz", "test.npz", "manifest.json"];

/// An ASCII STL of `mesh`, as CAD tools export it.
fn write_stl(file: &Path, mesh: &Mesh) {
    let mut text = String::from("solid part\n");
    for t in &mesh.triangles {
        text += "facet normal 0 0 0\nouter loop\n";
        for v in t {
            let [x, y, z] = mesh.vertices[*v as usize];
            text += &format!("vertex {x} {y} {z}\n");
        }
        text += "endloop\nendfacet\n";
    }
    text += "endsolid part\n";
    std::fs::write(file, text).unwrap();
}

/// An ASCII PLY of `mesh`, as MeshLab and Blender export it (with vertex normals).
fn write_ply(file: &Path, mesh: &Mesh) {
    let mut text = format!(
        "ply\nformat ascii 1.0\nelement vertex {}\nproperty float x\nproperty float y\n\
         property float z\nproperty float nx\nproperty float ny\nproperty float nz\n\
         element face {}\nproperty list uchar int vertex_indices\nend_header\n",
        mesh.vertices.len(),
        mesh.triangles.len()
    );
    for [x, y, z] in &mesh.vertices {
        text += &format!("{x} {y} {z} 0 0 1\n");
    }
    for [a, b, c] in &mesh.triangles {
        text += &format!("3 {a} {b} {c}\n");
    }
    std::fs::write(file, text).unwrap();
}

/// Writes a part of `family` as `mesh` and `path` (planned, or with its true classes).
fn write_part(family: Family, seed: u64, mesh: &Path, path: &Path, with_classes: bool) {
    let part = workpiece(family, seed);
    std::fs::create_dir_all(mesh.parent().unwrap()).unwrap();
    match mesh.extension().and_then(|e| e.to_str()) {
        Some("stl") => write_stl(mesh, &part.mesh),
        Some("ply") => write_ply(mesh, &part.mesh),
        _ => write_obj(mesh, &part.mesh).unwrap(),
    }
    let planned = part.path();
    if with_classes {
        let tagged: Vec<_> = planned
            .iter()
            .map(|w| w.with_segment(w.segment.unwrap()))
            .collect();
        output::write_to(path, |w| path_csv::write_tagged(w, &tagged)).unwrap();
    } else {
        output::write_to(path, |w| path_csv::write_planned(w, &planned)).unwrap();
    }
}

/// Four parts of four families, in both layouts, with files beside them that are not parts.
fn parts_folder(dir: &Path) {
    write_part(
        Family::Lshape,
        1,
        &dir.join("a_lshape.obj"),
        &dir.join("a_lshape.csv"),
        false,
    );
    let b = dir.join("b_window");
    write_part(
        Family::Window,
        2,
        &b.join("part.obj"),
        &b.join("path.csv"),
        true,
    );
    write_part(
        Family::Ushape,
        3,
        &dir.join("c_ushape.stl"),
        &dir.join("c_ushape.csv"),
        false,
    );
    let d = dir.join("d_tshape");
    write_part(
        Family::Tshape,
        4,
        &d.join("part.ply"),
        &d.join("path.csv"),
        false,
    );
    std::fs::write(dir.join("a_lshape.mtl"), "newmtl paint\n").unwrap();
    std::fs::write(dir.join("README.txt"), "my parts\n").unwrap();
    std::fs::create_dir_all(dir.join(".cache")).unwrap();
}

fn generate(parts: &Path, out: &Path, threads: usize) {
    let parts = read_parts(parts, None).unwrap();
    let spec = PartsSpec {
        parts: &parts,
        count: 22,
        seed: 5,
        demos_per_object: 3,
        recording: Default::default(),
        robot: knack_core::ControlParams::default(),
        vary_robot: false,
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| generate_from(&spec, out, &|_| {})).unwrap();
}

fn manifest(out: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(out.join("manifest.json")).unwrap()).unwrap()
}

fn fnv(file: &Path) -> String {
    let mut h = Fnv64::new();
    h.write(&std::fs::read(file).unwrap());
    format!("{:#018x}", h.finish())
}

#[test]
fn a_folder_of_parts_makes_the_same_files_on_one_and_two_threads() {
    let (parts, a, b) = (
        tempfile::tempdir().unwrap(),
        tempfile::tempdir().unwrap(),
        tempfile::tempdir().unwrap(),
    );
    parts_folder(parts.path());
    generate(parts.path(), a.path(), 1);
    generate(parts.path(), b.path(), 2);
    for name in FILES {
        let (x, y) = (
            std::fs::read(a.path().join(name)).unwrap(),
            std::fs::read(b.path().join(name)).unwrap(),
        );
        assert!(x == y, "{name} differs between 1 and 2 threads");
    }

    // 22 demonstrations at 3 an object: 8 objects (the last with 1), split 6 / 1 / 1.
    let splits = ["train", "val", "test"].map(|s| read_split(a.path(), s).unwrap());
    assert_eq!(
        splits.iter().map(|s| s.clouds.len()).collect::<Vec<_>>(),
        [6, 1, 1]
    );
    assert_eq!(splits.iter().map(|s| s.len()).sum::<usize>(), 22);
    for s in &splits {
        assert!(s.object.iter().all(|&o| o < s.clouds.len()));
        for (&[vc, oc, _], &[vv, ov, _, _]) in s.classes.iter().zip(&s.values) {
            // Velocity: none is 1.0, else U(0.1, 0.9) or U(1.1, 3.0); orientation: none is 0.0,
            // else ±U(0.1, 0.5) rad.
            assert!(vc < 3 && oc < 3, "classes {vc}, {oc}");
            assert!(
                if vc == 2 {
                    vv == 1.0
                } else {
                    (0.1..0.9).contains(&vv) || (1.1..3.0).contains(&vv)
                },
                "velocity {vv}"
            );
            assert!(
                if oc == 2 {
                    ov == 0.0
                } else {
                    (0.1..0.5).contains(&ov.abs())
                },
                "orientation {ov}"
            );
        }
    }

    let m = manifest(a.path());
    assert_eq!(m["spec"]["family"], "parts");
    assert_eq!(m["spec"]["count"], 22);
    let listed = m["source"]["parts"].as_array().unwrap();
    let names: Vec<&str> = listed.iter().map(|p| p["name"].as_str().unwrap()).collect();
    assert_eq!(
        names,
        ["a_lshape", "b_window", "c_ushape", "d_tshape"],
        "name order"
    );
    let files: Vec<&str> = listed.iter().map(|p| p["mesh"].as_str().unwrap()).collect();
    assert_eq!(
        files,
        [
            "a_lshape.obj",
            "b_window/part.obj",
            "c_ushape.stl",
            "d_tshape/part.ply"
        ]
    );
    for p in listed {
        for (file, key) in [("mesh", "mesh_fnv1a64"), ("path", "path_fnv1a64")] {
            let on_disk = parts.path().join(p[file].as_str().unwrap());
            assert_eq!(p[key], fnv(&on_disk), "{key} of {on_disk:?}");
        }
    }
    let classes: Vec<&str> = listed
        .iter()
        .map(|p| p["classes"].as_str().unwrap())
        .collect();
    assert_eq!(classes, ["segmented", "file", "segmented", "segmented"]);
    // Object i is part i mod 4: each part serves 2 of the 8 objects.
    let object_parts = &m["source"]["object_parts"];
    let mut served = [0; 4];
    for split in ["train", "val", "test"] {
        for p in object_parts[split].as_array().unwrap() {
            served[p.as_u64().unwrap() as usize] += 1;
        }
    }
    assert_eq!(served, [2, 2, 2, 2]);
}

#[test]
fn each_object_is_drawn_on_the_part_the_manifest_names() {
    // Invariant: an object's cloud and demonstrations depend only on its index and its part.
    // Folder `same` holds part a's files under all four names: the objects the manifest names
    // part 0 (a) are the same in both data sets, and every other object differs.
    let (parts, same) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let (x, y) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    parts_folder(parts.path());
    for name in ["a_lshape", "b_window", "c_ushape", "d_tshape"] {
        for ext in ["obj", "csv"] {
            let from = parts.path().join(format!("a_lshape.{ext}"));
            std::fs::copy(from, same.path().join(format!("{name}.{ext}"))).unwrap();
        }
    }
    generate(parts.path(), x.path(), 2);
    generate(same.path(), y.path(), 2);
    let object_parts = manifest(x.path())["source"]["object_parts"].clone();
    for split in ["train", "val", "test"] {
        let (a, b) = (
            read_split(x.path(), split).unwrap(),
            read_split(y.path(), split).unwrap(),
        );
        for (row, part) in object_parts[split].as_array().unwrap().iter().enumerate() {
            let same_cloud = a.clouds[row] == b.clouds[row];
            assert_eq!(
                same_cloud,
                part == 0,
                "{split} object {row} is on part {part}"
            );
        }
    }
}

/// The error reading `parts`, which must name `file` and say `what`; nothing is written.
fn refused(parts: &Path, file: &Path, what: &str) {
    let text = match read_parts(parts, None) {
        Ok(_) => panic!("{parts:?} was accepted"),
        Err(e) => e.to_string(),
    };
    assert!(
        text.contains(&*file.to_string_lossy()),
        "{text:?} names {file:?}"
    );
    assert!(text.contains(what), "{text:?} says {what:?}");
}

#[test]
fn a_mesh_without_its_path_and_a_path_without_its_mesh_are_refused_by_name() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    write_part(Family::Lshape, 1, &d.join("a.obj"), &d.join("a.csv"), false);
    write_part(Family::Window, 2, &d.join("b.obj"), &d.join("b.csv"), false);
    std::fs::remove_file(d.join("b.csv")).unwrap();
    refused(d, &d.join("b.obj"), "a mesh without its path: expected");
    std::fs::rename(d.join("b.obj"), d.join("b.txt")).unwrap();
    std::fs::copy(d.join("a.csv"), d.join("c.csv")).unwrap();
    refused(d, &d.join("c.csv"), "a path without its mesh");
    std::fs::remove_file(d.join("c.csv")).unwrap();

    let sub = d.join("e");
    write_part(
        Family::Ushape,
        3,
        &sub.join("part.obj"),
        &sub.join("path.csv"),
        false,
    );
    std::fs::remove_file(sub.join("path.csv")).unwrap();
    refused(d, &sub.join("part.obj"), "a mesh without its path");
    std::fs::remove_file(sub.join("part.obj")).unwrap();
    refused(d, &sub, "must hold a part");
}

#[test]
fn an_empty_folder_a_bad_mesh_and_a_second_part_of_one_name_are_refused_by_name() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    refused(d, d, "holds no parts");
    refused(&d.join("missing"), &d.join("missing"), "");
    write_part(Family::Lshape, 1, &d.join("a.obj"), &d.join("a.csv"), false);
    std::fs::write(d.join("a.obj"), "this is not a mesh\n").unwrap();
    refused(d, &d.join("a.obj"), "");
    write_part(Family::Lshape, 1, &d.join("a.obj"), &d.join("a.csv"), false);
    std::fs::write(d.join("a.csv"), "x,y\n1,2\n").unwrap();
    refused(d, &d.join("a.csv"), "header");
    write_part(Family::Lshape, 1, &d.join("a.obj"), &d.join("a.csv"), false);
    write_part(
        Family::Lshape,
        1,
        &d.join("a").join("part.obj"),
        &d.join("a").join("path.csv"),
        false,
    );
    refused(d, &d.join("a"), "a second part named \"a\"");
    std::fs::copy(d.join("a.obj"), d.join("a.stl")).unwrap();
    refused(d, &d.join("a.stl"), "a second mesh for part \"a\"");
}

#[test]
fn a_path_in_millimetres_is_refused_by_name_until_its_unit_is_given() {
    let (dir, out) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let d = dir.path();
    for (name, family) in [
        ("a", Family::Lshape),
        ("b", Family::Window),
        ("c", Family::Ushape),
    ] {
        let part = workpiece(family, 1);
        write_obj(&d.join(format!("{name}.obj")), &part.mesh).unwrap();
        let mut planned = part.path();
        planned.iter_mut().for_each(|w| w.position *= 1000.0);
        let file = d.join(format!("{name}.csv"));
        output::write_to(&file, |w| path_csv::write_planned(w, &planned)).unwrap();
    }
    let text = read_parts(d, None)
        .err()
        .expect("millimetres refused")
        .to_string();
    assert!(
        text.contains(&*d.join("a.csv").to_string_lossy()) && text.contains("--units mm"),
        "{text}"
    );
    let parts = read_parts(d, Some(Units::Millimetres)).unwrap();
    let spec = PartsSpec {
        parts: &parts,
        count: 3,
        seed: 1,
        demos_per_object: 1,
        recording: Default::default(),
        robot: knack_core::ControlParams::default(),
        vary_robot: false,
    };
    generate_from(&spec, out.path(), &|_| {}).unwrap();
    assert_eq!(manifest(out.path())["spec"]["units"], "mm");
}

#[test]
fn too_few_objects_for_the_parts_is_refused_and_nothing_is_written() {
    let (parts, out) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    parts_folder(parts.path());
    let parts = read_parts(parts.path(), None).unwrap();
    let spec = PartsSpec {
        parts: &parts,
        count: 9,
        seed: 0,
        demos_per_object: 3,
        recording: Default::default(),
        robot: knack_core::ControlParams::default(),
        vary_robot: false,
    };
    let text = generate_from(&spec, out.path(), &|_| {})
        .unwrap_err()
        .to_string();
    assert!(
        text.contains("3 object(s) for 4 parts") && text.contains("--count to 12"),
        "{text}"
    );
    assert_eq!(
        std::fs::read_dir(out.path()).unwrap().count(),
        0,
        "nothing written"
    );
}
