//! Rule inference: the trainer's ONNX model, loaded once by tract into an optimised plan.
//!
//! The model's metadata says which features and point clouds it was trained on; loading checks
//! it against this build (format, feature names, sample spacing, cloud sampling) and checks the
//! graph's inputs and outputs, so a wrong or stale model fails at load with a reason rather
//! than giving silent nonsense. Features and clouds come from the same Rust code that produced
//! the training data.
//!
//! The graph is cut at its `cad_embedding` output into two parts: the CAD branch, which depends
//! only on the workpiece ([`RuleModel::embed`], once per workpiece), and the rest
//! ([`RuleModel::infer_embedded`], once per demonstration).
//!
//! The demonstration part runs on plans optimised for a concrete length: a demonstration is
//! padded (features and mask zero, as in a training batch, which the graph masks out exactly)
//! to the next multiple of [`LENGTH_BUCKET`] steps, and each such length gets its plan the
//! first time it is seen. tract picks its matrix kernels and reduction paths by the shapes it
//! knows, and a concrete length runs faster than a symbolic one (BENCHMARKS.md). There are at
//! most as many plans as multiples of the bucket up to the longest demonstration seen.

use crate::features::{
    features, pace_warning, prepare_phases, proximity_steady_state, proximity_threshold,
    straight_pace, straight_steady_state, travel, NodeReach, Pace, FEATURES, FEATURE_NAMES,
    MAX_TRAVEL, SAMPLE_SPACING,
};
use crate::labels::{target_of, NONE, PROXIMITY_CLASSES};
use knack_core::{Rule, RuleKind, Target, MAX_THRESHOLD_M};
use knack_formats::{Mesh, Sample};
use knack_geometry::{Cloud, CloudSpec};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use tract_onnx::prelude::*;

/// The model format this build writes (`train/knack_train/export.py`): a velocity, an
/// orientation and a proximity head. It also reads [`FORMAT_WITHOUT_PROXIMITY`].
pub const FORMAT: &str = "knack-rules/5";
/// The format before the proximity head (0.9.0's models): two rules, six features.
pub const FORMAT_WITHOUT_PROXIMITY: &str = "knack-rules/4";
const INPUTS: [&str; 7] = [
    "features",
    "mask",
    "points",
    "sa1_centroids",
    "sa1_groups",
    "sa2_centroids",
    "sa2_groups",
];
const OUTPUTS: [&str; 5] = [
    "velocity_logits",
    "orientation_logits",
    "proximity_logits",
    "values",
    "cad_embedding",
];

/// Seed of the point cloud sampled from a workpiece's mesh at inference.
pub const CLOUD_SEED: u64 = 0;

/// Demonstrations are padded to a multiple of this many steps, one optimised plan per multiple.
pub const LENGTH_BUCKET: usize = 64;

#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    #[error("{file}: not a readable ONNX model: {what}")]
    Unreadable { file: PathBuf, what: String },
    #[error("{file}: incompatible model: {what}")]
    Incompatible { file: PathBuf, what: String },
    #[error("inference failed: {0}")]
    Run(String),
    #[error("the demonstration has {0} feature rows; at least 2 are needed")]
    TooShort(usize),
    #[error("the demonstration's samples travel only {:.1} mm in all, too little to read rules from (are its positions in metres? see --units)", metres * 1e3)]
    TooLittle { metres: f64 },
    #[error("the demonstration's samples travel {metres:.0} m in all, more than the {limit:.0} m knack prepares (are its positions in millimetres? declare them: --units mm)")]
    TooLong { metres: f64, limit: f64 },
}

type Plan = std::sync::Arc<TypedRunnableModel>;

/// A loaded rule-inference model: the graph cut at the CAD embedding into two parts, one run
/// once per workpiece (the point cloud to its embedding), one per demonstration (features and
/// the embedding to rules; a plan per padded length, made when first needed).
pub struct RuleModel {
    cad: Plan,
    rules: TypedModel,
    steps: Symbol,
    plans: Mutex<HashMap<usize, Plan>>,
    cloud: CloudSpec,
    family: String,
    robot: TrainedRobot,
    seen: Option<Seen>,
    /// The feature columns the model reads, by index into [`FEATURE_NAMES`], in its order.
    columns: Vec<usize>,
    /// The model has the proximity head (format 5).
    proximity: bool,
}

/// The robot a model's training demonstrations ran on, from its metadata.
#[derive(Clone, Debug, PartialEq, serde::Deserialize)]
pub struct TrainedRobot {
    /// `ControlParams::fingerprint`, 16 hex digits.
    pub fingerprint: String,
    pub nominal_speed_m_s: f32,
    pub params: knack_core::ControlParams,
    /// Each training demonstration ran on a robot of its own drawn around `params`
    /// (`knack generate --vary-robot`; absent before generator 8: one robot).
    #[serde(default)]
    pub varied: bool,
}

impl TrainedRobot {
    /// A warning when a model trained on this one robot is given a demonstration of a robot
    /// that answers rules otherwise (any of the four robot columns more than 10 % apart), or a
    /// model trained on many robots one outside the columns' drawn ranges (by 5 %), naming the
    /// robot's columns and what the model saw.
    pub fn warning(&self, pace: Pace) -> Option<String> {
        let given = pace.robot_columns();
        match self.varied {
            true => outside_the_drawn_robots(&given),
            false => self.another_robot(&given),
        }
    }

    /// A one-robot model's warning: `given` over 10 % from the model's own robot columns.
    fn another_robot(&self, given: &[f64; 4]) -> Option<String> {
        let trained = Pace::of(&self.params).robot_columns();
        let apart = trained
            .iter()
            .zip(given)
            .any(|(a, b)| (a - b).abs() > 0.1 * a.abs().max(b.abs()));
        apart.then(|| {
            format!(
                "the model was trained on one robot (fingerprint {}), and the demonstration's robot answers rules otherwise ({COLUMNS_NAMED} {} against the model's {}): its answers may be off; a model trained on many robots reads it (models/lshape_robots.onnx for L-shapes, models/window_robots.onnx for windows; MODELS.md \"Between robots\")",
                self.fingerprint,
                columns(given),
                columns(&trained)
            )
        })
    }
}

/// The robot columns, as warnings name them.
const COLUMNS_NAMED: &str = "reach, damping ratio, tilt rate, tilt damping ratio";

/// A many-robot model's warning: `given` over 5 % outside the columns' drawn ranges.
fn outside_the_drawn_robots(given: &[f64; 4]) -> Option<String> {
    let ranges = crate::dataset::column_ranges();
    let outside = given
        .iter()
        .zip(&ranges)
        .any(|(c, (lo, hi))| *c < lo * 0.95 || *c > hi * 1.05);
    outside.then(|| {
        let seen: Vec<String> = ranges
            .iter()
            .map(|(lo, hi)| format!("{lo:.2} to {hi:.2}"))
            .collect();
        format!(
            "the demonstration's robot ({COLUMNS_NAMED} {}) is outside the robots the model was trained on ({}): its answers may be off (MODELS.md \"Between robots\")",
            columns(given),
            seen.join(" / ")
        )
    })
}

fn columns(c: &[f64; 4]) -> String {
    c.map(|x| format!("{x:.2}")).join(" / ")
}

/// A workpiece's CAD embedding, as [`RuleModel::embed`] computed it.
#[derive(Clone, Debug)]
pub struct CadEmbedding(Tensor);

/// Inferred rules (velocity, orientation and, from a model with the proximity head, proximity),
/// with the probability of each chosen class.
///
/// The network chooses each rule's class and regresses its value. A rule it targets at
/// straights gets the value the demonstration itself shows there instead, where the
/// straights settled ([`straight_steady_state`], closer than the network's regression on the
/// test sets: MODELS.md); corners are too short to settle and keep the network's value.
#[derive(Clone, Debug, PartialEq)]
pub struct Inference {
    pub rules: Vec<Rule>,
    pub confidence: Vec<f32>,
    /// Each rule's class index (for the proximity rule into `labels::PROXIMITY_CLASSES`).
    pub class_index: Vec<usize>,
    /// The regression values as the network gave them (what `knack eval` scores, as the
    /// trainer does), before a `none` class neutralises them or a steady-state reading
    /// replaces them: velocity factor, tilt, proximity factor and proximity threshold (1 and
    /// 0 from a model without the proximity head).
    pub raw_values: [f32; 4],
    /// What [`RuleModel::infer_demonstration`] found unusual about the demonstration: glitches
    /// it dropped, a jump, noise it took out ([`Noise::warnings`](crate::denoise::Noise::warnings)), its pace far
    /// from its robot's ([`pace_warning`]), or its length or pace outside what the
    /// model was trained on ([`Seen`]). The rules are inferred all the same.
    pub warnings: Vec<String>,
}

/// What the model's training demonstrations spanned (metadata `seen`, written by the
/// trainer's export from the training split): their lengths in feature steps, and their
/// [`straight_pace`]s.
#[derive(Clone, Copy, Debug, PartialEq, serde::Deserialize)]
pub struct Seen {
    pub steps: [usize; 2],
    pub straight_pace: [f32; 2],
    /// How many training demonstrations had an active proximity rule (models exported before
    /// 0.10 do not say). A model that saw none has a proximity head that can only say `none`,
    /// and it is not asked ([`RuleModel::infers_proximity`]).
    #[serde(default)]
    pub proximity_rules: Option<usize>,
}

impl Seen {
    /// How far outside the training span a length may be before it is unusual (either way).
    const STEPS_MARGIN: f32 = 2.0;
    /// How far outside the training span a pace may be before it is unusual (either way).
    const PACE_MARGIN: f32 = 1.25;

    /// A sentence per way `features` lie outside this span, with margins.
    pub fn unusual(&self, features: &[[f32; FEATURES]]) -> Vec<String> {
        let mut out = Vec::new();
        let steps = features.len() as f32;
        let [lo, hi] = self.steps.map(|s| s as f32);
        if steps < lo / Self::STEPS_MARGIN || steps > hi * Self::STEPS_MARGIN {
            out.push(format!(
                "the demonstration is {} samples long ({:.2} m at {SAMPLE_SPACING} m), the model was trained on {} to {}: its rules may be off",
                features.len(),
                steps * SAMPLE_SPACING,
                self.steps[0],
                self.steps[1]
            ));
        }
        let [lo, hi] = self.straight_pace;
        if let Some(pace) = straight_pace(features) {
            if pace < lo / Self::PACE_MARGIN || pace > hi * Self::PACE_MARGIN {
                out.push(format!(
                    "the demonstration's straights run at {pace:.3} times the nominal speed, the model was trained on {lo:.3} to {hi:.3}: its rules may be off"
                ));
            }
        }
        out
    }
}

impl RuleModel {
    /// Loads, checks and optimises the model in `file`.
    pub fn load(file: &Path) -> Result<Self, ModelError> {
        let unreadable = |what: String| ModelError::Unreadable {
            file: file.to_path_buf(),
            what,
        };
        let mut bytes = Vec::new();
        std::io::Read::read_to_end(
            &mut knack_formats::open_regular(file).map_err(|e| unreadable(e.to_string()))?,
            &mut bytes,
        )
        .map_err(|e| unreadable(e.to_string()))?;
        Self::from_bytes(&bytes, file)
    }

    /// Loads, checks and optimises a model held in memory; `name` names it in errors.
    pub fn from_bytes(bytes: &[u8], name: &Path) -> Result<Self, ModelError> {
        let unreadable = |what: String| ModelError::Unreadable {
            file: name.to_path_buf(),
            what,
        };
        let incompatible = |what: String| ModelError::Incompatible {
            file: name.to_path_buf(),
            what,
        };
        // The checksum is verified before tract reads a byte of the graph.
        let meta = knack_formats::onnx::read_model_file(bytes)
            .map_err(unreadable)?
            .metadata;
        let onnx = tract_onnx::onnx();
        let proto = onnx
            .proto_model_for_read(&mut std::io::Cursor::new(bytes))
            .map_err(|e| unreadable(format!("{e:#}")))?;
        let get = |k: &str| {
            meta.get(k)
                .cloned()
                .ok_or_else(|| incompatible(format!("metadata `{k}` is missing")))
        };
        let format = get("format")?;
        let proximity = match format.as_str() {
            FORMAT => true,
            FORMAT_WITHOUT_PROXIMITY => false,
            _ => {
                return Err(incompatible(format!(
                "format {format:?}, this build reads {FORMAT:?} and {FORMAT_WITHOUT_PROXIMITY:?}"
            )))
            }
        };
        let columns = feature_columns(&get("features")?, proximity).map_err(incompatible)?;
        let spacing: f32 = get("sample_spacing_m")?
            .parse()
            .map_err(|_| incompatible("bad sample_spacing_m".into()))?;
        if (spacing - SAMPLE_SPACING).abs() > 1e-9 {
            return Err(incompatible(format!(
                "trained at sample spacing {spacing} m, this build uses {SAMPLE_SPACING} m"
            )));
        }
        let cloud: CloudSpec = serde_json::from_str(&get("cloud")?)
            .map_err(|e| incompatible(format!("metadata `cloud`: {e}")))?;
        let robot: TrainedRobot = serde_json::from_str(&get("robot")?)
            .map_err(|e| incompatible(format!("metadata `robot`: {e}")))?;
        // Models exported before 0.9 carry no span; they get no warning of it.
        let seen: Option<Seen> = meta
            .get("seen")
            .map(|s| serde_json::from_str(s))
            .transpose()
            .map_err(|e| incompatible(format!("metadata `seen`: {e}")))?;
        let model = onnx
            .model_for_proto_model(&proto)
            .map_err(|e| unreadable(format!("{e:#}")))?;
        let names: Vec<String> = model
            .input_outlets()
            .map_err(|e| unreadable(e.to_string()))?
            .iter()
            .map(|o| model.node(o.node).name.clone())
            .collect();
        if names != INPUTS {
            return Err(incompatible(format!(
                "inputs {names:?}, expected {INPUTS:?}"
            )));
        }
        let outputs = model
            .output_outlets()
            .map_err(|e| unreadable(e.to_string()))?
            .len();
        let expected: Vec<&str> = OUTPUTS
            .iter()
            .copied()
            .filter(|&o| proximity || o != "proximity_logits")
            .collect();
        if outputs != expected.len() {
            return Err(incompatible(format!(
                "{outputs} outputs, expected {expected:?}"
            )));
        }
        let steps = model.symbols.sym("steps");
        let [l1, l2] = cloud.levels;
        let facts: [InferenceFact; 7] = [
            f32::fact([1.to_dim(), steps.to_dim(), columns.len().to_dim()]).into(),
            f32::fact([1.to_dim(), steps.to_dim()]).into(),
            f32::fact([1, cloud.points, 3]).into(),
            i64::fact([1, l1.centroids]).into(),
            i64::fact([1, l1.centroids, l1.samples]).into(),
            i64::fact([1, l2.centroids]).into(),
            i64::fact([1, l2.centroids, l2.samples]).into(),
        ];
        let mut model = model;
        for (i, fact) in facts.into_iter().enumerate() {
            model = model
                .with_input_fact(i, fact)
                .map_err(|e| incompatible(format!("input {}: {e:#}", INPUTS[i])))?;
        }
        let typed = model
            .into_typed()
            .map_err(|e| incompatible(format!("cannot type the graph: {e:#}")))?;
        let (cad, rules) = split_at_embedding(typed).map_err(|e| incompatible(format!("{e:#}")))?;
        let model = Self {
            cad,
            rules,
            steps,
            plans: Mutex::default(),
            cloud,
            family: get("family")?,
            robot,
            seen,
            columns,
            proximity,
        };
        // A graph that cannot be planned fails here, not at the first demonstration.
        model
            .plan_for(LENGTH_BUCKET)
            .map_err(|e| incompatible(format!("cannot plan the demonstration part: {e}")))?;
        Ok(model)
    }

    /// The demonstration part's plan for `steps` (a multiple of [`LENGTH_BUCKET`]).
    fn plan_for(&self, steps: usize) -> Result<Plan, ModelError> {
        let mut plans = self
            .plans
            .lock()
            .map_err(|_| ModelError::Run("a thread panicked while planning".into()))?;
        if let Some(plan) = plans.get(&steps) {
            return Ok(plan.clone());
        }
        let length = HashMap::from([(self.steps.clone(), TDim::Val(steps as i64))]);
        let plan = self
            .rules
            .set_symbols(&length)
            .and_then(|m| m.into_optimized()?.into_runnable())
            .map_err(run_error)?;
        plans.insert(steps, plan.clone());
        Ok(plan)
    }

    /// The cloud sampling the model was trained with.
    pub fn cloud_spec(&self) -> &CloudSpec {
        &self.cloud
    }

    /// The family the model was trained on.
    pub fn family(&self) -> &str {
        &self.family
    }

    /// True when the model infers proximity rules: it has the proximity head, and its training
    /// demonstrations had proximity rules to learn from (or its metadata does not say). A head
    /// trained on none (the general models: freeform parts have no crossings) would answer
    /// `none` at full confidence whatever the part, which is not a finding.
    pub fn infers_proximity(&self) -> bool {
        self.proximity && self.seen.and_then(|s| s.proximity_rules) != Some(0)
    }

    /// True when the model has the proximity head, learnt or not: what `knack eval` scores,
    /// as the trainer does.
    pub fn has_proximity_head(&self) -> bool {
        self.proximity
    }

    /// The robot the model's training demonstrations ran on.
    pub fn trained_robot(&self) -> &TrainedRobot {
        &self.robot
    }

    /// The rules a demonstration, recorded at `pace`, shows on its workpiece: resampled at
    /// each of the [`PHASES`](crate::features::PHASES) places along its path, turned into
    /// features, the workpiece's mesh sampled into a cloud ([`CLOUD_SEED`]), and inferred, the
    /// network's answers averaged over the places (the values read from the demonstration
    /// where it settles come from the first, the recording as it starts), with a warning when
    /// its pace is far from the robot's. Every command that
    /// infers from a demonstration goes through here.
    pub fn infer_demonstration(
        &self,
        demo: &[Sample],
        cad: &Mesh,
        pace: Pace,
    ) -> Result<Inference, ModelError> {
        let cloud = self.cloud.cloud(cad, CLOUD_SEED);
        let skeleton = crate::dataset::mesh_skeleton(cad);
        let metres = travel(demo);
        if metres.is_nan() || metres > MAX_TRAVEL {
            return Err(ModelError::TooLong {
                metres,
                limit: MAX_TRAVEL,
            });
        }
        let (phases, noise) = prepare_phases(demo.to_vec(), pace);
        let phases: Vec<_> = phases
            .iter()
            .map(|samples| features(samples, pace, &skeleton))
            .filter(|f| f.len() >= 2)
            .collect();
        let Some(features) = phases.first() else {
            return Err(ModelError::TooLittle { metres });
        };
        let mut warnings = noise.warnings();
        warnings.extend(pace_warning(features, pace));
        warnings.extend(self.robot.warning(pace));
        warnings.extend(part_warning(demo, cad));
        if let Some(seen) = &self.seen {
            warnings.extend(seen.unusual(features));
        }
        let embedding = self.embed(&cloud)?;
        let answers = phases
            .iter()
            .map(|f| self.answer(f, &embedding))
            .collect::<Result<Vec<_>, _>>()?;
        let answer = Answer::mean(&answers).ok_or(ModelError::TooLittle { metres })?;
        let mut inference = answer.decide(features);
        if !self.infers_proximity() {
            let rules = inference.rules.len().min(2);
            inference.rules.truncate(rules);
            inference.confidence.truncate(rules);
            inference.class_index.truncate(rules);
        }
        Ok(Inference {
            warnings,
            ..inference
        })
    }

    /// Rules from one demonstration's features and its workpiece's cloud.
    pub fn infer(
        &self,
        features: &[[f32; FEATURES]],
        cloud: &Cloud,
    ) -> Result<Inference, ModelError> {
        self.infer_embedded(features, &self.embed(cloud)?)
    }

    /// The CAD embedding of a workpiece's cloud: computed once per workpiece, it serves every
    /// demonstration on it ([`Self::infer_embedded`]).
    pub fn embed(&self, cloud: &Cloud) -> Result<CadEmbedding, ModelError> {
        let points: Vec<f32> = cloud.points.iter().flatten().copied().collect();
        let ints = |v: &[u32]| v.iter().map(|&i| i64::from(i)).collect::<Vec<i64>>();
        let [l1, l2] = self.cloud.levels;
        let inputs: TVec<TValue> = tvec![
            tensor_from(&[1, self.cloud.points, 3], points)?.into(),
            tensor_from(&[1, l1.centroids], ints(&cloud.centroids[0]))?.into(),
            tensor_from(&[1, l1.centroids, l1.samples], ints(&cloud.groups[0]))?.into(),
            tensor_from(&[1, l2.centroids], ints(&cloud.centroids[1]))?.into(),
            tensor_from(&[1, l2.centroids, l2.samples], ints(&cloud.groups[1]))?.into(),
        ];
        let mut out = self.cad.run(inputs).map_err(run_error)?;
        let embedding = out
            .pop()
            .ok_or_else(|| ModelError::Run("no CAD embedding came out".into()))?;
        Ok(CadEmbedding(embedding.into_tensor()))
    }

    /// Rules from one demonstration's features and its workpiece's CAD embedding.
    pub fn infer_embedded(
        &self,
        features: &[[f32; FEATURES]],
        cad: &CadEmbedding,
    ) -> Result<Inference, ModelError> {
        Ok(self.answer(features, cad)?.decide(features))
    }

    /// The network's answer to one demonstration's features.
    fn answer(
        &self,
        features: &[[f32; FEATURES]],
        cad: &CadEmbedding,
    ) -> Result<Answer, ModelError> {
        if features.len() < 2 {
            return Err(ModelError::TooShort(features.len()));
        }
        let t = features.len();
        let padded = t.div_ceil(LENGTH_BUCKET) * LENGTH_BUCKET;
        let width = self.columns.len();
        let mut flat: Vec<f32> = features
            .iter()
            .flat_map(|row| self.columns.iter().map(|&c| row[c]))
            .collect();
        flat.resize(padded * width, 0.0);
        let mut mask = vec![1.0f32; t];
        mask.resize(padded, 0.0);
        let inputs: TVec<TValue> = tvec![
            tensor_from(&[1, padded, width], flat)?.into(),
            tensor_from(&[1, padded], mask)?.into(),
            cad.0.clone().into(),
        ];
        let out = self.plan_for(padded)?.run(inputs).map_err(run_error)?;
        let view = |i: usize| -> Result<Vec<f32>, ModelError> {
            let t = out
                .get(i)
                .ok_or_else(|| ModelError::Run(format!("output {} missing", OUTPUTS[i])))?;
            Ok(t.to_plain_array_view::<f32>()
                .map_err(run_error)?
                .iter()
                .copied()
                .collect())
        };
        let mut probabilities = vec![softmax(&view(0)?), softmax(&view(1)?)];
        let values = match self.proximity {
            true => {
                probabilities.push(softmax(&view(2)?));
                view(3)?
            }
            false => view(2)?,
        };
        let neutral = [1.0, 0.0, 1.0, 0.0];
        Ok(Answer {
            probabilities,
            values: std::array::from_fn(|k| values.get(k).copied().unwrap_or(neutral[k])),
        })
    }
}

/// The network's answer to one demonstration: each rule's class probabilities (velocity,
/// orientation, and proximity where the model has the head) and the four regression values
/// (velocity factor, tilt, proximity factor and threshold; neutral where the model has none).
#[derive(Clone, Debug)]
struct Answer {
    probabilities: Vec<Vec<f32>>,
    values: [f32; 4],
}

impl Answer {
    /// The mean of the answers to one demonstration laid at several places along its path
    /// ([`PHASES`]): probabilities and values averaged alike.
    fn mean(answers: &[Answer]) -> Option<Answer> {
        let first = answers.first()?;
        let n = answers.len() as f32;
        let mean = |pick: &dyn Fn(&Answer) -> f32| answers.iter().map(pick).sum::<f32>() / n;
        Some(Answer {
            probabilities: (0..first.probabilities.len())
                .map(|r| {
                    (0..first.probabilities[r].len())
                        .map(|c| {
                            mean(&|a: &Answer| a.probabilities[r].get(c).copied().unwrap_or(0.0))
                        })
                        .collect()
                })
                .collect(),
            values: std::array::from_fn(|k| mean(&|a: &Answer| a.values[k])),
        })
    }

    /// The rules knack injects from this answer to a demonstration's `features`: its
    /// classes, and per rule the value read from the demonstration where it settles, else the
    /// network's.
    fn decide(&self, features: &[[f32; FEATURES]]) -> Inference {
        let pick = |p: &[f32]| {
            let best = (0..p.len()).fold(0, |b, i| if p[i] > p[b] { i } else { b });
            (best, p.get(best).copied().unwrap_or(0.0))
        };
        let (vc, vp) = pick(&self.probabilities[0]);
        let (oc, op) = pick(&self.probabilities[1]);
        let raw = self.values;
        let proximity = self.probabilities.get(2).map(|p| pick(p));
        let threshold = raw[3].clamp(0.0, MAX_THRESHOLD_M);
        let reach = proximity.and_then(|(pc, _)| {
            let target = PROXIMITY_CLASSES.get(pc).copied()?;
            NodeReach::of(target, threshold)
        });
        let steady = straight_steady_state(features, reach);
        let rule = |kind: RuleKind, class: usize, k: usize| {
            let target = target_of(class);
            let (lo, hi) = kind.range();
            let value = match (target, steady[k]) {
                (Target::None, _) => kind.neutral(),
                (Target::Straight, Some(read)) => read.clamp(lo, hi),
                _ => raw[k].clamp(lo, hi),
            };
            Rule::new(kind, target, value)
        };
        let velocity = rule(RuleKind::VelocityScale, vc, 0);
        let mut inference = Inference {
            rules: vec![velocity, rule(RuleKind::OrientationOffset, oc, 1)],
            confidence: vec![vp, op],
            class_index: vec![vc, oc],
            raw_values: raw,
            warnings: Vec::new(),
        };
        if let Some((pc, pp)) = proximity {
            // The straights' own speed: their reading where a straight rule acts, the nominal
            // where none does. Where a straight rule's straights did not settle their speed is
            // unknown (its value is the network's), and the factor is the network's too.
            let straight = (velocity.target == Target::Straight).then_some(velocity.value);
            let known = straight.is_none() || steady[0].is_some();
            let (factor, threshold) = match reach.filter(|_| known) {
                Some(reach) => proximity_values(features, reach, straight, [raw[2], raw[3]]),
                None => (raw[2], raw[3]),
            };
            inference.rules.push(proximity_rule(pc, factor, threshold));
            inference.confidence.push(pp);
            inference.class_index.push(pc);
        }
        inference
    }
}

fn softmax(logits: &[f32]) -> Vec<f32> {
    let max = logits.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    let exp: Vec<f32> = logits.iter().map(|l| (l - max).exp()).collect();
    let sum: f32 = exp.iter().sum();
    exp.iter().map(|e| e / sum).collect()
}

/// The proximity factor and threshold knack injects for a rule whose reach the network
/// predicts, given the straights' own speed (`straight`, `None` for the nominal) and the
/// network's `[factor, threshold]`: where the factor is read from the demonstration, so is the
/// threshold, from where the speed changes (else each is the network's). A reading on the
/// other side of the nominal from the network's factor is a corner's ramp read as a plateau
/// (a slow corner in a fast zone), not the factor: the network's values are kept.
fn proximity_values(
    features: &[[f32; FEATURES]],
    reach: NodeReach,
    straight: Option<f32>,
    [factor, threshold]: [f32; 2],
) -> (f32, f32) {
    let read = proximity_steady_state(features, reach, straight)
        .filter(|read| (read - 1.0) * (factor - 1.0) > 0.0);
    match read {
        Some(read) => {
            let within = proximity_threshold(features, reach, read, straight.unwrap_or(1.0));
            (read, within.unwrap_or(threshold))
        }
        None => (factor, threshold),
    }
}

/// How far from a part's bounding box the middle of its demonstration may lie, beyond the
/// part's own size: a spray gun stands off its surface by tenths of a metre.
const PART_STANDOFF_M: f64 = 0.5;
/// How many times larger than the other the part or the demonstration may be.
const PART_SCALE: f64 = 20.0;

/// A warning when the demonstration and its part cannot be in the same frame and units: the
/// median sample lies farther from the part's bounding box than the part's size and
/// [`PART_STANDOFF_M`], or one is [`PART_SCALE`] times the size of the other. The part's
/// cloud and its skeleton's distances then say nothing of the demonstration.
pub fn part_warning(demo: &[Sample], cad: &Mesh) -> Option<String> {
    let (lo, hi) = bounds(cad.vertices.iter().copied())?;
    let (demo_lo, demo_hi) = bounds(demo.iter().map(|s| s.position.map(f64::from).into()))?;
    let size =
        |lo: [f64; 3], hi: [f64; 3]| (0..3).map(|k| (hi[k] - lo[k]).powi(2)).sum::<f64>().sqrt();
    let (part, travel) = (size(lo, hi), size(demo_lo, demo_hi));
    let mut away: Vec<f64> = demo
        .iter()
        .map(|s| {
            (0..3)
                .map(|k| {
                    let x = f64::from(s.position[k]);
                    (lo[k] - x).max(x - hi[k]).max(0.0).powi(2)
                })
                .sum::<f64>()
                .sqrt()
        })
        .collect();
    away.sort_by(f64::total_cmp);
    let median = away[away.len() / 2];
    let apart = median > part.max(PART_STANDOFF_M);
    let scaled = part > PART_SCALE * travel || travel > PART_SCALE * part;
    (apart || scaled).then(|| format!(
        "the demonstration (spanning {travel:.3} m) lies {median:.3} m from its part (spanning {part:.3} m) at the median sample: are the part and the demonstration in the same frame and units (--units)? The part's geometry may mislead the model"
    ))
}

/// The smallest and largest coordinate along each axis; `None` for no points.
fn bounds(points: impl Iterator<Item = [f64; 3]>) -> Option<([f64; 3], [f64; 3])> {
    points.fold(None, |b, p| {
        let (mut lo, mut hi) = b.unwrap_or((p, p));
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
        Some((lo, hi))
    })
}

/// The proximity rule of class `class` (into [`PROXIMITY_CLASSES`]) with `factor` and
/// `threshold` (read from the demonstration where it shows them, else the network's), clamped
/// to their ranges; neutral for `none`.
fn proximity_rule(class: usize, factor: f32, threshold: f32) -> Rule {
    let target = PROXIMITY_CLASSES
        .get(class)
        .copied()
        .unwrap_or(Target::None);
    if class == NONE || target == Target::None {
        return Rule::proximity(Target::None, 1.0, 0.0);
    }
    let (lo, hi) = RuleKind::ProximityScale.range();
    Rule::proximity(
        target,
        factor.clamp(lo, hi),
        threshold.clamp(0.0, MAX_THRESHOLD_M),
    )
}

/// The feature columns a model reads, by index into [`FEATURE_NAMES`], from the names its
/// metadata lists: this build's, or an earlier build's fewer (0.9.0's without the node
/// distances, 0.10's without the robot columns), in this build's order. A name this build does
/// not compute is refused, as is a model without the node distances that has a proximity head.
fn feature_columns(names: &str, proximity: bool) -> Result<Vec<usize>, String> {
    let columns: Vec<usize> = names
        .split(',')
        .map(|name| {
            FEATURE_NAMES
                .iter()
                .position(|n| *n == name)
                .ok_or_else(|| {
                    format!(
                        "feature {name:?} is not one this build computes ({})",
                        FEATURE_NAMES.join(",")
                    )
                })
        })
        .collect::<Result<_, _>>()?;
    let ordered = columns.windows(2).all(|w| w[0] < w[1]);
    let near = names.split(',').filter(|n| n.ends_with("_near")).count();
    let core = ["log_time", "speed", "lean", "turn", "spin", "corner"];
    let has_core = core.iter().all(|c| names.split(',').any(|n| n == *c));
    if !ordered || !has_core || (proximity && near != 2) {
        return Err(format!(
            "features {names:?}, expected {:?} or a subset of it in its order that has {core:?}{}",
            FEATURE_NAMES.join(","),
            if proximity {
                " and both node distances"
            } else {
                ""
            }
        ));
    }
    Ok(columns)
}

fn run_error(e: TractError) -> ModelError {
    ModelError::Run(format!("{e:#}"))
}

/// Cuts the typed graph at its `cad_embedding` output (the last): the CAD plan runs the cloud
/// inputs to the embedding; the rules graph (decluttered, its length still symbolic) takes the
/// features, the mask and an embedding fed in where the CAD branch was, and gives the rule
/// outputs.
fn split_at_embedding(mut model: TypedModel) -> TractResult<(Plan, TypedModel)> {
    let inputs = model.input_outlets()?.to_vec();
    let outputs = model.output_outlets()?.to_vec();
    let (&embedding, rule_outputs) = outputs
        .split_last()
        .ok_or_else(|| anyhow::anyhow!("the graph has no outputs"))?;
    let mut cad = model.clone();
    cad.set_input_outlets(inputs.get(2..).unwrap_or_default())?;
    cad.select_output_outlets(&[embedding])?;
    let fact = model.outlet_fact(embedding)?.clone();
    let consumers = model.outlet_successors(embedding).to_vec();
    let fed = model.add_source("cad_embedding", fact)?;
    for inlet in consumers {
        model.add_edge(fed, inlet)?;
    }
    model.set_input_outlets(&[inputs[0], inputs[1], fed])?;
    model.select_output_outlets(rule_outputs)?;
    Ok((
        cad.into_optimized()?.into_runnable()?,
        model.into_decluttered()?,
    ))
}

fn tensor_from<T: Datum + Copy>(shape: &[usize], data: Vec<T>) -> Result<Tensor, ModelError> {
    tract_ndarray::Array::from_shape_vec(shape, data)
        .map(Tensor::from)
        .map_err(|e| ModelError::Run(format!("input shape {shape:?}: {e}")))
}

#[cfg(test)]
mod tests {
    #![allow(clippy::indexing_slicing)]
    use super::*;
    use crate::features::SPEED;

    /// A straight run at the nominal speed past an edge node (distance feature 0 at step 60)
    /// whose zone, steps 40 to 80 (within 20 of 60: 80 mm, the distance feature 0.53), holds
    /// the speed `inside`.
    fn past_an_edge(inside: f32) -> Vec<[f32; FEATURES]> {
        (0..120)
            .map(|i| {
                let mut f = [0.0; FEATURES];
                let from = (i as f32 - 60.0).abs() * 0.004;
                f[crate::features::EDGE_NEAR] = (from / 0.15).min(1.0);
                f[SPEED] = if (40..80).contains(&i) { inside } else { 1.0 };
                f
            })
            .collect()
    }

    /// Invariant: a factor the demonstration shows is injected, with its threshold read
    /// from where the speed changes, when the network puts the factor on the same side of
    /// the nominal; on the other side, the network's factor and threshold are kept whole.
    #[test]
    fn a_proximity_reading_across_the_nominal_from_the_network_is_not_taken() {
        let reach = NodeReach::of(Target::Edge, 0.08).unwrap();
        let zone = past_an_edge(0.66);
        let (factor, threshold) = proximity_values(&zone, reach, None, [0.7, 0.05]);
        assert_eq!(factor, 0.66);
        assert!((threshold - 0.08).abs() < 0.005, "threshold {threshold}");
        assert_eq!(
            proximity_values(&zone, reach, None, [1.2, 0.05]),
            (1.2, 0.05)
        );
    }

    fn steps(n: usize, pace: f32) -> Vec<[f32; FEATURES]> {
        let mut row = [0.0; FEATURES];
        row[SPEED] = pace;
        vec![row; n]
    }

    /// Invariant: inside the span (with its margins) nothing is unusual; a length or a pace
    /// beyond a margin either way is named, with the span.
    #[test]
    fn a_demonstration_outside_the_training_span_is_named() {
        let seen = Seen {
            steps: [100, 800],
            straight_pace: [0.1, 3.0],
            proximity_rules: None,
        };
        for (n, pace) in [(100, 1.0), (51, 0.09), (1_599, 3.7)] {
            assert!(seen.unusual(&steps(n, pace)).is_empty(), "{n} {pace}");
        }
        let short = seen.unusual(&steps(40, 1.0));
        assert!(
            short.len() == 1 && short[0].contains("40 samples long"),
            "{short:?}"
        );
        let long = seen.unusual(&steps(2_000, 1.0));
        assert!(
            long.len() == 1 && long[0].contains("100 to 800"),
            "{long:?}"
        );
        let fast = seen.unusual(&steps(300, 4.0));
        assert!(
            fast.len() == 1 && fast[0].contains("4.000 times"),
            "{fast:?}"
        );
        assert_eq!(seen.unusual(&steps(20, 0.01)).len(), 2);
    }

    /// Invariant: the names of this build's, 0.10's and 0.9.0's models pick the columns they
    /// name; a name out of order, an unknown one, a missing core column or a proximity head
    /// without its node distances is refused.
    #[test]
    fn a_model_reads_the_columns_its_metadata_names() {
        let all = FEATURE_NAMES.join(",");
        assert_eq!(feature_columns(&all, true), Ok((0..FEATURES).collect()));
        let v010 = "log_time,speed,lean,turn,spin,edge_near,crossing_near,corner";
        assert_eq!(
            feature_columns(v010, true),
            Ok(vec![0, 1, 2, 3, 4, 9, 10, 11])
        );
        let v090 = "log_time,speed,lean,turn,spin,corner";
        assert_eq!(feature_columns(v090, false), Ok(vec![0, 1, 2, 3, 4, 11]));
        for bad in [
            "speed,log_time,lean,turn,spin,corner",
            "log_time,speed,lean,turn,spin,corner,colour",
            "log_time,speed,lean,turn,corner",
        ] {
            assert!(feature_columns(bad, false).is_err(), "{bad}");
        }
        assert!(
            feature_columns(v090, true).is_err(),
            "a proximity head needs the distances"
        );
    }

    /// Invariant: a one-robot model warns of a demonstration's robot whose columns are more
    /// than 10 % from its own (the paint-line preset against the default), naming both, and not
    /// of its own robot at any pace; a many-robot model warns of none.
    #[test]
    fn a_one_robot_model_names_another_robot() {
        let default = knack_core::ControlParams::default();
        let trained = TrainedRobot {
            fingerprint: format!("{:016x}", default.fingerprint()),
            nominal_speed_m_s: default.nominal_speed(),
            params: default,
            varied: false,
        };
        for k in [0.25, 1.0, 4.0] {
            assert_eq!(
                trained.warning(Pace::of(&default).faster(k)),
                None,
                "pace {k}"
            );
        }
        let paint = knack_core::ControlParams {
            lookahead: 0.05,
            ..default
        };
        let warning = trained.warning(Pace::of(&paint)).unwrap_or_default();
        assert!(
            warning.contains("1.25 / 0.71") && warning.contains("0.50 / 0.71"),
            "{warning}"
        );
        let many = TrainedRobot {
            varied: true,
            ..trained
        };
        assert_eq!(many.warning(Pace::of(&paint)), None);
        // A lookahead of 0.2 m is twice the longest drawn.
        let long = knack_core::ControlParams {
            lookahead: 0.2,
            ..default
        };
        let outside = many.warning(Pace::of(&long)).unwrap_or_default();
        assert!(
            outside.contains("5.00 / 0.71") && outside.contains("0.25 to 2.50"),
            "{outside}"
        );
    }
}
