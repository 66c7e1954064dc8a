//! Rule classes as numbers: in label arrays, in the network's outputs and in the metrics, a
//! rule's target is its index in [`CLASSES`].

use knack_core::Target;

/// The rule classes in index order: 0 straight, 1 corner, 2 none.
pub const CLASSES: [Target; 3] = [Target::Straight, Target::Corner, Target::None];

/// The index of class `corner`.
pub const CORNER: usize = 1;

/// The index of class `none` (an inactive rule).
pub const NONE: usize = 2;

/// The class names in index order (the dataset manifest lists them).
pub fn class_names() -> [&'static str; 3] {
    CLASSES.map(Target::name)
}

/// A proximity rule's classes in index order: 0 edge, 1 crossing, 2 none.
pub const PROXIMITY_CLASSES: [Target; 3] = [Target::Edge, Target::Crossing, Target::None];

/// The proximity classes' names in index order (the dataset manifest lists them).
pub fn proximity_class_names() -> [&'static str; 3] {
    PROXIMITY_CLASSES.map(Target::name)
}

/// The index of `target` among its kind's targets ([`knack_core::RuleKind::targets`]): a
/// proximity rule's `edge` is 0 and `crossing` 1, as `straight` and `corner` are for the others.
pub fn class_index(target: Target) -> usize {
    match target {
        Target::Straight | Target::Edge => 0,
        Target::Corner | Target::Crossing => 1,
        Target::None => NONE,
    }
}

/// The class at `index`; anything out of range is `none`.
pub fn target_of(index: usize) -> Target {
    CLASSES.get(index).copied().unwrap_or(Target::None)
}
