//! Runs a path and rules through knack-core, tick by tick, until the path is done.

use knack_core::{
    ControlParams, Controller, Output, ParamError, Path, Pose, RuleMask, RuleSet, Vec3,
};

/// Why a simulation stopped short.
#[derive(Debug, thiserror::Error)]
pub enum SimulateError {
    #[error("controller parameters: {0}")]
    Params(#[from] ParamError),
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

/// Every output from tick 0 (at rest on the path's first waypoint) until the path is done,
/// within `max_seconds`.
pub fn simulate<const N: usize>(
    path: &Path<N>,
    rules: &RuleSet,
    params: ControlParams,
    max_seconds: f64,
) -> Result<Vec<Output>, SimulateError> {
    let mut controller = Controller::at_start(params, path)?;
    let max_ticks = (max_seconds * f64::from(params.rate_hz)) as u64;
    let mut outputs = vec![at_rest(&controller)];
    for _ in 0..max_ticks {
        let out = controller.step(path, rules);
        outputs.push(out);
        if out.done {
            return Ok(outputs);
        }
    }
    Err(SimulateError::Unfinished(max_seconds))
}
