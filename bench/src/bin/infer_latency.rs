//! tract inference latency for one demonstration, median and p99 over many runs.
//!
//! `infer_latency MODEL.onnx DATA_DIR RUNS` takes the first test sample of DATA_DIR (its
//! features and its workpiece's cloud) and times, as JSON lines, `RuleModel::infer` (cloud and
//! demonstration), `RuleModel::infer_embedded` (the demonstration, with its workpiece's CAD
//! embedding computed once beforehand), `RuleModel::embed` (the cloud alone) and
//! `RuleModel::load` (reading, analysing and optimising the ONNX file; a twentieth of the runs).
//! `train/bench_inference.py` runs this and onnxruntime on the same model, input and cut, in
//! one run.

use knack_learning::dataset::read_split;
use knack_learning::RuleModel;
use std::path::Path;
use std::time::Instant;

fn time(runs: usize, mut f: impl FnMut() -> anyhow::Result<()>) -> anyhow::Result<(f64, f64)> {
    for _ in 0..10 {
        f()?;
    }
    let mut times = Vec::with_capacity(runs);
    for _ in 0..runs {
        let t = Instant::now();
        f()?;
        times.push(t.elapsed().as_secs_f64() * 1e3);
    }
    times.sort_by(f64::total_cmp);
    let at = |q: f64| times[((times.len() - 1) as f64 * q).round() as usize];
    Ok((at(0.5), at(0.99)))
}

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
    let embedding = model.embed(cloud)?;
    let report_of = |part: &str, runs: usize, (median, p99): (f64, f64)| {
        println!("{{\"engine\": \"tract\", \"part\": \"{part}\", \"steps\": {}, \"runs\": {runs}, \"median_ms\": {median:.4}, \"p99_ms\": {p99:.4}}}", features.len());
    };
    let report = |part: &str, times| report_of(part, runs, times);
    report(
        "whole",
        time(runs, || Ok(model.infer(features, cloud).map(drop)?))?,
    );
    report(
        "demonstration",
        time(runs, || {
            Ok(model.infer_embedded(features, &embedding).map(drop)?)
        })?,
    );
    report("cad", time(runs, || Ok(model.embed(cloud).map(drop)?))?);
    let loads = runs.div_ceil(20);
    report_of(
        "load",
        loads,
        time(
            loads,
            || Ok(RuleModel::load(Path::new(&args[1])).map(drop)?),
        )?,
    );
    Ok(())
}
