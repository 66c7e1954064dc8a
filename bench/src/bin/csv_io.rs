//! Path and trajectory CSV throughput through knack-formats: rows written and read
//! per second, median of rounds, on every core the process may use (pin it, `taskset -c 1`,
//! for one core).
//!
//! `csv_io [ROWS] [ROUNDS]` (default 2,000,000 rows, 5 rounds) prints a Markdown table. The
//! rows are a raster path as a planner writes it, and a trajectory as `knack simulate` writes
//! it (a real run of the core over that path).

use anyhow::Result;
use knack_core::{
    ControlParams, Controller, Proximity, Quat, RuleSet, SegmentClass, Vec3, Waypoint,
};
use knack_formats::trajectory_csv::{Row, TrajectoryWriter};
use knack_formats::{output, path_csv, read_path_csv, read_trajectory_csv};
use std::time::Instant;

fn raster(rows: usize) -> Vec<Waypoint> {
    let down = Quat::from_axis_angle(&Vec3::x_axis(), std::f32::consts::PI);
    (0..rows)
        .map(|i| {
            let pass = i / 250;
            let along = (i % 250) as f32 * 0.002;
            Waypoint {
                position: Vec3::new(
                    if pass % 2 == 0 { along } else { 0.498 - along },
                    0.02 * (pass % 40) as f32,
                    0.1,
                ),
                orientation: down,
                stroke: (pass / 40) as u16,
                segment: if i % 250 < 12 {
                    SegmentClass::Corner
                } else {
                    SegmentClass::Straight
                },
                proximity: Proximity::NONE,
            }
        })
        .collect()
}

/// `rows` outputs of the core following a 2 mm raster (simulated once, then repeated).
fn trajectory(rows: usize) -> Vec<Row> {
    let path: knack_core::Path<2000> =
        knack_core::Path::from_waypoints(raster(2000)).expect("a valid raster");
    let mut c = Controller::at_start(ControlParams::default(), &path).expect("parameters");
    let rules = RuleSet::empty();
    let run: Vec<Row> = (0..100_000)
        .map(|_| Row::from(&c.step(&path, &rules)))
        .collect();
    (0..rows)
        .map(|i| Row {
            tick: i as u64,
            ..run[i % run.len()]
        })
        .collect()
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() -> Result<()> {
    let args: Vec<String> = std::env::args().collect();
    let rows: usize = args.get(1).map_or(Ok(2_000_000), |s| s.parse())?;
    let rounds: usize = args.get(2).map_or(Ok(5), |s| s.parse())?;
    let dir = std::env::temp_dir().join(format!("knack-csv-io-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    let (path_file, traj_file) = (dir.join("path.csv"), dir.join("traj.csv"));
    let waypoints = raster(rows);
    let samples = trajectory(rows);
    let mut times = [Vec::new(), Vec::new(), Vec::new(), Vec::new()];
    for _ in 0..rounds {
        let t = Instant::now();
        output::write_to(&path_file, |w| path_csv::write_tagged(w, &waypoints))?;
        times[0].push(t.elapsed().as_secs_f64());
        let t = Instant::now();
        let back = read_path_csv(&path_file)?;
        times[1].push(t.elapsed().as_secs_f64());
        assert_eq!(back.len(), rows);
        let t = Instant::now();
        output::write_to(&traj_file, |w| {
            let mut csv = TrajectoryWriter::new(w, 1000, 1, false)?;
            samples.iter().try_for_each(|r| csv.row(r))?;
            csv.finish().map(drop)
        })?;
        times[2].push(t.elapsed().as_secs_f64());
        let t = Instant::now();
        let back = read_trajectory_csv(&traj_file)?;
        times[3].push(t.elapsed().as_secs_f64());
        assert_eq!(back.len(), rows);
    }
    let bytes = [
        std::fs::metadata(&path_file)?.len(),
        std::fs::metadata(&traj_file)?.len(),
    ];
    std::fs::remove_dir_all(&dir)?;
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    println!("{rows} rows, median of {rounds} rounds, {cores} core(s)");
    println!();
    println!("| file | operation | time | rows/s | MB/s |");
    println!("| --- | --- | --- | --- | --- |");
    for (k, (file, op)) in [
        ("path CSV", "write"),
        ("path CSV", "read"),
        ("trajectory CSV", "write"),
        ("trajectory CSV", "read"),
    ]
    .into_iter()
    .enumerate()
    {
        let t = median(times[k].clone());
        println!(
            "| {file} | {op} | {t:.3} s | {:.2} M | {:.0} |",
            rows as f64 / t / 1e6,
            bytes[k / 2] as f64 / t / 1e6
        );
    }
    Ok(())
}
