//! OBJ, STL and PLY meshes (the first byte picks which): any bytes are read or refused; what is
//! read has finite, in-range vertices and triangles that index them.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Some((&pick, body)) = data.split_first() else {
        return;
    };
    let ext = ["obj", "stl", "ply"][usize::from(pick % 3)];
    let file = knack_fuzz::case_file(body, ext);
    if let Ok(mesh) = knack_formats::read_mesh(&file) {
        knack_fuzz::assert_in_range("vertex", mesh.vertices.iter().flatten().copied());
        for t in &mesh.triangles {
            assert!(t.iter().all(|&i| (i as usize) < mesh.vertices.len()));
        }
        let _ = mesh.area();
    }
});
