//! Tagged paths: waypoints with a segment class, grouped into strokes, with arc length.

use crate::digest::Fnv64;
use crate::geometry::{Quat, Vec3};
use heapless::Vec;

/// Geometric class of a path segment, decided before execution (by segmentation or by the
/// planner). Rules are conditioned on it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "lowercase"))]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum SegmentClass {
    /// Locally straight: points lie on a line within the segmentation threshold.
    Straight,
    /// Anything else: bends, corners, crossings.
    Corner,
}

impl SegmentClass {
    /// Lower-case name as written in files (`straight`, `corner`).
    pub fn name(self) -> &'static str {
        match self {
            SegmentClass::Straight => "straight",
            SegmentClass::Corner => "corner",
        }
    }
}

/// A waypoint's distances, in the workpiece's plan, to the nearest skeleton node of each type,
/// metres: tagged before execution (like the segment class), read by proximity rules with no
/// geometry work in the tick. Infinite where the part has no node of that type, or the path
/// was not tagged.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(from = "FarAsNull", into = "FarAsNull"))]
pub struct Proximity {
    /// To the nearest node of degree 2 or less (a bar's end or bend).
    pub edge: f32,
    /// To the nearest node of degree 3 or more (where bars meet).
    pub crossing: f32,
}

impl Proximity {
    /// No node near: no proximity rule acts.
    pub const NONE: Proximity = Proximity {
        edge: f32::INFINITY,
        crossing: f32::INFINITY,
    };

    /// True when some node is at a finite distance: the waypoint was tagged from a skeleton.
    pub fn is_tagged(&self) -> bool {
        self.edge.is_finite() || self.crossing.is_finite()
    }

    /// True when both distances are non-negative and not NaN (infinity is allowed).
    pub fn is_valid(&self) -> bool {
        self.edge >= 0.0 && self.crossing >= 0.0
    }
}

impl Default for Proximity {
    fn default() -> Self {
        Self::NONE
    }
}

/// [`Proximity`] as JSON can hold it: an infinite distance is `null`.
#[cfg(feature = "serde")]
#[derive(Clone, Copy, serde::Serialize, serde::Deserialize)]
struct FarAsNull {
    edge: Option<f32>,
    crossing: Option<f32>,
}

#[cfg(feature = "serde")]
impl From<FarAsNull> for Proximity {
    fn from(p: FarAsNull) -> Self {
        Self {
            edge: p.edge.unwrap_or(f32::INFINITY),
            crossing: p.crossing.unwrap_or(f32::INFINITY),
        }
    }
}

#[cfg(feature = "serde")]
impl From<Proximity> for FarAsNull {
    fn from(p: Proximity) -> Self {
        let finite = |d: f32| d.is_finite().then_some(d);
        Self {
            edge: finite(p.edge),
            crossing: finite(p.crossing),
        }
    }
}

/// One pose of a planned path.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Waypoint {
    /// Tool-centre point, metres, world frame.
    pub position: Vec3,
    /// Tool orientation (+Z toward the surface).
    pub orientation: Quat,
    /// Stroke id; strokes run in increasing id order, each a contiguous block of waypoints.
    pub stroke: u16,
    /// Class of the path around this waypoint.
    pub segment: SegmentClass,
    /// Distances to the workpiece's skeleton nodes ([`Proximity::NONE`] when untagged).
    #[cfg_attr(feature = "serde", serde(default))]
    pub proximity: Proximity,
}

/// Why a waypoint was refused. `index` is the waypoint's position in the path (0-based).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum PathError {
    /// The path already holds its capacity of waypoints.
    Full {
        /// The path's capacity `N`.
        capacity: usize,
    },
    /// A coordinate or quaternion component is NaN or infinite.
    NotFinite {
        /// Waypoint index.
        index: usize,
    },
    /// The quaternion's norm is off 1 by more than [`UNIT_QUATERNION_TOLERANCE`] (it is
    /// renormalised within that).
    NotUnitQuaternion {
        /// Waypoint index.
        index: usize,
    },
    /// The stroke id went down: strokes must appear in increasing order.
    StrokeOrder {
        /// Waypoint index.
        index: usize,
    },
    /// The waypoint is within 1 µm of the previous one in the same stroke.
    Duplicate {
        /// Waypoint index.
        index: usize,
    },
    /// The waypoint lies more than 1 km from the origin (f32 could not resolve the motion).
    OutOfRange {
        /// Waypoint index.
        index: usize,
    },
    /// A proximity distance is negative or NaN.
    Proximity {
        /// Waypoint index.
        index: usize,
    },
}

impl core::fmt::Display for PathError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            PathError::Full { capacity } => write!(f, "path is full ({capacity} waypoints)"),
            PathError::NotFinite { index } => write!(f, "waypoint {index}: non-finite value"),
            PathError::NotUnitQuaternion { index } => {
                write!(f, "waypoint {index}: quaternion norm is not 1 (±1e-3)")
            }
            PathError::StrokeOrder { index } => {
                write!(
                    f,
                    "waypoint {index}: stroke id is lower than the previous stroke's"
                )
            }
            PathError::Duplicate { index } => {
                write!(f, "waypoint {index}: within 1 µm of the previous waypoint")
            }
            PathError::OutOfRange { index } => {
                write!(f, "waypoint {index}: more than 1 km from the origin")
            }
            PathError::Proximity { index } => write!(
                f,
                "waypoint {index}: a node distance is negative or NaN (infinite means none)"
            ),
        }
    }
}

/// Largest |‖q‖ − 1| of a waypoint quaternion accepted (it is renormalised within it). Readers
/// of path and trajectory files use the same bound.
pub const UNIT_QUATERNION_TOLERANCE: f32 = 1e-3;

/// Distance below which two consecutive waypoints of a stroke are one (metres).
pub const MIN_SPACING_M: f32 = 1e-6;
/// Largest coordinate magnitude accepted (metres).
pub const MAX_COORDINATE_M: f32 = 1000.0;

/// What is wrong with a waypoint's pose on its own.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum PoseFault {
    /// A coordinate or quaternion component is NaN or infinite.
    NotFinite,
    /// A coordinate is beyond ±[`MAX_COORDINATE_M`].
    OutOfRange,
    /// The quaternion's norm is off 1 by more than [`UNIT_QUATERNION_TOLERANCE`].
    NotUnitQuaternion,
}

impl core::fmt::Display for PoseFault {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            PoseFault::NotFinite => "non-finite value",
            PoseFault::OutOfRange => "a coordinate beyond ±1000 m",
            PoseFault::NotUnitQuaternion => "quaternion norm is not 1 (±1e-3)",
        })
    }
}

/// The orientation renormalised, when `position` and `orientation` are a pose a path takes
/// (the checks [`Path::push`] makes of each waypoint on its own).
pub fn checked_pose(position: &Vec3, orientation: &Quat) -> Result<Quat, PoseFault> {
    let q = orientation.quaternion();
    if !position
        .iter()
        .chain(q.coords.iter())
        .all(|c| c.is_finite())
    {
        return Err(PoseFault::NotFinite);
    }
    if position.iter().any(|c| c.abs() > MAX_COORDINATE_M) {
        return Err(PoseFault::OutOfRange);
    }
    let norm = q.norm();
    if (norm - 1.0).abs() > UNIT_QUATERNION_TOLERANCE {
        return Err(PoseFault::NotUnitQuaternion);
    }
    Ok(Quat::new_unchecked(q / norm))
}

#[derive(Clone, Copy, Debug)]
pub(crate) struct Node {
    pub(crate) waypoint: Waypoint,
    /// Length of the segment that starts here, metres; 0 where none does (a stroke's end).
    /// Lengths, never arc lengths from a stroke's start, are what the tick adds up: they keep
    /// their precision however long the stroke.
    length: f32,
    /// 1 / `length`, 1/m; 0 where no segment starts here.
    pub(crate) inverse_length: f32,
}

impl Node {
    /// No segment starts here: this is the last waypoint of its stroke.
    pub(crate) fn ends_stroke(&self) -> bool {
        self.inverse_length == 0.0
    }

    /// Length of the segment that starts here, metres (0 at a stroke's end).
    pub(crate) fn length(&self) -> f32 {
        self.length
    }
}

/// A planned path of at most `N` waypoints. Memory: `N` × 48 bytes plus a few words.
///
/// Build it with [`Path::push`] or [`Path::from_waypoints`]; every waypoint is validated as it
/// comes in, so a `Path` that exists is one the controller can run.
#[derive(Clone, Debug)]
pub struct Path<const N: usize> {
    nodes: Vec<Node, N>,
    strokes: u16,
    fingerprint: Fnv64,
}

impl<const N: usize> Default for Path<N> {
    fn default() -> Self {
        Self::new()
    }
}

impl<const N: usize> Path<N> {
    /// An empty path.
    pub const fn new() -> Self {
        Self {
            nodes: Vec::new(),
            strokes: 0,
            fingerprint: Fnv64::new(),
        }
    }

    /// A path from waypoints in order; the first invalid one is reported.
    pub fn from_waypoints(
        waypoints: impl IntoIterator<Item = Waypoint>,
    ) -> Result<Self, PathError> {
        let mut path = Self::new();
        for w in waypoints {
            path.push(w)?;
        }
        Ok(path)
    }

    /// Appends a waypoint after validating it. Its quaternion is renormalised.
    pub fn push(&mut self, waypoint: Waypoint) -> Result<(), PathError> {
        let index = self.nodes.len();
        let waypoint = validated(waypoint, index)?;
        let step = match self.nodes.last() {
            Some(prev) if prev.waypoint.stroke > waypoint.stroke => {
                return Err(PathError::StrokeOrder { index })
            }
            Some(prev) if prev.waypoint.stroke == waypoint.stroke => {
                let step = (waypoint.position - prev.waypoint.position).norm();
                if step < MIN_SPACING_M {
                    return Err(PathError::Duplicate { index });
                }
                Some(step)
            }
            _ => None,
        };
        self.nodes
            .push(Node {
                waypoint,
                length: 0.0,
                inverse_length: 0.0,
            })
            .map_err(|_| PathError::Full { capacity: N })?;
        match step {
            None => self.strokes = self.strokes.saturating_add(1),
            Some(step) => {
                if let Some(prev) = self
                    .nodes
                    .len()
                    .checked_sub(2)
                    .and_then(|i| self.nodes.get_mut(i))
                {
                    prev.length = step;
                    prev.inverse_length = 1.0 / step;
                }
            }
        }
        self.fingerprint.write_waypoint(&waypoint);
        Ok(())
    }

    /// Removes every waypoint.
    pub fn clear(&mut self) {
        *self = Self::new();
    }

    /// Number of waypoints.
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    /// True when the path has no waypoint.
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// Capacity `N`.
    pub const fn capacity(&self) -> usize {
        N
    }

    /// Number of strokes.
    pub fn stroke_count(&self) -> usize {
        usize::from(self.strokes)
    }

    /// The waypoint at `index`.
    pub fn waypoint(&self, index: usize) -> Option<&Waypoint> {
        self.nodes.get(index).map(|n| &n.waypoint)
    }

    /// All waypoints in order.
    pub fn waypoints(&self) -> impl Iterator<Item = &Waypoint> + '_ {
        self.nodes.iter().map(|n| &n.waypoint)
    }

    /// Arc length from the start of the waypoint's stroke to it, metres, summed in f64 (for
    /// reports: it walks back to the stroke's start).
    pub fn arc_length(&self, index: usize) -> Option<f64> {
        let stroke = self.nodes.get(index)?.waypoint.stroke;
        let before = self.nodes.get(..index)?;
        Some(
            before
                .iter()
                .rev()
                .take_while(|n| n.waypoint.stroke == stroke)
                .map(|n| f64::from(n.length))
                .sum(),
        )
    }

    /// Sum of the strokes' lengths, metres (transits between strokes not included).
    pub fn length(&self) -> f32 {
        self.nodes.iter().map(|n| f64::from(n.length)).sum::<f64>() as f32
    }

    /// Sum of the straight transits from each stroke's end to the next stroke's start, metres.
    pub fn transit_length(&self) -> f32 {
        self.nodes
            .windows(2)
            .filter_map(|pair| match pair {
                [a, b] if a.waypoint.stroke != b.waypoint.stroke => Some(f64::from(
                    (b.waypoint.position - a.waypoint.position).norm(),
                )),
                _ => None,
            })
            .sum::<f64>() as f32
    }

    /// A 64-bit digest of every waypoint's bits: equal paths have equal fingerprints. The
    /// controller uses it to notice, at a tick boundary, that it was handed a different path.
    pub fn fingerprint(&self) -> u64 {
        self.fingerprint.finish()
    }

    pub(crate) fn node(&self, index: u32) -> Option<&Node> {
        self.nodes.get(index as usize)
    }

    /// Segment `index`: waypoints `index` and `index + 1`, when both are in one stroke.
    pub(crate) fn segment(&self, index: u32) -> Option<(&Node, &Node)> {
        let i = index as usize;
        match self.nodes.get(i..i.saturating_add(2)) {
            Some([a, b]) if !a.ends_stroke() => Some((a, b)),
            _ => None,
        }
    }

    /// True when segment `index` exists.
    pub(crate) fn has_segment(&self, index: u32) -> bool {
        self.nodes
            .get(index as usize)
            .is_some_and(|n| !n.ends_stroke())
    }
}

impl Fnv64 {
    pub(crate) fn write_waypoint(&mut self, w: &Waypoint) {
        self.write_f32s(w.position.iter());
        self.write_f32s(w.orientation.coords.iter());
        self.write(&w.stroke.to_le_bytes());
        self.write(&[w.segment as u8]);
        self.write_f32(w.proximity.edge);
        self.write_f32(w.proximity.crossing);
    }
}

fn validated(mut w: Waypoint, index: usize) -> Result<Waypoint, PathError> {
    w.orientation = checked_pose(&w.position, &w.orientation).map_err(|fault| match fault {
        PoseFault::NotFinite => PathError::NotFinite { index },
        PoseFault::OutOfRange => PathError::OutOfRange { index },
        PoseFault::NotUnitQuaternion => PathError::NotUnitQuaternion { index },
    })?;
    if !w.proximity.is_valid() {
        return Err(PathError::Proximity { index });
    }
    Ok(w)
}

impl core::error::Error for PathError {}
