//! Path and trajectory CSV throughput through knack-formats: rows written and read
//! per second, median of rounds, on every core the process may use (pin it, `taskset -c 1`,
//! for one core).
//!
//! `csv_io [ROWS] [ROUNDS] [OPERATIONS]` (default 2,000,000 rows, 5 rounds, every operation;
//! or some of `path-write,path-read,trajectory-write,trajectory-read`) prints a Markdown table. The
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

/// The four operations, in the table's order.
const OPERATIONS: [(&str, &str, &str); 4] = [
    ("path-write", "path CSV", "write"),
    ("path-read", "path CSV", "read"),
    ("trajectory-write", "trajectory CSV", "write"),
    ("trajectory-read", "trajectory CSV", "read"),
];

fn main() -> Result<()> {
    let args: Vec<String> = std::env::args().collect();
    let rows: usize = args.get(1).map_or(Ok(2_000_000), |s| s.parse())?;
    let rounds: usize = args.get(2).map_or(Ok(5), |s| s.parse())?;
    let only: Vec<&str> = args.get(3).map_or(vec![], |s| s.split(',').collect());
    if let Some(bad) = only
        .iter()
        .find(|o| !OPERATIONS.iter().any(|(n, ..)| n == *o))
    {
        anyhow::bail!("unknown operation {bad}: use path-write, path-read, trajectory-write or trajectory-read");
    }
    let timed = |k: usize| only.is_empty() || only.contains(&OPERATIONS[k].0);
    let dir = std::env::temp_dir().join(format!("knack-csv-io-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    let (path_file, traj_file) = (dir.join("path.csv"), dir.join("traj.csv"));
    let waypoints = raster(rows);
    let samples = trajectory(rows);
    let write_path = || output::write_to(&path_file, |w| path_csv::write_tagged(w, &waypoints));
    let write_trajectory = || {
        output::write_to(&traj_file, |w| {
            let mut csv = TrajectoryWriter::new(w, 1000, 1, false)?;
            samples.iter().try_for_each(|r| csv.row(r))?;
            csv.finish().map(drop)
        })
    };
    // Both files exist before the rounds, so a read is timed alone when asked.
    write_path()?;
    write_trajectory()?;
    let mut times = [Vec::new(), Vec::new(), Vec::new(), Vec::new()];
    for _ in 0..rounds {
        for (k, time) in times.iter_mut().enumerate().filter(|(k, _)| timed(*k)) {
            let t = Instant::now();
            let read = match k {
                0 => write_path().map(|()| rows)?,
                1 => read_path_csv(&path_file)?.len(),
                2 => write_trajectory().map(|()| rows)?,
                _ => read_trajectory_csv(&traj_file)?.len(),
            };
            time.push(t.elapsed().as_secs_f64());
            assert_eq!(read, rows);
        }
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
    for (k, (_, file, op)) in OPERATIONS.into_iter().enumerate() {
        if !timed(k) {
            continue;
        }
        let t = median(times[k].clone());
        println!(
            "| {file} | {op} | {t:.3} s | {:.2} M | {:.0} |",
            rows as f64 / t / 1e6,
            bytes[k / 2] as f64 / t / 1e6
        );
    }
    Ok(())
}
