//! `knack eval`: a model on a dataset split, scored as the trainer scores it.

use crate::corners::{by_shape, sharpest, CornerBin};
use crate::dataset::SplitData;
use crate::infer::{ModelError, RuleModel};
use crate::labels::NONE;
use crate::metrics::{metrics, Metrics};

/// One predicted value against the truth (the paper's Fig. 2 plots these).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Prediction {
    /// 0 velocity, 1 orientation, 2 proximity (its factor), 3 the proximity threshold (m).
    pub rule: usize,
    /// The true class index.
    pub class: usize,
    pub truth: f32,
    pub predicted: f32,
}

/// What an evaluation gives.
#[derive(Clone, Debug)]
pub struct Evaluation {
    /// The network's own values (what the trainer scores), with the injected values' errors.
    pub metrics: Metrics,
    /// Every active rule's predicted value against its true one.
    pub predictions: Vec<Prediction>,
    /// The network's value MAE of corner rules, by each demonstration's sharpest corner.
    pub corners: Vec<CornerBin>,
}

/// Scores `model` on `data`; `progress` hears of each sample done. The CAD branch runs once
/// per workpiece; the split is walked once, so the time is linear in its size.
pub fn evaluate(
    model: &RuleModel,
    data: &SplitData,
    progress: &dyn Fn(u64),
) -> Result<Evaluation, ModelError> {
    let embeddings = data
        .clouds
        .iter()
        .map(|c| model.embed(c))
        .collect::<Result<Vec<_>, _>>()?;
    let mut classes = Vec::with_capacity(data.len());
    let mut values = Vec::with_capacity(data.len());
    let mut injected = Vec::with_capacity(data.len());
    let mut confidence = Vec::with_capacity(data.len());
    let proximity = model.has_proximity_head();
    for (i, &object) in data.object.iter().enumerate() {
        let inferred = model.infer_embedded(data.features_of(i), &embeddings[object])?;
        let three = |v: &[usize]| [0, 1, 2].map(|k| v.get(k).copied().unwrap_or(NONE));
        classes.push(three(&inferred.class_index));
        values.push(inferred.raw_values);
        let rule = |k: usize| inferred.rules.get(k).map_or(0.0, |r| r.value);
        let threshold = inferred.rules.get(2).map_or(0.0, |r| r.threshold);
        injected.push([rule(0), rule(1), rule(2), threshold]);
        confidence.push([0, 1, 2].map(|k| inferred.confidence.get(k).copied().unwrap_or(1.0)));
        progress(1);
    }
    let shapes: Vec<_> = (0..data.len())
        .map(|i| sharpest(data.features_of(i)))
        .collect();
    let two = |c: &[usize; 3]| [c[0], c[1]];
    let pair = |v: &[f32; 4]| [v[0], v[1]];
    let corners = by_shape(
        &shapes,
        &data.classes.iter().map(two).collect::<Vec<_>>(),
        &data.values.iter().map(pair).collect::<Vec<_>>(),
        &values.iter().map(pair).collect::<Vec<_>>(),
    );
    let network = metrics(&data.classes, &data.values, &classes, &values, proximity);
    let injected = metrics(&data.classes, &data.values, &classes, &injected, proximity);
    let rules = if proximity { 3 } else { 2 };
    // Value column v belongs to rule min(v, 2): the threshold is the proximity rule's.
    let columns = if proximity { 4 } else { rules };
    let predictions = (0..data.len())
        .flat_map(|i| (0..columns).map(move |v| (i, v)))
        .filter(|&(i, v)| data.classes[i][v.min(2)] != NONE)
        .map(|(i, v)| Prediction {
            rule: v,
            class: data.classes[i][v.min(2)],
            truth: data.values[i][v],
            predicted: values[i][v],
        })
        .collect();
    Ok(Evaluation {
        metrics: network.with_injected(&injected).with_calibration(
            &data.classes,
            &classes,
            &confidence,
        ),
        predictions,
        corners,
    })
}
