//! Runs a path and rules through knack-core offline, tick by tick, until the path is done.

use knack_core::{
    ControlParams, Controller, Output, ParamError, Path, Pose, RuleMask, RuleSet, Vec3,
};

/// Default give-up time of `knack simulate` and the demo, seconds of simulated time.
pub const GIVE_UP_SECONDS: f64 = 3600.0;
/// Give-up time of demonstrations and transfer runs, seconds: the slowest rules (0.1 of the
/// nominal speed) on the longest generated paths.
pub const DEMONSTRATION_GIVE_UP_SECONDS: f64 = 20_000.0;

/// Why a simulation stopped short.
#[derive(Debug, thiserror::Error)]
pub enum SimulateError {
    #[error("controller parameters: {0}")]
    Params(ParamError),
    #[error("the path was not finished after {0} s of simulated time")]
    Unfinished(f64),
}

/// The state at tick 0, at rest on the path's start, as an output sample.
fn at_rest(controller: &Controller) -> Output {
    let s = controller.state();
    let pose = Pose {
        position: s.position,
        orientation: s.orientation,
    };
    Output {
        tick: 0,
        pose,
        velocity: Vec3::zeros(),
        angular_velocity: Vec3::zeros(),
        speed: 0.0,
        reference: pose,
        segment: None,
        stroke: 0,
        rules_acted: RuleMask::default(),
        done: false,
    }
}

/// Runs `path` with `rules` from rest on its first waypoint until it is done, within
/// `max_seconds`; `visit` sees every output from tick 0 (the state at rest) on. Returns the
/// ticks run.
pub fn simulate<const N: usize>(
    path: &Path<N>,
    rules: &RuleSet,
    params: ControlParams,
    max_seconds: f64,
    mut visit: impl FnMut(&Output),
) -> Result<u64, SimulateError> {
    let mut controller = Controller::at_start(params, path).map_err(SimulateError::Params)?;
    let max_ticks = (max_seconds * f64::from(params.rate_hz)) as u64;
    visit(&at_rest(&controller));
    for _ in 0..max_ticks {
        let out = controller.step(path, rules);
        visit(&out);
        if out.done {
            return Ok(out.tick);
        }
    }
    Err(SimulateError::Unfinished(max_seconds))
}

/// Every output of [`simulate`], kept.
pub fn simulate_all<const N: usize>(
    path: &Path<N>,
    rules: &RuleSet,
    params: ControlParams,
    max_seconds: f64,
) -> Result<Vec<Output>, SimulateError> {
    let mut outputs = Vec::new();
    simulate(path, rules, params, max_seconds, |o| outputs.push(*o))?;
    Ok(outputs)
}
