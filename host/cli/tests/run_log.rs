//! MCAP run logs: `knack simulate --mcap` writes one that `knack replay` runs again to the
//! same trajectory; a log cut anywhere, one with a damaged record, and a record of the old
//! JSON kind are refused with the reason and nothing is written. The damaged logs are made
//! here with the `mcap` crate, not by knack.

mod common;

use common::l_path_csv;
use std::collections::BTreeMap;
use std::io::Cursor;
use std::path::Path;
use std::process::{Command, Output};

fn knack(args: &[&str]) -> Output {
    Command::new("timeout")
        .arg("60")
        .arg(env!("CARGO_BIN_EXE_knack"))
        .args(args)
        .output()
        .expect("knack runs")
}

fn ok(run: &Output) -> String {
    let err = String::from_utf8_lossy(&run.stderr).into_owned();
    assert!(run.status.success(), "{err}");
    err
}

const RULES: &str = r#"{"rules":[{"kind":"velocity_scale","target":"corner","value":0.5},
                     {"kind":"orientation_offset","target":"straight","value":0.2}]}"#;

/// A simulated run's log and its trajectory CSV.
fn simulated(dir: &Path) -> (String, String) {
    let path = l_path_csv(dir);
    let rules = dir.join("rules.json");
    std::fs::write(&rules, RULES).unwrap();
    let (log, csv) = (dir.join("run.mcap"), dir.join("sim.csv"));
    let err = ok(&knack(&[
        "simulate",
        "--path",
        &path,
        "--rules",
        rules.to_str().unwrap(),
        "--out",
        csv.to_str().unwrap(),
        "--mcap",
        log.to_str().unwrap(),
    ]));
    assert!(err.contains("run log written to"), "{err}");
    (
        log.to_string_lossy().into_owned(),
        csv.to_string_lossy().into_owned(),
    )
}

/// Invariant: the replay of a simulated run's log is bit-identical, and its trajectory is the
/// simulation's from tick 1 on (the simulation's CSV also has the state at rest, tick 0).
#[test]
fn a_simulated_run_log_replays_to_the_same_trajectory() {
    let dir = tempfile::tempdir().unwrap();
    let (log, sim) = simulated(dir.path());
    let replayed = dir.path().join("replayed.csv");
    let err = ok(&knack(&[
        "replay",
        &log,
        "--out",
        replayed.to_str().unwrap(),
    ]));
    assert!(err.contains("bit-identical"), "{err}");
    let sim = std::fs::read_to_string(sim).unwrap();
    let replayed = std::fs::read_to_string(replayed).unwrap();
    let mut sim_rows: Vec<&str> = sim.lines().collect();
    sim_rows.remove(1);
    assert!(sim_rows.len() > 500, "{} rows", sim_rows.len());
    assert_eq!(sim_rows, replayed.lines().collect::<Vec<_>>());
}

/// Invariant: a log cut at any byte is refused with a reason (exit 1, never a panic or a
/// hang), and the replay writes no --out file. Cuts are drawn over the whole file.
#[test]
fn a_run_log_cut_anywhere_is_refused_and_nothing_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let (log, _) = simulated(dir.path());
    let bytes = std::fs::read(&log).unwrap();
    let cut = dir.path().join("cut.mcap");
    let out = dir.path().join("out.csv");
    let mut state = 0x9e37_79b9_7f4a_7c15u64;
    let mut cuts: Vec<usize> = (0..24)
        .map(|_| {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            (state >> 33) as usize % bytes.len()
        })
        .collect();
    cuts.extend([0, 7, bytes.len() - 1]);
    for at in cuts {
        std::fs::write(&cut, &bytes[..at]).unwrap();
        let run = knack(&[
            "replay",
            cut.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        let err = String::from_utf8_lossy(&run.stderr);
        assert_eq!(run.status.code(), Some(1), "cut at {at}: {err}");
        assert!(
            err.contains("cut.mcap: not a controller record:"),
            "cut at {at}: {err}"
        );
        assert!(!out.exists(), "cut at {at}: an --out file was written");
    }
}

/// Invariant: a log with one flipped bit in a compressed chunk is refused by its CRC before
/// any record in the chunk is believed (found by the fuzz suite: mcap 0.26's message stream
/// read a record length of 7.8 EB out of the damaged chunk, tried to allocate it and aborted).
#[test]
fn a_chunk_with_a_flipped_bit_is_refused() {
    let file = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../fuzz/corpus/record/flipped_bit.mcap"
    );
    let run = knack(&["replay", file]);
    let err = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(1), "{err}");
    assert!(err.contains("Chunk CRC failed"), "{err}");
}

/// A log with `entries` (JSON texts) on /knack/record, as std_msgs/msg/String in CDR.
fn log_of(entries: &[String]) -> Vec<u8> {
    let mut w = mcap::Writer::new(Cursor::new(Vec::new())).unwrap();
    let schema = w
        .add_schema("std_msgs/msg/String", "ros2msg", b"string data\n")
        .unwrap();
    let channel = w
        .add_channel(schema, "/knack/record", "cdr", &BTreeMap::new())
        .unwrap();
    for (k, text) in entries.iter().enumerate() {
        let mut data = vec![0, 1, 0, 0];
        data.extend_from_slice(&(text.len() as u32 + 1).to_le_bytes());
        data.extend_from_slice(text.as_bytes());
        data.push(0);
        let header = mcap::records::MessageHeader {
            channel_id: channel,
            sequence: k as u32,
            log_time: k as u64,
            publish_time: k as u64,
        };
        w.write_to_known_channel(&header, &data).unwrap();
    }
    w.finish().unwrap();
    w.into_inner().into_inner()
}

/// Invariant: `knack replay` refuses, quickly and by field, a record no live run could have
/// written (a tick count past a week at its rate, events out of order or past the end, no
/// end, two starts, an old JSON record), and writes no --out file.
#[test]
fn a_damaged_record_is_refused_before_it_is_replayed() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let out = d.join("replayed.csv");
    // The start entry of a simulated log, with the default robot's parameters.
    let (good, _) = simulated(d);
    let start = {
        let bytes = std::fs::read(good).unwrap();
        let message = mcap::MessageStream::new(&bytes)
            .unwrap()
            .map(Result::unwrap)
            .find(|m| m.channel.topic == "/knack/record")
            .unwrap();
        String::from_utf8(message.data[8..message.data.len() - 1].to_vec()).unwrap()
    };
    assert!(start.contains(r#""kind":"start""#), "{start}");
    let end = |ticks: &str| {
        format!(r#"{{"kind":"end","ticks":{ticks},"digest":"0x0","cut_short":false}}"#)
    };
    let rules = |tick: u64| format!(r#"{{"kind":"rules","tick":{tick},"sequence":1,"rules":[]}}"#);
    let path = |tick: u64| format!(r#"{{"kind":"path","tick":{tick},"id":1,"waypoints":[]}}"#);
    let cases = [
        (
            vec![start.clone(), end("18446744073709551615")],
            "ticks 18446744073709551615: more than 604800 s at 1000 Hz",
        ),
        (
            vec![start.clone(), rules(50), rules(10), end("100")],
            "events[1] (tick 10) is out of order after events[0] (tick 50)",
        ),
        (
            vec![start.clone(), path(10), rules(10), end("100")],
            "events[1] (tick 10) is out of order after events[0] (tick 10)",
        ),
        (
            vec![start.clone(), rules(100), end("100")],
            "events[0]: tick 100 is not before the record's end",
        ),
        (
            vec![start.clone(), rules(0)],
            "no /knack/record end entry in 2 messages",
        ),
        (
            vec![start.clone(), start.clone(), end("10")],
            "out of place: a record is one start, its events, one end",
        ),
        (vec![rules(0), end("10")], "out of place"),
        (
            vec![start.replace(r#""format":2"#, r#""format":9"#), end("10")],
            "format 9, expected 2",
        ),
    ];
    for (k, (entries, expected)) in cases.iter().enumerate() {
        let file = d.join(format!("r{k}.mcap"));
        std::fs::write(&file, log_of(entries)).unwrap();
        let run = knack(&[
            "replay",
            file.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        let err = String::from_utf8_lossy(&run.stderr);
        assert_eq!(run.status.code(), Some(1), "{entries:?}: {err}");
        assert!(err.contains(expected), "expected {expected:?} in {err:?}");
        assert!(!out.exists(), "nothing written for {expected}");
    }
    let old = d.join("old.json");
    std::fs::write(
        &old,
        r#"{"format":1,"ticks":10,"digest":"0x0","events":[]}"#,
    )
    .unwrap();
    let run = knack(&["replay", old.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(
        err.contains("a JSON record of knack 0.9 or before"),
        "{err}"
    );
}
