//! The rule vocabulary: an activation condition (a segment class, or the tool's proximity to a
//! skeleton node of the workpiece) plus an override of either the control effort (velocity,
//! force near a node) or the target (orientation). A new rule kind is one variant of
//! [`RuleKind`] and one arm in [`Effect::add`] or [`Reach`].

use crate::path::{Proximity, SegmentClass};
use heapless::Vec;

/// Most rules a [`RuleSet`] holds.
pub const MAX_RULES: usize = 8;

/// Largest proximity threshold accepted, metres.
pub const MAX_THRESHOLD_M: f32 = 1.0;

/// What a rule overrides.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "snake_case"))]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum RuleKind {
    /// Scales the driving (proportional) terms of force and torque by `value` (dimensionless,
    /// 0.1..=3.0): in steady state the speed scales by the same factor, on every robot (the
    /// damping, the body's and the D gains', is not scaled).
    VelocityScale,
    /// Tilts the target orientation by `value` radians (|value| <= 0.6) about the axis
    /// `z × t` (tool axis cross path tangent): positive values lean the spray direction forward,
    /// toward the direction of travel (a push angle), negative values drag.
    OrientationOffset,
    /// Scales the driving (proportional) term of the force, not the torque, by `value`
    /// (dimensionless, 0.1..=3.0) while the tool is closer than `threshold` metres to a
    /// skeleton node of the target's type (`edge` or `crossing`), read from the distances the
    /// path's waypoints were tagged with.
    ProximityScale,
}

impl RuleKind {
    /// Valid range of `value`, inclusive.
    pub fn range(self) -> (f32, f32) {
        match self {
            RuleKind::VelocityScale | RuleKind::ProximityScale => (0.1, 3.0),
            RuleKind::OrientationOffset => (-0.6, 0.6),
        }
    }

    /// The value that leaves execution unchanged.
    pub fn neutral(self) -> f32 {
        match self {
            RuleKind::VelocityScale | RuleKind::ProximityScale => 1.0,
            RuleKind::OrientationOffset => 0.0,
        }
    }

    /// Name as written in rules files.
    pub fn name(self) -> &'static str {
        match self {
            RuleKind::VelocityScale => "velocity_scale",
            RuleKind::OrientationOffset => "orientation_offset",
            RuleKind::ProximityScale => "proximity_scale",
        }
    }

    /// The targets the kind takes: segment classes, or node types for a proximity rule;
    /// `none` for all.
    pub fn targets(self) -> [Target; 3] {
        match self {
            RuleKind::VelocityScale | RuleKind::OrientationOffset => {
                [Target::Straight, Target::Corner, Target::None]
            }
            RuleKind::ProximityScale => [Target::Edge, Target::Crossing, Target::None],
        }
    }
}

/// Which segments a rule acts on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "lowercase"))]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Target {
    /// Straight segments.
    Straight,
    /// Corner segments.
    Corner,
    /// Near a skeleton node of degree 2 or less (a bar's end or bend): proximity rules only.
    Edge,
    /// Near a skeleton node of degree 3 or more (where bars meet): proximity rules only.
    Crossing,
    /// No segment: the rule is inactive.
    None,
}

impl Target {
    fn matches(self, class: SegmentClass) -> bool {
        matches!(
            (self, class),
            (Target::Straight, SegmentClass::Straight) | (Target::Corner, SegmentClass::Corner)
        )
    }

    /// Name as written in rules files.
    pub fn name(self) -> &'static str {
        match self {
            Target::Straight => "straight",
            Target::Corner => "corner",
            Target::Edge => "edge",
            Target::Crossing => "crossing",
            Target::None => "none",
        }
    }
}

/// One rule: when the segment at the lookahead is `target` (or, for a proximity rule, while
/// the tool is within `threshold` of a node of type `target`), apply `kind` with `value`.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Rule {
    /// What the rule overrides.
    pub kind: RuleKind,
    /// Where it acts.
    pub target: Target,
    /// Its parameter, in the kind's unit.
    pub value: f32,
    /// A proximity rule's reach, metres (0..=[`MAX_THRESHOLD_M`]); 0 for the other kinds.
    #[cfg_attr(feature = "serde", serde(default))]
    pub threshold: f32,
}

/// What was wrong with a rule; `index` is its position in the rule list.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum RuleError {
    /// The value is NaN or infinite.
    NotFinite {
        /// Position of the rule in the list.
        index: usize,
        /// Its kind.
        kind: RuleKind,
    },
    /// The value lies outside the kind's range.
    OutOfRange {
        /// Position of the rule in the list.
        index: usize,
        /// Its kind.
        kind: RuleKind,
        /// The value given.
        value: f32,
        /// Smallest valid value.
        min: f32,
        /// Largest valid value.
        max: f32,
    },
    /// The target is not one the kind takes ([`RuleKind::targets`]).
    WrongTarget {
        /// Position of the rule in the list.
        index: usize,
        /// Its kind.
        kind: RuleKind,
        /// The target given.
        target: Target,
    },
    /// A proximity rule's threshold is NaN, negative or beyond [`MAX_THRESHOLD_M`], or another
    /// kind's is not 0.
    Threshold {
        /// Position of the rule in the list.
        index: usize,
        /// Its kind.
        kind: RuleKind,
        /// The threshold given, metres.
        threshold: f32,
    },
    /// More than [`MAX_RULES`] rules.
    TooMany {
        /// [`MAX_RULES`].
        max: usize,
    },
    /// A second rule of one kind on one class: stacked, rules would pass their kind's range
    /// (two 0.6 rad tilts lean the tool 1.2 rad).
    Duplicate {
        /// Position of the second rule in the list.
        index: usize,
        /// Position of the first.
        first: usize,
        /// Their kind.
        kind: RuleKind,
        /// Their target.
        target: Target,
    },
}

impl core::fmt::Display for RuleError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            RuleError::NotFinite { index, kind } => {
                write!(f, "rule {index} ({}): value is not finite", kind.name())
            }
            RuleError::OutOfRange {
                index,
                kind,
                value,
                min,
                max,
            } => write!(
                f,
                "rule {index} ({}): value {value} is outside {min}..={max}",
                kind.name()
            ),
            RuleError::WrongTarget {
                index,
                kind,
                target,
            } => {
                let [a, b, c] = kind.targets().map(Target::name);
                write!(
                    f,
                    "rule {index} ({}): target {} is not one of {a}, {b}, {c}",
                    kind.name(),
                    target.name()
                )
            }
            RuleError::Threshold {
                index,
                kind: RuleKind::ProximityScale,
                threshold,
            } => write!(
                f,
                "rule {index} (proximity_scale): threshold {threshold} m is outside 0..={MAX_THRESHOLD_M} m"
            ),
            RuleError::Threshold {
                index,
                kind,
                threshold,
            } => write!(
                f,
                "rule {index} ({}): threshold {threshold} given; only proximity_scale rules take one",
                kind.name()
            ),
            RuleError::TooMany { max } => write!(f, "more than {max} rules"),
            RuleError::Duplicate {
                index,
                first,
                kind,
                target,
            } => write!(
                f,
                "rule {index} ({}): rule {first} already acts on {}; one rule per kind and target",
                kind.name(),
                target.name()
            ),
        }
    }
}

impl Rule {
    /// A rule with no threshold (a velocity or orientation rule).
    pub const fn new(kind: RuleKind, target: Target, value: f32) -> Self {
        Self {
            kind,
            target,
            value,
            threshold: 0.0,
        }
    }

    /// A proximity rule: force × `factor` within `threshold` metres of a `target` node.
    pub const fn proximity(target: Target, factor: f32, threshold: f32) -> Self {
        Self {
            kind: RuleKind::ProximityScale,
            target,
            value: factor,
            threshold,
        }
    }

    /// Checks the target against the kind's, the value against the kind's range and the
    /// threshold against the kind's.
    pub fn validate(&self, index: usize) -> Result<(), RuleError> {
        if !self.kind.targets().contains(&self.target) {
            return Err(RuleError::WrongTarget {
                index,
                kind: self.kind,
                target: self.target,
            });
        }
        let threshold_ok = match self.kind {
            RuleKind::ProximityScale => (0.0..=MAX_THRESHOLD_M).contains(&self.threshold),
            _ => self.threshold == 0.0,
        };
        if !threshold_ok {
            return Err(RuleError::Threshold {
                index,
                kind: self.kind,
                threshold: self.threshold,
            });
        }
        let (min, max) = self.kind.range();
        if !self.value.is_finite() {
            return Err(RuleError::NotFinite {
                index,
                kind: self.kind,
            });
        }
        if self.value < min || self.value > max {
            return Err(RuleError::OutOfRange {
                index,
                kind: self.kind,
                value: self.value,
                min,
                max,
            });
        }
        Ok(())
    }
}

/// Bit `i` set means rule `i` of the set acted on this tick.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct RuleMask(u8);

impl RuleMask {
    /// The raw bits.
    pub fn bits(self) -> u8 {
        self.0
    }

    /// True when rule `index` acted.
    pub fn contains(self, index: usize) -> bool {
        index < MAX_RULES && self.0 & (1 << index) != 0
    }

    fn with(self, index: usize) -> Self {
        Self(self.0 | 1u8.checked_shl(index as u32).unwrap_or(0))
    }

    fn without_kind(self, rules: &[Rule], kind: RuleKind) -> Self {
        let mut bits = self.0;
        for (i, r) in rules.iter().enumerate() {
            if r.kind == kind {
                bits &= !1u8.checked_shl(i as u32).unwrap_or(0);
            }
        }
        Self(bits)
    }
}

/// The combined override for one segment class.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Effect {
    /// Factor on force and torque.
    pub effort_scale: f32,
    /// Tilt about the path-relative axis, radians.
    pub tilt: f32,
    /// Which rules contributed.
    pub acted: RuleMask,
    /// cos and sin of tilt / 2, worked out once per rule set.
    pub(crate) tilt_half: (f32, f32),
    /// √max(effort_scale, 1): how much the controller raises the rotation's damping.
    pub(crate) damping_gain: f32,
}

impl Effect {
    const NEUTRAL: Effect = Effect {
        effort_scale: 1.0,
        tilt: 0.0,
        acted: RuleMask(0),
        tilt_half: (1.0, 0.0),
        damping_gain: 1.0,
    };

    /// Adds rule `index`. Target overrides compose in sequence (a straight's tilt and a
    /// corner's never meet: one class is in force at a time); effort overrides never compound:
    /// the largest deviation from 1 wins.
    fn add(mut self, rules: &[Rule], index: usize, rule: &Rule) -> Self {
        match rule.kind {
            RuleKind::VelocityScale => {
                if (rule.value - 1.0).abs() > (self.effort_scale - 1.0).abs() {
                    self.effort_scale = rule.value;
                    self.acted = self
                        .acted
                        .without_kind(rules, RuleKind::VelocityScale)
                        .with(index);
                }
            }
            RuleKind::OrientationOffset => {
                self.tilt += rule.value;
                self.acted = self.acted.with(index);
            }
            // Proximity rules act through the set's reaches, not a class's effect.
            RuleKind::ProximityScale => {}
        }
        self
    }
}

/// A proximity rule as the tick reads it: its force factor, its threshold (0: no rule, since
/// the tagged distances are never negative) and its bit.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Reach {
    factor: f32,
    within: f32,
    bit: RuleMask,
}

impl Reach {
    const NONE: Reach = Reach {
        factor: 1.0,
        within: 0.0,
        bit: RuleMask(0),
    };

    fn of(rules: &[Rule], target: Target) -> Self {
        rules
            .iter()
            .enumerate()
            .find(|(_, r)| r.kind == RuleKind::ProximityScale && r.target == target)
            .map_or(Self::NONE, |(i, r)| Reach {
                factor: r.value,
                within: r.threshold,
                bit: RuleMask::default().with(i),
            })
    }

    /// The factor and bit in force at `distance`: this rule's when it reaches that far and
    /// deviates from 1 more than `scale`, else `scale` and `acted` unchanged.
    fn over(self, distance: f32, scale: f32, acted: RuleMask) -> (f32, RuleMask) {
        if distance < self.within && (self.factor - 1.0).abs() > (scale - 1.0).abs() {
            (self.factor, self.bit)
        } else {
            (scale, acted)
        }
    }
}

impl Effect {
    /// The values a tick reads, worked out once per rule set.
    fn precomputed(mut self) -> Self {
        let half = 0.5 * self.tilt;
        self.tilt_half = (libm::cosf(half), libm::sinf(half));
        self.damping_gain = libm::sqrtf(self.effort_scale.max(1.0));
        self
    }
}

/// A validated set of at most [`MAX_RULES`] rules, with its effect per segment class worked out
/// once, so applying it costs a lookup per tick.
#[derive(Clone, Debug, PartialEq)]
pub struct RuleSet {
    rules: Vec<Rule, MAX_RULES>,
    straight: Effect,
    corner: Effect,
    edge: Reach,
    crossing: Reach,
}

impl Default for RuleSet {
    fn default() -> Self {
        Self::empty()
    }
}

impl RuleSet {
    /// No rules: the path runs at nominal speed and orientation.
    pub const fn empty() -> Self {
        Self {
            rules: Vec::new(),
            straight: Effect::NEUTRAL,
            corner: Effect::NEUTRAL,
            edge: Reach::NONE,
            crossing: Reach::NONE,
        }
    }

    /// Validates every rule; the whole set is refused if any rule is invalid, or if two act
    /// with one kind on one class (inactive rules, target `none`, may repeat). So a class's
    /// effect never passes a kind's range: its tilt is within ±0.6 rad, its factor within
    /// 0.1..=3.
    pub fn new(rules: &[Rule]) -> Result<Self, RuleError> {
        let mut set = Self::empty();
        for (index, rule) in rules.iter().enumerate() {
            rule.validate(index)?;
            let same = |r: &Rule| r.kind == rule.kind && r.target == rule.target;
            if let Some(first) = set.rules.iter().position(same) {
                if rule.target != Target::None {
                    return Err(RuleError::Duplicate {
                        index,
                        first,
                        kind: rule.kind,
                        target: rule.target,
                    });
                }
            }
            set.rules
                .push(*rule)
                .map_err(|_| RuleError::TooMany { max: MAX_RULES })?;
        }
        set.straight = set.effect_on(SegmentClass::Straight);
        set.corner = set.effect_on(SegmentClass::Corner);
        set.edge = Reach::of(&set.rules, Target::Edge);
        set.crossing = Reach::of(&set.rules, Target::Crossing);
        Ok(set)
    }

    fn effect_on(&self, class: SegmentClass) -> Effect {
        self.rules
            .iter()
            .enumerate()
            .filter(|(_, r)| r.target.matches(class))
            .fold(Effect::NEUTRAL, |e, (i, r)| e.add(&self.rules, i, r))
            .precomputed()
    }

    /// The rules, in order.
    pub fn rules(&self) -> &[Rule] {
        &self.rules
    }

    /// The smallest speed factor any segment runs at: the least velocity scale acting on a
    /// class or proximity factor acting near a node, or 1 if none slows one down.
    pub fn slowest_factor(&self) -> f32 {
        let near = [self.edge, self.crossing].map(|r| if r.within > 0.0 { r.factor } else { 1.0 });
        [self.straight.effort_scale, self.corner.effort_scale]
            .into_iter()
            .chain(near)
            .fold(1.0, f32::min)
    }

    /// The factor on the force's driving term, and the rules acting, where the tool's tagged
    /// distances are `near` and its segment's effect is `effect`: per quantity the largest
    /// deviation from 1 wins and rules never compound, so the force takes the class's
    /// velocity scale or a proximity factor, whichever is farther from 1 (the torque keeps the
    /// velocity scale). Two comparisons a reach: constant work per tick.
    pub fn force_scale(&self, effect: &Effect, near: &Proximity) -> (f32, RuleMask) {
        let (factor, bit) = self.edge.over(near.edge, 1.0, RuleMask(0));
        let (factor, bit) = self.crossing.over(near.crossing, factor, bit);
        if (factor - 1.0).abs() > (effect.effort_scale - 1.0).abs() {
            // The class's rules still act (on the torque, the tilt) when a proximity wins.
            (factor, RuleMask(effect.acted.0 | bit.0))
        } else {
            (effect.effort_scale, effect.acted)
        }
    }

    /// The combined effect on a segment; `None` (transit, hold) is always neutral.
    pub fn effect(&self, segment: Option<SegmentClass>) -> Effect {
        match segment {
            Some(SegmentClass::Straight) => self.straight,
            Some(SegmentClass::Corner) => self.corner,
            None => Effect::NEUTRAL,
        }
    }
}

impl core::error::Error for RuleError {}
