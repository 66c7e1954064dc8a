//! Runs knack-core's built-in scenario on a Cortex-M4F and reports, over semihosting, the digest
//! of every output sample's bits and a few sample values, in the same lines `knack scenario
//! --digest` prints on the host. Exits with success, or failure on an error or a panic.
#![no_std]
#![no_main]

use core::fmt::Write;
use core::mem::size_of;
use cortex_m_rt::entry;
use cortex_m_semihosting::{debug, hio};
use knack_core::{scenario, ControlParams, Controller, Path, RuleSet};
use panic_semihosting as _;

#[entry]
fn main() -> ! {
    let status = match run() {
        Ok(()) => debug::EXIT_SUCCESS,
        Err(()) => debug::EXIT_FAILURE,
    };
    debug::exit(status);
    loop {
        cortex_m::asm::wfi();
    }
}

fn run() -> Result<(), ()> {
    let mut out = hio::hstdout()?;
    let mut report = scenario::Report::new();
    match scenario::run(|o| report.observe(o)) {
        Ok(digest) => report.write(digest, &mut out).map_err(|_| ())?,
        Err(e) => {
            let _ = writeln!(out, "scenario failed: {e:?}");
            return Err(());
        }
    }
    let stack = step_stack_depth().map_err(|_| ())?;
    writeln!(out, "stack: step() peak {stack} bytes").map_err(|_| ())?;
    writeln!(
        out,
        "ram: Path<{}> {} bytes, Controller {} bytes, RuleSet {} bytes",
        scenario::WAYPOINTS,
        size_of::<Path<{ scenario::WAYPOINTS }>>(),
        size_of::<Controller>(),
        size_of::<RuleSet>()
    )
    .map_err(|_| ())
}

const PAINT: u32 = 0xdead_beef;
/// Stack painted below the caller's frame; `step()` needs far less.
const PAINTED: usize = 16 * 1024;

/// Peak stack use of a tick: paint the free stack, run the scenario's ticks, and find the
/// lowest word that was overwritten.
fn step_stack_depth() -> Result<usize, scenario::ScenarioError> {
    let path = scenario::path()?;
    let rules = scenario::rules()?;
    let mut c = Controller::at_start(ControlParams::default(), &path)
        .map_err(scenario::ScenarioError::Params)?;
    let top = cortex_m::register::msp::read() as usize - 64;
    let bottom = top - PAINTED;
    for addr in (bottom..top).step_by(4) {
        // SAFETY: the words lie below the live stack pointer (minus a margin), in the stack
        // region no frame uses yet, and no interrupt is enabled that could use it meanwhile.
        unsafe { (addr as *mut u32).write_volatile(PAINT) };
    }
    ticks(&mut c, &path, &rules);
    let lowest = (bottom..top)
        .step_by(4)
        // SAFETY: as above; reading back the words painted there.
        .find(|&addr| unsafe { (addr as *const u32).read_volatile() } != PAINT)
        .unwrap_or(top);
    Ok(top - lowest)
}

#[inline(never)]
fn ticks(c: &mut Controller, path: &Path<{ scenario::WAYPOINTS }>, rules: &RuleSet) {
    for _ in 0..scenario::TICKS {
        core::hint::black_box(c.step(path, rules));
    }
}
