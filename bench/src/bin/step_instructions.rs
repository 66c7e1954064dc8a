//! Runs the built-in scenario's ticks through one non-inlined function, for instruction counts:
//! `valgrind --tool=callgrind --toggle-collect='*count_tick*' target/release/step_instructions`
//! counts `step()` alone; divide the total by the ticks printed.
use knack_core::{scenario, ControlParams, Controller, Output, Path, RuleSet};

#[inline(never)]
fn count_tick(c: &mut Controller, path: &Path<{ scenario::WAYPOINTS }>, rules: &RuleSet) -> Output {
    c.step(path, rules)
}

fn main() {
    let path = scenario::path().expect("built-in path");
    let rules = scenario::rules().expect("built-in rules");
    let mut c = Controller::at_start(ControlParams::default(), &path).expect("default params");
    let mut digest = knack_core::Fnv64::new();
    for _ in 0..scenario::TICKS {
        digest.write_output(&count_tick(&mut c, &path, &rules));
    }
    println!("ticks: {}", scenario::TICKS);
    println!("digest: 0x{:016x}", digest.finish());
}
