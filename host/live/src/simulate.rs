//! Runs a path and rules through knack-core offline, tick by tick, until the path is done.

use knack_core::{
    time_bound, ControlParams, Controller, Output, ParamError, Path, Pose, RuleMask, RuleSet, Vec3,
};

/// Why a simulation stopped short.
#[derive(Debug, thiserror::Error)]
pub enum SimulateError {
    #[error("controller parameters: {0}")]
    Params(ParamError),
    #[error(
        "the path was not finished after {0:.0} s of simulated time (its bound from length, \
         nominal speed and slowest factor; raise it with --max-seconds)"
    )]
    Unfinished(f64),
    #[error(
        "the tool stalled at {seconds:.3} s: no progress for the stall timeout at waypoint \
         {waypoint} (stroke {stroke}, {arc:.4} m along it)"
    )]
    Stalled {
        seconds: f64,
        waypoint: u32,
        stroke: u16,
        arc: f64,
    },
}

/// How long [`simulate`] runs before it gives up, seconds: `max_seconds` if given, else the
/// core's [`time_bound`] for the path, rules and parameters.
pub fn give_up_seconds<const N: usize>(
    path: &Path<N>,
    rules: &RuleSet,
    params: &ControlParams,
    max_seconds: Option<f64>,
) -> f64 {
    max_seconds.unwrap_or_else(|| f64::from(time_bound(params, path, rules)))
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
        proximity: knack_core::Proximity::NONE,
        done: false,
        waypoint: 0,
        stalled: false,
    }
}

/// Runs `path` with `rules` from rest on its first waypoint until it is done, within
/// [`give_up_seconds`]; `visit` sees every output from tick 0 (the state at rest) on. A stall
/// (`Output::stalled`) stops the run with the waypoint it happened at. Returns the ticks run.
pub fn simulate<const N: usize>(
    path: &Path<N>,
    rules: &RuleSet,
    params: ControlParams,
    max_seconds: Option<f64>,
    mut visit: impl FnMut(&Output),
) -> Result<u64, SimulateError> {
    let mut controller = Controller::at_start(params, path).map_err(SimulateError::Params)?;
    let limit = give_up_seconds(path, rules, &params, max_seconds);
    let max_ticks = (limit * f64::from(params.rate_hz)).ceil() as u64;
    visit(&at_rest(&controller));
    for _ in 0..max_ticks {
        let out = controller.step(path, rules);
        visit(&out);
        if out.done {
            return Ok(out.tick);
        }
        if out.stalled {
            return Err(stalled(path, &params, &out));
        }
    }
    Err(SimulateError::Unfinished(limit))
}

fn stalled<const N: usize>(path: &Path<N>, params: &ControlParams, out: &Output) -> SimulateError {
    SimulateError::Stalled {
        seconds: out.tick as f64 / f64::from(params.rate_hz),
        waypoint: out.waypoint,
        stroke: out.stroke,
        arc: path.arc_length(out.waypoint as usize).unwrap_or(0.0),
    }
}

/// Every output of [`simulate`], kept.
pub fn simulate_all<const N: usize>(
    path: &Path<N>,
    rules: &RuleSet,
    params: ControlParams,
    max_seconds: Option<f64>,
) -> Result<Vec<Output>, SimulateError> {
    let mut outputs = Vec::new();
    simulate(path, rules, params, max_seconds, |o| outputs.push(*o))?;
    Ok(outputs)
}

#[cfg(test)]
mod tests {
    use super::*;
    use knack_core::{Proximity, Quat, Rule, RuleKind, SegmentClass, Target, Waypoint};

    fn line(length: f32) -> Box<Path<16_384>> {
        let down = Quat::from_axis_angle(&Vec3::x_axis(), core::f32::consts::PI);
        let n = (length / 0.002).round() as usize;
        let mut path: Box<Path<16_384>> = Box::default();
        for i in 0..=n {
            path.push(Waypoint {
                position: Vec3::new(0.002 * i as f32, 0.0, 0.0),
                orientation: down,
                stroke: 0,
                segment: SegmentClass::Straight,
                proximity: Proximity::NONE,
            })
            .unwrap();
        }
        path
    }

    /// Invariant: a legal run slower than the old fixed 3,600 s finishes within the path's
    /// own bound (16 m at 0.1 × 0.04 m/s is 4,000 s).
    #[test]
    fn a_slow_long_run_finishes_within_its_own_bound() {
        let path = line(16.0);
        let rules = RuleSet::new(&[Rule {
            kind: RuleKind::VelocityScale,
            target: Target::Straight,
            value: 0.1,
            threshold: 0.0,
        }])
        .unwrap();
        let ticks = simulate(&*path, &rules, ControlParams::default(), None, |_| {}).unwrap();
        assert!(ticks > 3_600_000, "{ticks} ticks");
    }

    /// Invariant: a tool that cannot progress (a pull of 1e-7 m/s) is reported as a stall at
    /// its waypoint, not run to the give-up time.
    #[test]
    fn a_stalled_tool_stops_the_run_with_its_waypoint() {
        let path = line(0.1);
        let params = ControlParams {
            kp_linear: 1e-4,
            ..ControlParams::default()
        };
        let e = simulate(&*path, &RuleSet::empty(), params, None, |_| {}).unwrap_err();
        match &e {
            SimulateError::Stalled {
                seconds, waypoint, ..
            } => {
                assert_eq!(*waypoint, 0);
                assert!(*seconds < 3.0, "{seconds}");
            }
            other => panic!("{other}"),
        }
        assert!(e.to_string().contains("waypoint 0"), "{e}");
    }
}
