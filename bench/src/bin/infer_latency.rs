//! tract inference latency for one demonstration, median and p99 over many runs.
//!
//! `infer_latency MODEL.onnx DATA_DIR RUNS` takes the first test sample of DATA_DIR (its
//! features and its workpiece's cloud, computed once, as the CAD embedding depends only on the
//! workpiece) and times `RuleModel::infer`. `train/bench_inference.py` runs this and
//! onnxruntime on the same model and input, in one run.

use knack_host::dataset::read_split;
use knack_host::infer::RuleModel;
use std::path::Path;
use std::time::Instant;

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    anyhow::ensure!(
        args.len() >= 3,
        "usage: infer_latency MODEL.onnx DATA_DIR [RUNS]"
    );
    let model = RuleModel::load(Path::new(&args[1]))?;
    let data = read_split(Path::new(&args[2]), "test")?;
    let runs: usize = args.get(3).map_or(Ok(200), |s| s.parse())?;
    let features = data.features_of(0);
    let cloud = &data.clouds[data.object[0]];
    for _ in 0..10 {
        model.infer(&features, cloud)?;
    }
    let mut times: Vec<f64> = (0..runs)
        .map(|_| {
            let t = Instant::now();
            let _ = model.infer(&features, cloud);
            t.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    times.sort_by(f64::total_cmp);
    let at = |q: f64| times[((times.len() - 1) as f64 * q).round() as usize];
    println!("{{\"engine\": \"tract\", \"steps\": {}, \"runs\": {runs}, \"median_ms\": {:.4}, \"p99_ms\": {:.4}}}", features.len(), at(0.5), at(0.99));
    Ok(())
}
