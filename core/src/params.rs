//! Controller and rigid-body parameters, SI units. Defaults are the paper's reference setting
//! (mass 5, inertia 2·I, damping 20 / 4, gains 40 / 10, lookahead 20 mm) in metres, at 1 kHz.

/// The tool modelled as a rigid body.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default, deny_unknown_fields))]
pub struct RigidBody {
    /// Mass, kg.
    pub mass: f32,
    /// Principal moments of inertia in the tool frame, kg·m².
    pub inertia: [f32; 3],
    /// Linear viscous damping, N·s/m.
    pub linear_damping: f32,
    /// Angular viscous damping, N·m·s/rad.
    pub angular_damping: f32,
}

impl Default for RigidBody {
    fn default() -> Self {
        Self {
            mass: 5.0,
            inertia: [2.0; 3],
            linear_damping: 20.0,
            angular_damping: 4.0,
        }
    }
}

/// Everything the controller needs besides the path and the rules.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default, deny_unknown_fields))]
pub struct ControlParams {
    /// Control rate, ticks per second. dt = 1 / rate_hz.
    pub rate_hz: u32,
    /// Lookahead arc length, metres. Nominal speed is kp_linear · lookahead / linear_damping.
    pub lookahead: f32,
    /// Proportional gain on position error, N/m.
    pub kp_linear: f32,
    /// Derivative gain on linear velocity, N·s/m (the reference setting uses the body's own
    /// damping instead: 0).
    pub kd_linear: f32,
    /// Proportional gain on the rotation-vector error, N·m/rad.
    pub kp_angular: f32,
    /// Derivative gain on angular velocity, N·m·s/rad (reference: 0).
    pub kd_angular: f32,
    /// Distance to a stroke's end (or start) under which it counts as reached, metres.
    pub arrival_tolerance: f32,
    /// Time without progress along the path after which `Output::stalled` is set, seconds, at
    /// the nominal pace; a rule that slows the tool by a factor s < 1 stretches it by 1 / s.
    pub stall_timeout: f32,
    /// The tool.
    pub body: RigidBody,
}

impl Default for ControlParams {
    fn default() -> Self {
        Self {
            rate_hz: 1000,
            lookahead: 0.020,
            kp_linear: 40.0,
            kd_linear: 0.0,
            kp_angular: 10.0,
            kd_angular: 0.0,
            arrival_tolerance: 0.001,
            stall_timeout: 2.0,
            body: RigidBody::default(),
        }
    }
}

/// Which parameter is unusable.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum ParamError {
    /// Zero, negative, NaN or infinite where a positive number is needed.
    NotPositive(&'static str),
    /// Negative, NaN or infinite where a non-negative number is needed.
    Negative(&'static str),
    /// rate_hz outside 10..=100_000.
    Rate,
    /// The rate is too low for these gains: RK4 would leave its accurate region. The named
    /// ratio is the mode whose rate λ breaks `dt · λ <= 1` at the largest effort scale (3);
    /// RK4 stays stable up to about 2.8, so this keeps a wide margin.
    TooStiff(&'static str),
}

impl core::fmt::Display for ParamError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            ParamError::NotPositive(name) => write!(f, "{name} must be positive and finite"),
            ParamError::Negative(name) => write!(f, "{name} must be non-negative and finite"),
            ParamError::Rate => write!(f, "rate_hz must lie in 10..=100000"),
            ParamError::TooStiff(name) => {
                write!(
                    f,
                    "{name} is too stiff for rate_hz: raise the rate or lower the gain"
                )
            }
        }
    }
}

/// How many real-valued parameters a robot has ([`ControlParams::fields`]).
pub const FIELDS: usize = 13;

/// Largest effort scale a rule may apply (see [`crate::RuleKind::range`]).
const MAX_EFFORT_SCALE: f32 = 3.0;

impl ControlParams {
    /// Time step, seconds.
    pub fn dt(&self) -> f32 {
        1.0 / self.rate_hz as f32
    }

    /// [`Self::stall_timeout`] in ticks when the slowest speed factor in force is `slowest`:
    /// every motion under effort s < 1 (the approach to a stroke's end included, whose time
    /// constant is (damping + kd) / (s · kp)) takes 1 / s times as long.
    pub fn stall_ticks(&self, slowest: f32) -> u32 {
        let stretch = if slowest > 0.0 && slowest < 1.0 {
            slowest
        } else {
            1.0
        };
        let ticks = self.stall_timeout * self.rate_hz as f32 / stretch;
        if ticks < u32::MAX as f32 {
            ticks as u32
        } else {
            u32::MAX
        }
    }

    /// Steady-state straight-line speed with no rules, m/s.
    pub fn nominal_speed(&self) -> f32 {
        self.kp_linear * self.lookahead / (self.body.linear_damping + self.kd_linear)
    }

    /// The first parameter (by its name in a robot file) whose value differs from `other`'s,
    /// bit for bit; `None` when the two robots are the same.
    pub fn first_difference(&self, other: &Self) -> Option<&'static str> {
        if self.rate_hz != other.rate_hz {
            return Some("rate_hz");
        }
        self.fields()
            .iter()
            .zip(other.fields().iter())
            .find(|((_, x), (_, y))| x.to_bits() != y.to_bits())
            .map(|((name, _), _)| *name)
    }

    /// FNV-1a digest of every parameter's bits (the rate, then [`Self::fields`] in order): two
    /// robots have the same fingerprint when they are the same robot. Records, dataset
    /// manifests, model metadata and the controller's heartbeat carry it.
    pub fn fingerprint(&self) -> u64 {
        let mut digest = crate::Fnv64::new();
        digest.write(&self.rate_hz.to_le_bytes());
        for (_, value) in self.fields() {
            digest.write_f32(value);
        }
        digest.finish()
    }

    /// Every real-valued parameter with its name in a robot file, in the order
    /// [`Self::with_fields`] takes them. The `kd_` gains may be 0; every other one must be
    /// positive.
    pub fn fields(&self) -> [(&'static str, f32); FIELDS] {
        let b = &self.body;
        [
            ("lookahead", self.lookahead),
            ("kp_linear", self.kp_linear),
            ("kd_linear", self.kd_linear),
            ("kp_angular", self.kp_angular),
            ("kd_angular", self.kd_angular),
            ("arrival_tolerance", self.arrival_tolerance),
            ("stall_timeout", self.stall_timeout),
            ("body.mass", b.mass),
            ("body.inertia[0]", b.inertia[0]),
            ("body.inertia[1]", b.inertia[1]),
            ("body.inertia[2]", b.inertia[2]),
            ("body.linear_damping", b.linear_damping),
            ("body.angular_damping", b.angular_damping),
        ]
    }

    /// The robot at `rate_hz` with the values of [`Self::fields`], in its order (how the wire
    /// carries a robot); not validated.
    pub fn with_fields(rate_hz: u32, values: [f32; FIELDS]) -> Self {
        let [lookahead, kp_linear, kd_linear, kp_angular, kd_angular, arrival_tolerance, stall_timeout, mass, i0, i1, i2, linear_damping, angular_damping] =
            values;
        Self {
            rate_hz,
            lookahead,
            kp_linear,
            kd_linear,
            kp_angular,
            kd_angular,
            arrival_tolerance,
            stall_timeout,
            body: RigidBody {
                mass,
                inertia: [i0, i1, i2],
                linear_damping,
                angular_damping,
            },
        }
    }

    /// Checks signs, finiteness and that every mode is resolved by the step.
    pub fn validate(&self) -> Result<(), ParamError> {
        if !(10..=100_000).contains(&self.rate_hz) {
            return Err(ParamError::Rate);
        }
        let b = &self.body;
        let fields = self.fields();
        let may_be_zero = |name: &str| name.starts_with("kd_");
        let not_positive = fields
            .iter()
            .filter(|(name, _)| !may_be_zero(name))
            .find(|(_, v)| !(v.is_finite() && *v > 0.0));
        if let Some((name, _)) = not_positive {
            return Err(ParamError::NotPositive(name));
        }
        let negative = fields
            .iter()
            .filter(|(name, _)| may_be_zero(name))
            .find(|(_, v)| !(v.is_finite() && *v >= 0.0));
        if let Some((name, _)) = negative {
            return Err(ParamError::Negative(name));
        }
        let dt = self.dt();
        let s = MAX_EFFORT_SCALE;
        let min_inertia = b.inertia[0].min(b.inertia[1]).min(b.inertia[2]);
        let modes = [
            (
                "kp_linear / body.mass",
                libm::sqrtf(s * self.kp_linear / b.mass),
            ),
            (
                "(body.linear_damping + kd_linear) / body.mass",
                (b.linear_damping + self.kd_linear) / b.mass,
            ),
            (
                "kp_angular / body.inertia",
                libm::sqrtf(s * self.kp_angular / min_inertia),
            ),
            (
                "(body.angular_damping + kd_angular) / body.inertia",
                libm::sqrtf(s) * (b.angular_damping + self.kd_angular) / min_inertia,
            ),
        ];
        match modes.iter().find(|(_, rate)| dt * rate > 1.0) {
            Some((name, _)) => Err(ParamError::TooStiff(name)),
            None => Ok(()),
        }
    }
}

impl core::error::Error for ParamError {}
