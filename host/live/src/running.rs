//! The controller as the loop runs it, and the one place that decides when a rule set or a
//! path takes effect: [`Running::apply`], at the boundary between two ticks. The live loop
//! calls it with what arrived over shared memory, the offline replay with what its record
//! says arrived, so the two cannot disagree.

use crate::HostPath;
use knack_core::{ControlParams, Controller, Output, ParamError, Pose, RuleSet};

/// The rules and the path in force, and the core controller (made when the first path
/// arrives: at rest on its first waypoint, or where a restarted controller's robot is).
pub struct Running {
    params: ControlParams,
    rules: RuleSet,
    rule_sequence: u64,
    path: Box<HostPath>,
    path_id: u64,
    controller: Option<Controller>,
}

/// What arrived between two ticks. A path is handed over by swapping boxes: the caller's box
/// gets the previous path back (no copy, no allocation).
#[derive(Default)]
pub struct Arrivals<'a> {
    /// A rule set and its sequence number.
    pub rules: Option<(u64, RuleSet)>,
    /// A complete path and its id.
    pub path: Option<(u64, &'a mut Box<HostPath>)>,
    /// Where the robot is and the waypoint it goes on from, if this controller was restarted
    /// part-way along the path that arrives: used when that path makes the core controller.
    pub resume: Option<(Pose, u32)>,
}

/// What took effect at a tick boundary.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Took {
    /// The core tick at whose start it took effect (0 before the first path).
    pub tick: u64,
    /// The sequence of the rule set that took effect.
    pub rules: Option<u64>,
    /// The id of the path that took effect.
    pub path: Option<u64>,
    /// The resume point the core controller was made with.
    pub resumed: Option<(Pose, u32)>,
}

impl Running {
    /// Nothing in force yet; `params` are validated here.
    pub fn new(params: ControlParams) -> Result<Self, ParamError> {
        params.validate()?;
        Ok(Self {
            params,
            rules: RuleSet::empty(),
            rule_sequence: 0,
            path: Box::default(),
            path_id: 0,
            controller: None,
        })
    }

    /// Applies what arrived, rules before a path, in force from the next [`Self::step`].
    pub fn apply(&mut self, arrived: Arrivals<'_>) -> Result<Took, ParamError> {
        let mut took = Took {
            tick: self.tick(),
            ..Took::default()
        };
        if let Some((sequence, rules)) = arrived.rules {
            self.rules = rules;
            self.rule_sequence = sequence;
            took.rules = Some(sequence);
        }
        if let Some((id, path)) = arrived.path {
            std::mem::swap(&mut self.path, path);
            self.path_id = id;
            took.path = Some(id);
            if self.controller.is_none() {
                self.controller = Some(match arrived.resume {
                    Some((at, next)) => Controller::resume(self.params, &self.path, at, next)?,
                    None => Controller::at_start(self.params, &self.path)?,
                });
                took.resumed = arrived.resume;
            }
        }
        Ok(took)
    }

    /// One tick of the core on what is in force; `None` until a path has arrived.
    pub fn step(&mut self) -> Option<Output> {
        let path = &self.path;
        let rules = &self.rules;
        self.controller.as_mut().map(|c| c.step(&**path, rules))
    }

    /// Core ticks completed.
    pub fn tick(&self) -> u64 {
        self.controller.as_ref().map_or(0, Controller::tick)
    }

    pub fn params(&self) -> &ControlParams {
        &self.params
    }

    pub fn rules(&self) -> &RuleSet {
        &self.rules
    }

    /// Sequence of the rule set in force (0: none yet).
    pub fn rule_sequence(&self) -> u64 {
        self.rule_sequence
    }

    /// Id of the path in force (0: none yet).
    pub fn path_id(&self) -> u64 {
        self.path_id
    }

    /// True until the first path arrived.
    pub fn idle(&self) -> bool {
        self.controller.is_none()
    }
}
