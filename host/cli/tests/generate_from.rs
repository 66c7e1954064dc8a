//! `knack generate --from DIR` through the binary, on parts that `knack workpiece` writes.
//!
//! Invariants: the four files are byte-identical for 1 and 2 threads (`RAYON_NUM_THREADS`);
//! the summary line counts every demonstration asked for and names the parts' folder;
//! `--from` and `--family` exclude each other, one of them is required, and `--units` needs
//! `--from` (usage errors, status 2); a mesh without its path is refused naming the file
//! (status 1), with nothing written.

use std::path::Path;
use std::process::{Command, Output};

fn knack(args: &[&str], threads: &str) -> Output {
    Command::new(env!("CARGO_BIN_EXE_knack"))
        .args(args)
        .env("RAYON_NUM_THREADS", threads)
        .output()
        .expect("knack runs")
}

fn ok(run: &Output) -> String {
    let stderr = String::from_utf8_lossy(&run.stderr).into_owned();
    assert!(run.status.success(), "{stderr}");
    stderr
}

/// Three parts as `knack workpiece --out DIR/NAME` writes them, and one as a file pair.
fn parts(dir: &Path) {
    for (name, family, seed) in [
        ("a", "lshape", "1"),
        ("b", "window", "2"),
        ("c", "ushape", "3"),
    ] {
        let out = dir.join(name);
        let args = [
            "workpiece",
            "--family",
            family,
            "--seed",
            seed,
            "--out",
            out.to_str().unwrap(),
        ];
        ok(&knack(&args, "1"));
    }
    let d = dir.join("d");
    ok(&knack(
        &[
            "workpiece",
            "--family",
            "tshape",
            "--seed",
            "4",
            "--with-truth",
            "--out",
            d.to_str().unwrap(),
        ],
        "1",
    ));
    std::fs::rename(d.join("part.obj"), dir.join("d.obj")).unwrap();
    std::fs::rename(d.join("path.csv"), dir.join("d.csv")).unwrap();
    std::fs::remove_dir(d).unwrap();
}

fn generate(from: &Path, out: &Path, threads: &str) -> Output {
    let args = [
        "generate",
        "--from",
        from.to_str().unwrap(),
        "--count",
        "16",
        "--demos-per-object",
        "2",
        "--seed",
        "9",
        "--out",
        out.to_str().unwrap(),
    ];
    knack(&args, threads)
}

#[test]
fn generate_from_a_folder_is_byte_identical_for_one_and_two_threads() {
    let (dir, a, b) = (
        tempfile::tempdir().unwrap(),
        tempfile::tempdir().unwrap(),
        tempfile::tempdir().unwrap(),
    );
    parts(dir.path());
    let said = ok(&generate(dir.path(), a.path(), "1"));
    ok(&generate(dir.path(), b.path(), "2"));
    for name in ["train.npz", "val.npz", "test.npz", "manifest.json"] {
        let (x, y) = (
            std::fs::read(a.path().join(name)).unwrap(),
            std::fs::read(b.path().join(name)).unwrap(),
        );
        assert!(x == y, "{name} differs between 1 and 2 threads");
    }
    assert!(
        said.starts_with("generate: 16 demonstrations (12 / 2 / 2) of 8 workpieces (4 parts from "),
        "{said}"
    );
    let manifest: serde_json::Value =
        serde_json::from_slice(&std::fs::read(a.path().join("manifest.json")).unwrap()).unwrap();
    let meshes: Vec<&str> = manifest["source"]["parts"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["mesh"].as_str().unwrap())
        .collect();
    assert_eq!(meshes, ["a/part.obj", "b/part.obj", "c/part.obj", "d.obj"]);
    assert_eq!(
        manifest["source"]["parts"][3]["classes"], "file",
        "d.csv has its classes"
    );
}

#[test]
fn from_and_family_exclude_each_other_and_one_is_required() {
    let (dir, out) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let (from, to) = (dir.path().to_str().unwrap(), out.path().to_str().unwrap());
    let both = knack(
        &[
            "generate", "--family", "lshape", "--from", from, "--count", "30", "--out", to,
        ],
        "1",
    );
    assert_eq!(
        both.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&both.stderr)
    );
    let neither = knack(&["generate", "--count", "30", "--out", to], "1");
    assert_eq!(
        neither.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&neither.stderr)
    );
}

#[test]
fn a_mesh_without_its_path_is_refused_by_name_and_nothing_is_written() {
    let (dir, out) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    parts(dir.path());
    std::fs::remove_file(dir.path().join("d.csv")).unwrap();
    let run = generate(dir.path(), out.path(), "2");
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(1), "{stderr}");
    let mesh = dir.path().join("d.obj");
    assert!(
        stderr.contains(&format!("{}: a mesh without its path", mesh.display())),
        "{stderr}"
    );
    assert_eq!(
        std::fs::read_dir(out.path()).unwrap().count(),
        0,
        "nothing written"
    );
}
