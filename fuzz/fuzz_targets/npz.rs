//! Data-set splits (`knack eval`'s input), structure-aware: the input draws each of the split's
//! twelve arrays (present or missing, right or wrong element type, any small shape, values and
//! indices near and past their bounds, NaN included), writes them as numpy would, and then may
//! flip a byte or cut the file. `read_split` reads it or refuses it; what it reads is
//! consistent: offsets within the rows, classes 0..3, every workpiece and PointNet++ index in
//! range, every value finite.
#![no_main]
use arbitrary::{Result, Unstructured};
use knack_learning::dataset::read_split;
use libfuzzer_sys::fuzz_target;
use ndarray::{ArrayD, Dimension, IxDyn};
use ndarray_npy::NpzWriter;
use std::io::Cursor;

const ARRAYS: [(&str, usize, char); 12] = [
    ("features", 2, 'f'),
    ("offsets", 1, 'l'),
    ("object", 1, 'l'),
    ("velocity_class", 1, 'l'),
    ("velocity_value", 1, 'f'),
    ("orientation_class", 1, 'l'),
    ("orientation_value", 1, 'f'),
    ("points", 3, 'f'),
    ("sa1_centroids", 2, 'i'),
    ("sa1_groups", 3, 'i'),
    ("sa2_centroids", 2, 'i'),
    ("sa2_groups", 3, 'i'),
];

fn shape(u: &mut Unstructured, dims: usize, name: &str) -> Result<Vec<usize>> {
    let mut s: Vec<usize> = (0..dims)
        .map(|_| u.int_in_range(0..=6))
        .collect::<Result<_>>()?;
    if let (Some(columns), true) = (s.get_mut(1), name == "features" && u.ratio(7, 8)?) {
        *columns = knack_learning::features::FEATURES;
    }
    if let (Some(xyz), true) = (s.get_mut(2), name == "points" && u.ratio(7, 8)?) {
        *xyz = 3;
    }
    Ok(s)
}

fn split(u: &mut Unstructured) -> Result<Vec<u8>> {
    let mut npz = NpzWriter::new(Cursor::new(Vec::new()));
    for (name, dims, kind) in ARRAYS {
        if u.ratio(1, 16)? {
            continue;
        }
        let dims = match u.ratio(1, 16)? {
            true => u.int_in_range(0..=3)?,
            false => dims,
        };
        let s = IxDyn(&shape(u, dims, name)?);
        let n = s.size();
        let kind = match u.ratio(1, 16)? {
            true => *u.choose(&['f', 'l', 'i', 'd'])?,
            false => kind,
        };
        let ints = |u: &mut Unstructured| -> Result<Vec<i64>> {
            (0..n).map(|_| u.int_in_range(-1..=7)).collect()
        };
        let added = match kind {
            'f' => {
                let v: Vec<f32> = (0..n)
                    .map(|_| match u.ratio(1, 32) {
                        Ok(true) => f32::from_bits(u.arbitrary().unwrap_or(0)),
                        _ => u
                            .int_in_range(0..=100u8)
                            .map(|x| f32::from(x) * 0.01)
                            .unwrap_or(0.0),
                    })
                    .collect();
                npz.add_array(name, &ArrayD::from_shape_vec(s, v).unwrap())
            }
            'l' => npz.add_array(name, &ArrayD::from_shape_vec(s, ints(u)?).unwrap()),
            'i' => {
                let v: Vec<i32> = ints(u)?.into_iter().map(|x| x as i32).collect();
                npz.add_array(name, &ArrayD::from_shape_vec(s, v).unwrap())
            }
            _ => npz.add_array(name, &ArrayD::<f64>::zeros(s)),
        };
        added.unwrap();
    }
    let mut bytes = npz.finish().unwrap().into_inner();
    if !bytes.is_empty() && u.ratio(1, 4)? {
        let at = u.choose_index(bytes.len())?;
        bytes[at] ^= u.int_in_range(1..=255u8)?;
    }
    if u.ratio(1, 8)? {
        let keep = u.choose_index(bytes.len().max(1))?;
        bytes.truncate(keep);
    }
    Ok(bytes)
}

fuzz_target!(|data: &[u8]| {
    let mut u = Unstructured::new(data);
    let Ok(bytes) = split(&mut u) else { return };
    let dir = std::env::temp_dir().join(format!("knack-fuzz-npz-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("test.npz"), &bytes).unwrap();
    let Ok(s) = read_split(&dir, "test") else {
        return;
    };
    assert_eq!(s.offsets.len(), s.len() + 1);
    assert_eq!(
        s.offsets.last(),
        Some(&(s.features.len() / knack_learning::features::FEATURES))
    );
    for i in 0..s.len() {
        let _ = s.features_of(i);
        assert!(s.object[i] < s.clouds.len());
        assert!(s.classes[i].iter().all(|&c| c < 3));
        assert!(s.values[i].iter().all(|v| v.is_finite()));
    }
    for c in &s.clouds {
        assert!(c.points.iter().flatten().all(|v| v.is_finite()));
        let sizes = [c.points.len(), c.centroids[0].len()];
        for ((centroids, groups), size) in c.centroids.iter().zip(&c.groups).zip(sizes) {
            assert!(centroids.iter().chain(groups).all(|&i| (i as usize) < size));
        }
    }
});
