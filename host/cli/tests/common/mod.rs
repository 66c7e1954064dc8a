//! What several test files of the `knack` binary share.

use std::path::Path;

/// An L of 0.2 m legs in 2 mm steps with its corner tagged, written to `dir/path.csv`;
/// returns the file's name.
pub fn l_path_csv(dir: &Path) -> String {
    let mut rows = vec!["x,y,z,qw,qx,qy,qz,stroke,segment".to_string()];
    for i in 0..=100 {
        let class = if i > 90 { "corner" } else { "straight" };
        rows.push(format!("{},0,0,0,1,0,0,0,{class}", i as f32 * 0.002));
    }
    for i in 1..=100 {
        let class = if i < 10 { "corner" } else { "straight" };
        rows.push(format!("0.2,{},0,0,1,0,0,0,{class}", i as f32 * 0.002));
    }
    let file = dir.join("path.csv");
    std::fs::write(&file, rows.join("\n") + "\n").unwrap();
    file.to_string_lossy().into_owned()
}
