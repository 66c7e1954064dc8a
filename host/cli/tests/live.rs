//! The live system with real processes and real shared memory: a `knack controller` process, a
//! `knack host` process, and this test process on the same iceoryx2 bus (a bus name of its own
//! per test, hence its own resource prefix). No wall-clock deadline is asserted: waits are
//! bounded only so that a broken build fails instead of hanging.

use knack_core::{Rule, RuleKind, RuleSet, Target};
use knack_shm::{drain, fault, send, Bus, PathChunk, RuleSetMessage, Telemetry};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

const KNACK: &str = env!("CARGO_BIN_EXE_knack");
const PATIENCE: Duration = Duration::from_secs(60);

/// Kills the child (itself, not a shell around it) when dropped.
struct Proc(Option<Child>);

impl Proc {
    fn spawn(args: &[&str]) -> Proc {
        let child = Command::new(KNACK)
            .args(args)
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .expect("spawn knack");
        Proc(Some(child))
    }

    fn kill9(&mut self) {
        if let Some(mut c) = self.0.take() {
            c.kill().expect("SIGKILL");
            c.wait().expect("reap");
        }
    }

    /// SIGTERM, then its JSON report from standard output.
    fn stop(&mut self) -> serde_json::Value {
        let c = self.0.take().expect("running");
        let pid = nix::unistd::Pid::from_raw(c.id() as i32);
        nix::sys::signal::kill(pid, nix::sys::signal::Signal::SIGTERM).expect("SIGTERM");
        let out = c.wait_with_output().expect("wait");
        assert!(
            out.status.success(),
            "controller exited with {}",
            out.status
        );
        serde_json::from_slice(&out.stdout).expect("report JSON")
    }

    fn wait(&mut self) -> std::process::Output {
        self.0
            .take()
            .expect("running")
            .wait_with_output()
            .expect("wait")
    }
}

impl Drop for Proc {
    fn drop(&mut self) {
        self.kill9();
    }
}

/// A demonstration on an L-shape and its files.
struct Setup {
    dir: tempfile::TempDir,
}

impl Setup {
    fn new() -> Setup {
        let dir = tempfile::tempdir().expect("tempdir");
        let p = |f: &str| dir.path().join(f).display().to_string();
        run(&[
            "workpiece",
            "--family",
            "lshape",
            "--seed",
            "0",
            "--out",
            &p("l"),
        ]);
        std::fs::write(
            dir.path().join("demo_rules.json"),
            r#"{"rules":[{"kind":"velocity_scale","target":"corner","value":0.5}]}"#,
        )
        .expect("write");
        std::fs::write(
            dir.path().join("update.json"),
            // Three times the nominal speed on straights: the runs that follow the path to its
            // end take a third of the time.
            r#"{"rules":[{"kind":"velocity_scale","target":"straight","value":3.0},
                         {"kind":"orientation_offset","target":"straight","value":0.4}]}"#,
        )
        .expect("write");
        run(&[
            "simulate",
            "--path",
            &p("l/path.csv"),
            "--rules",
            &p("demo_rules.json"),
            "--out",
            &p("demo.csv"),
        ]);
        Setup { dir }
    }

    fn file(&self, name: &str) -> String {
        self.dir.path().join(name).display().to_string()
    }

    fn host(&self, bus: &str, extra: &[&str]) -> Proc {
        let model = model();
        let mut args = vec![
            "host",
            "--model",
            &model,
            "--demo",
            &self.file("demo.csv"),
            "--demo-cad",
            &self.file("l/part.obj"),
            "--path",
            &self.file("l/path.csv"),
            "--service",
            bus,
        ]
        .into_iter()
        .map(String::from)
        .collect::<Vec<_>>();
        args.extend(extra.iter().map(|s| s.to_string()));
        let refs: Vec<&str> = args.iter().map(String::as_str).collect();
        Proc::spawn(&refs)
    }
}

fn model() -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../models/lshape.onnx")
        .display()
        .to_string()
}

fn run(args: &[&str]) {
    let out = Command::new(KNACK).args(args).output().expect("run knack");
    assert!(
        out.status.success(),
        "knack {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

fn bus_name(test: &str) -> String {
    format!("t{}-{test}", std::process::id())
}

fn controller(bus: &str, extra: &[&str]) -> Proc {
    let mut args = vec!["controller", "--service", bus];
    args.extend_from_slice(extra);
    Proc::spawn(&args)
}

/// Telemetry read by this process.
struct Watch {
    sub: knack_shm::Sub<Telemetry>,
    last: Option<Telemetry>,
    _bus: Bus,
}

impl Watch {
    fn new(bus: &str) -> Watch {
        let b = Bus::open(bus).expect("open bus");
        Watch {
            sub: b.telemetry_subscriber().expect("subscribe"),
            last: None,
            _bus: b,
        }
    }

    /// Takes what is waiting: the newest sample, if any was ever seen.
    fn rest(&mut self) -> Option<Telemetry> {
        drain(&self.sub, |t| self.last = Some(t)).expect("receive");
        self.last
    }

    /// Waits for telemetry satisfying `ok`, returning it.
    fn until(&mut self, what: &str, ok: impl Fn(&Telemetry) -> bool) -> Telemetry {
        let started = Instant::now();
        loop {
            let mut found = None;
            drain(&self.sub, |t| {
                if found.is_none() && ok(&t) {
                    found = Some(t);
                }
                self.last = Some(t);
            })
            .expect("receive");
            if let Some(t) = found {
                return t;
            }
            assert!(
                started.elapsed() < PATIENCE,
                "no telemetry with {what}; last {:?}",
                self.last
            );
            std::thread::sleep(Duration::from_millis(2));
        }
    }
}

#[test]
fn the_controller_keeps_the_last_rules_and_flags_the_host_lost_after_kill_9() {
    let s = Setup::new();
    let bus = bus_name("lost");
    let mut ctl = controller(&bus, &["--host-timeout-ms", "100"]);
    let mut watch = Watch::new(&bus);
    let mut host = s.host(&bus, &[]);
    let fed = watch.until("rules and path, host alive", |t| {
        t.rule_sequence == 1 && t.path_id != 0 && t.faults & fault::HOST_LOST == 0
    });
    host.kill9();
    let lost = watch.until("host lost", |t| t.faults & fault::HOST_LOST != 0);
    let later = watch.until("ticks after the loss", |t| {
        t.loop_tick > lost.loop_tick + 200
    });
    assert_eq!(
        (lost.rule_sequence, later.rule_sequence),
        (1, 1),
        "last valid rules stay"
    );
    assert_eq!(later.path_id, fed.path_id);
    assert!(
        later.tick > lost.tick,
        "the core keeps running: {} -> {}",
        lost.tick,
        later.tick
    );
    assert_ne!(later.faults & fault::HOST_LOST, 0);
    let report = ctl.stop();
    assert!(
        report["host_lost_at_loop_tick"].as_u64().is_some(),
        "{report}"
    );
}

/// A controller killed mid-path and started again: the new run has another run id, takes the
/// latest path and rules, and its robot goes on from where the tool was (within 2 mm, never
/// from an earlier waypoint), not from the path's start. The host finishes the path and keeps
/// the two runs apart: `run.csv` and `run.run2.csv`, each with its own rising time column.
#[test]
fn a_restarted_controller_resumes_where_the_tool_was_and_the_host_keeps_the_runs_apart() {
    let s = Setup::new();
    let bus = bus_name("restart");
    let out = s.file("run.csv");
    let mut first = controller(&bus, &[]);
    let mut watch = Watch::new(&bus);
    let mut host = s.host(
        &bus,
        &[
            "--update-after",
            "0.3",
            "--rules",
            &s.file("update.json"),
            "--out",
            &out,
        ],
    );
    watch.until("the update applied, well along the path", |t| {
        t.rule_sequence == 2 && t.path_id != 0 && t.waypoint > 150
    });
    // A crash: its shared memory stays behind for the next process to clean.
    first.kill9();
    std::thread::sleep(Duration::from_millis(50));
    let last = watch.rest().expect("telemetry of the first run");
    let mut second = controller(&bus, &[]);
    let resumed = watch.until("the new run on the path", |t| {
        t.run != last.run && t.tick > 0
    });
    let moved = (0..3)
        .map(|k| (resumed.position[k] - last.position[k]).powi(2))
        .sum::<f32>()
        .sqrt();
    assert!(
        moved < 0.002,
        "the new run starts {moved} m from where the tool was"
    );
    assert!(
        resumed.waypoint >= last.waypoint,
        "{} < {}",
        resumed.waypoint,
        last.waypoint
    );
    assert_eq!((resumed.rule_sequence, resumed.path_id), (2, last.path_id));
    let host_out = host.wait();
    assert!(host_out.status.success(), "host: {}", host_out.status);
    let report = second.stop();
    assert_eq!(report["rules_applied"][0][1], 2, "{report}");
    let times = |file: &str| -> Vec<(f64, [f64; 3])> {
        let text = std::fs::read_to_string(file).expect("a run's file");
        text.lines()
            .skip(1)
            .map(|l| {
                let v: Vec<f64> = l.split(',').take(4).map(|x| x.parse().unwrap()).collect();
                (v[0], [v[1], v[2], v[3]])
            })
            .collect()
    };
    let (one, two) = (times(&out), times(&s.file("run.run2.csv")));
    for run in [&one, &two] {
        assert!(run.len() > 100);
        assert!(
            run.windows(2).all(|w| w[1].0 > w[0].0),
            "time rises within a run"
        );
    }
    let gap = (0..3)
        .map(|k| (two[0].1[k] - one[one.len() - 1].1[k]).powi(2))
        .sum::<f64>();
    assert!(
        gap.sqrt() < 0.003,
        "run 2 begins {} m from where run 1 ended",
        gap.sqrt()
    );
}

#[test]
fn garbage_and_hostile_messages_are_rejected_counted_and_change_nothing() {
    let s = Setup::new();
    let bus = bus_name("garbage");
    let mut ctl = controller(&bus, &[]);
    let mut watch = Watch::new(&bus);
    let _host = s.host(&bus, &[]);
    let before = watch.until("rules and path", |t| t.rule_sequence == 1 && t.path_id != 0);
    let attacker = Bus::open(&bus).expect("open");
    let rules = attacker.rules_publisher().expect("publisher");
    let good = RuleSetMessage::new(
        99,
        &RuleSet::new(&[Rule {
            kind: RuleKind::VelocityScale,
            target: Target::Straight,
            value: 2.0,
            threshold: 0.0,
        }])
        .expect("rules"),
        0,
    );
    let mut nan = good;
    nan.rules[0].value = f32::NAN;
    let mut format = good;
    format.format = 77;
    let mut kind = good;
    kind.rules[0].kind = 5;
    let mut count = good;
    count.count = u32::MAX;
    for m in [nan, format, kind, count] {
        send(&rules, m).expect("send");
    }
    let paths = attacker.path_publisher().expect("publisher");
    let wp = knack_core::Waypoint {
        position: knack_core::Vec3::new(0.0, 0.0, 0.1),
        orientation: knack_core::Quat::identity(),
        stroke: 0,
        segment: knack_core::SegmentClass::Straight,
        proximity: knack_core::Proximity::NONE,
    };
    let mut chunk = PathChunk::split(42, &[wp, wp])[0];
    chunk.waypoints[1].position[0] = f32::INFINITY;
    send(&paths, chunk).expect("send");
    chunk.waypoints[1].position[0] = 0.5;
    chunk.count = 10_000;
    send(&paths, chunk).expect("send");
    let after = watch.until("six rejections", |t| t.rejected >= 6);
    let settled = watch.until("ticks after", |t| t.loop_tick > after.loop_tick + 100);
    assert_eq!(settled.rejected, 6);
    assert_ne!(settled.faults & fault::REJECTED, 0);
    assert_eq!(
        (settled.rule_sequence, settled.path_id),
        (1, before.path_id),
        "state unchanged"
    );
    assert!(settled.tick > before.tick);
    let report = ctl.stop();
    assert_eq!(report["rejected"], 6);
    assert_eq!(
        report["rules_applied"].as_array().map(Vec::len),
        Some(1),
        "{report}"
    );
}

#[test]
fn stale_shared_memory_of_a_crashed_controller_is_cleaned_at_start() {
    let bus = bus_name("stale");
    // No other node on this bus: the next controller is the one to find the dead node.
    let mut crashed = controller(&bus, &[]);
    let started = Instant::now();
    while shm_files(&bus).is_empty() && started.elapsed() < PATIENCE {
        std::thread::sleep(Duration::from_millis(10));
    }
    std::thread::sleep(Duration::from_millis(200));
    crashed.kill9();
    let leftovers = shm_files(&bus);
    assert!(!leftovers.is_empty(), "kill -9 leaves segments behind");
    let out = controller(&bus, &["--ticks", "300"]).wait();
    assert!(out.status.success());
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).expect("report");
    assert!(report["cleaned_dead_nodes"].as_u64() >= Some(1), "{report}");
    assert_eq!(report["loop_ticks"], 300);
}

fn shm_files(bus: &str) -> Vec<PathBuf> {
    let prefix = format!("knack_{bus}_");
    std::fs::read_dir("/dev/shm")
        .map(|d| {
            d.filter_map(Result::ok)
                .map(|e| e.path())
                .collect::<Vec<_>>()
        })
        .unwrap_or_default()
        .into_iter()
        .filter(|p| {
            p.file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| n.starts_with(&prefix))
        })
        .collect()
}

#[test]
fn the_controllers_log_replays_offline_to_a_bit_identical_trajectory() {
    let s = Setup::new();
    let bus = bus_name("replay");
    let record = s.file("record.mcap");
    let mut ctl = controller(&bus, &["--record", &record]);
    let mut watch = Watch::new(&bus);
    let mut host = s.host(
        &bus,
        &[
            "--update-after",
            "0.5",
            "--rules",
            &s.file("update.json"),
            "--out",
            &s.file("live.csv"),
            "--timeout",
            "30",
        ],
    );
    watch.until("the update", |t| t.rule_sequence == 2);
    watch.until("a second after it", |t| t.tick > 2500);
    let report = ctl.stop();
    let _ = host.wait();
    assert_eq!(
        report["rules_applied"].as_array().map(Vec::len),
        Some(2),
        "{report}"
    );
    let robots = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/");
    run(&[
        "replay",
        &record,
        "--robot",
        &format!("{robots}default.toml"),
    ]);
    // The record carries its robot: another robot file is refused, by the field that differs.
    let other = Command::new(KNACK)
        .args([
            "replay",
            &record,
            "--robot",
            &format!("{robots}paint-line.toml"),
        ])
        .output()
        .expect("run knack");
    let text = String::from_utf8_lossy(&other.stderr);
    assert!(
        !other.status.success() && text.contains("lookahead differs"),
        "{text}"
    );
    run(&["replay", &record, "--out", &s.file("replayed.csv")]);
    // The live telemetry the host wrote and the offline replay agree sample for sample, to the bit.
    let live = std::fs::read_to_string(s.file("live.csv")).expect("live");
    let replayed = std::fs::read_to_string(s.file("replayed.csv")).expect("replayed");
    let rows = |text: &str| -> std::collections::HashMap<String, String> {
        text.lines()
            .skip(1)
            .filter_map(|l| l.split_once(','))
            .map(|(t, rest)| (t.to_string(), rest.to_string()))
            .collect()
    };
    let (live, replayed) = (rows(&live), rows(&replayed));
    assert!(live.len() > 1000, "{} live rows", live.len());
    let mut compared = 0;
    for (t, row) in &live {
        let r = replayed
            .get(t)
            .unwrap_or_else(|| panic!("tick at t={t} missing from the replay"));
        assert_eq!(row, r, "t={t}");
        compared += 1;
    }
    assert!(compared > 1000);
}

#[test]
fn the_host_refuses_a_controller_that_runs_another_robot() {
    // Invariant: a host and a controller with different robot files never run a path
    // together: the host names the first differing field and sends nothing; every telemetry
    // sample carries the controller's robot.
    let s = Setup::new();
    let bus = bus_name("robot");
    let paint_line = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/paint-line.toml");
    let mut ctl = controller(&bus, &["--robot", paint_line]);
    let mut watch = Watch::new(&bus);
    let idle = watch.until("the controller idling", |t| t.loop_tick > 10);
    let robot = knack_formats::read_robot(Path::new(paint_line)).expect("robot file");
    assert_eq!(idle.robot, robot.fingerprint());
    let out = Command::new(KNACK)
        .args(["host", "--model", &model(), "--demo", &s.file("demo.csv")])
        .args([
            "--demo-cad",
            &s.file("l/part.obj"),
            "--path",
            &s.file("l/path.csv"),
        ])
        .args(["--service", &bus, "--timeout", "30"])
        .output()
        .expect("run knack host");
    let text = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success()
            && text.contains(
                "the controller runs another robot: its lookahead is 0.05, this host's is 0.02"
            ),
        "{text}"
    );
    std::thread::sleep(Duration::from_millis(100));
    let after = watch.until("telemetry after the host left", |t| {
        t.loop_tick > idle.loop_tick + 100
    });
    assert_eq!(after.path_id, 0, "no path reached the controller");
    assert_ne!(after.faults & fault::NO_PATH, 0);
    let report = ctl.stop();
    assert_eq!(
        report["rules_applied"].as_array().map(Vec::len),
        Some(0),
        "{report}"
    );
}

#[test]
fn a_host_without_a_controller_says_so_naming_the_bus_and_writes_nothing() {
    // Invariant: with no controller on its bus, the host says so on stderr within a few
    // seconds, naming the bus; at its timeout it fails naming the bus, and --out is not made.
    let s = Setup::new();
    let bus = bus_name("alone");
    let out_file = s.file("alone.csv");
    let started = Instant::now();
    let out = Command::new(KNACK)
        .args(["host", "--model", &model(), "--demo", &s.file("demo.csv")])
        .args(["--demo-cad", &s.file("l/part.obj")])
        .args(["--path", &s.file("l/path.csv"), "--service", &bus])
        .args(["--timeout", "5", "--out", &out_file])
        .output()
        .expect("run knack host");
    let text = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{text}");
    assert!(
        text.contains(&format!("no controller on bus {bus} yet")),
        "a notice within a few seconds: {text}"
    );
    assert!(
        text.contains(&format!("no controller answered on bus {bus} within 5 s")),
        "{text}"
    );
    assert!(started.elapsed() < Duration::from_secs(30), "{text}");
    assert!(!Path::new(&out_file).exists(), "no file without a run");
}

#[test]
fn a_cleanly_closed_bus_leaves_nothing_in_dev_shm() {
    // Invariant: after a controller that ran and stopped on its own, no shared-memory file
    // whose name mentions the bus stays in /dev/shm.
    let bus = bus_name("clean");
    let out = controller(&bus, &["--ticks", "300"]).wait();
    assert!(out.status.success());
    let left = shm_files(&bus);
    assert!(left.is_empty(), "left behind: {left:?}");
}

/// Pids of the processes whose command line holds `needle`.
fn processes_with(needle: &str) -> Vec<u32> {
    std::fs::read_dir("/proc")
        .expect("/proc")
        .filter_map(Result::ok)
        .filter_map(|e| e.file_name().to_str()?.parse::<u32>().ok())
        .filter(|pid| {
            std::fs::read(format!("/proc/{pid}/cmdline")).is_ok_and(|c| {
                String::from_utf8_lossy(&c)
                    .replace('\0', " ")
                    .contains(needle)
            })
        })
        .collect()
}

#[test]
fn sigint_or_sigterm_to_knack_demo_ends_its_controller() {
    // Invariant: once `knack demo` has started its controller, a SIGINT (Ctrl-C) or a SIGTERM
    // to the demo ends the controller too; the demo exits with an error saying it was
    // interrupted.
    use nix::sys::signal::Signal;
    for signal in [Signal::SIGINT, Signal::SIGTERM] {
        let dir = tempfile::tempdir().expect("temp dir");
        let demo = Command::new(KNACK)
            .args(["demo", "--out"])
            .arg(dir.path())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .expect("spawn knack demo");
        let service = format!("--service demo-{}", demo.id());
        let started = Instant::now();
        while processes_with(&service).is_empty() {
            assert!(
                started.elapsed() < PATIENCE,
                "the demo's controller never started"
            );
            std::thread::sleep(Duration::from_millis(20));
        }
        std::thread::sleep(Duration::from_millis(500));
        let pid = nix::unistd::Pid::from_raw(demo.id() as i32);
        nix::sys::signal::kill(pid, signal).expect("signal the demo");
        let out = demo.wait_with_output().expect("wait for the demo");
        let text = String::from_utf8_lossy(&out.stderr);
        assert!(
            !out.status.success() && text.contains("interrupted"),
            "{signal}: {text}"
        );
        let started = Instant::now();
        while !processes_with(&service).is_empty() && started.elapsed() < Duration::from_secs(5) {
            std::thread::sleep(Duration::from_millis(20));
        }
        assert!(
            processes_with(&service).is_empty(),
            "{signal}: the controller outlived the demo"
        );
    }
}

#[test]
fn a_second_controller_on_a_busy_bus_refuses_to_start() {
    // Invariant: one controller per bus. A second one fails at start, naming the bus, and the
    // first runs on untouched.
    let bus = bus_name("busy");
    let mut first = controller(&bus, &[]);
    let mut watch = Watch::new(&bus);
    let idle = watch.until("the first controller idling", |t| t.loop_tick > 10);
    let started = Instant::now();
    let out = Command::new("timeout")
        .args(["30", KNACK, "controller", "--service", &bus])
        .output()
        .expect("run a second controller");
    assert!(
        started.elapsed() < Duration::from_secs(10),
        "it refused at once"
    );
    let text = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && text.contains(&format!("bus {bus} is busy")),
        "{text}"
    );
    watch.until("the first controller running on", |t| {
        t.loop_tick > idle.loop_tick + 100
    });
    first.stop();
}
