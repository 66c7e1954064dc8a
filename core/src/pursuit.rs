//! Pure pursuit on a lookahead pose, with bounded work per tick.
//!
//! The nearest point is the body's projection on the path, searched forward from the last
//! nearest segment; the lookahead point lies `lookahead` metres of arc further on, searched
//! forward from the last lookahead segment. Each search moves at most [`MAX_SEARCH`] segments per
//! tick, so a tick costs the same on a path of ten waypoints or ten million. (On a path whose
//! segments are shorter than lookahead / 16, the lookahead point catches up over a few ticks.)
//!
//! Strokes: the lookahead never runs past the end of the current stroke. Once the body is within
//! `arrival_tolerance` of that end, a *transit* starts: pursuit along the straight line from the
//! stroke's end to the next stroke's first waypoint, toward that waypoint's orientation, with no
//! segment class (so no rule acts: the spray is off). A new path begins with a transit from
//! wherever the body is. After the last stroke's end is reached, the controller holds that pose
//! and reports `done`.

use crate::geometry::{nlerp, Pose, Vec3};
use crate::path::{Node, Path, SegmentClass};

/// Most segments the nearest-point or lookahead search advances in one tick.
pub const MAX_SEARCH: u32 = 16;

#[derive(Clone, Copy, Debug, PartialEq)]
enum Phase {
    /// Straight-line move from `from` to waypoint `to`, the first of a stroke.
    Transit { from: Vec3, to: u32 },
    /// Following the stroke that contains segment `near`.
    Stroke,
    /// Holding a pose: the path is finished (or empty).
    Done { hold: Pose, stroke: u16 },
}

/// Where the controller is along a path.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Cursor {
    fingerprint: u64,
    phase: Phase,
    near: u32,
    ahead: u32,
}

/// The pursuit target for one tick.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Lookahead {
    /// The untilted lookahead pose.
    pub(crate) reference: Pose,
    /// Class at the lookahead point (None in transit and when done).
    pub(crate) segment: Option<SegmentClass>,
    /// Unit path tangent at the lookahead point (zero where there is none).
    pub(crate) tangent: Vec3,
    /// Stroke being followed or approached.
    pub(crate) stroke: u16,
    /// The end point the lookahead is clamped at, once it has reached it.
    gate: Option<Vec3>,
    /// True when holding at the end.
    pub(crate) done: bool,
}

impl Cursor {
    /// A cursor that starts `path` from the body's pose.
    pub(crate) fn start<const N: usize>(path: &Path<N>, body: &Pose) -> Self {
        let phase = if path.is_empty() {
            Phase::Done {
                hold: *body,
                stroke: 0,
            }
        } else {
            Phase::Transit {
                from: body.position,
                to: 0,
            }
        };
        Self {
            fingerprint: path.fingerprint(),
            phase,
            near: 0,
            ahead: 0,
        }
    }

    /// Fingerprint of the path this cursor belongs to.
    pub(crate) fn fingerprint(&self) -> u64 {
        self.fingerprint
    }

    /// The target for a body at `body`; advances the searches.
    pub(crate) fn lookahead<const N: usize>(
        &mut self,
        path: &Path<N>,
        body: &Pose,
        lookahead: f32,
    ) -> Lookahead {
        let p = &body.position;
        let found = match self.phase {
            Phase::Transit { from, to } => transit(path, &from, to, p, lookahead),
            Phase::Stroke => self.follow(path, p, lookahead),
            Phase::Done { hold, stroke } => Some(hold_at(hold, stroke)),
        };
        // Unreachable for a path that matches the fingerprint; hold rather than fail.
        found.unwrap_or_else(|| hold_at(*body, 0))
    }

    /// Moves to the next phase once the body at `p` is within `tolerance` of the gate.
    pub(crate) fn advance<const N: usize>(
        &mut self,
        path: &Path<N>,
        look: &Lookahead,
        p: &Vec3,
        tolerance: f32,
    ) {
        let Some(gate) = look.gate else { return };
        if (p - gate).norm() >= tolerance {
            return;
        }
        self.phase = match self.phase {
            Phase::Transit { to, .. } => {
                self.near = to;
                self.ahead = to;
                Phase::Stroke
            }
            Phase::Stroke => {
                let last = if path.has_segment(self.ahead) {
                    self.ahead.saturating_add(1)
                } else {
                    self.ahead
                };
                let next = last.saturating_add(1);
                match (path.node(last), path.node(next)) {
                    (Some(end), Some(_)) => Phase::Transit {
                        from: end.waypoint.position,
                        to: next,
                    },
                    (Some(end), None) => Phase::Done {
                        hold: pose_of(end),
                        stroke: end.waypoint.stroke,
                    },
                    _ => self.phase,
                }
            }
            done @ Phase::Done { .. } => done,
        };
        debug!("cursor: phase change at waypoint {}", self.ahead);
    }

    fn follow<const N: usize>(
        &mut self,
        path: &Path<N>,
        p: &Vec3,
        lookahead: f32,
    ) -> Option<Lookahead> {
        let (mut arc, mut dist2) = project(path, self.near, p)?;
        for _ in 0..MAX_SEARCH {
            let next = self.near.saturating_add(1);
            let Some((a, d2)) = path.segment(next).map(|s| project_on(s, p)) else {
                break;
            };
            if d2 > dist2 {
                break;
            }
            (self.near, arc, dist2) = (next, a, d2);
        }
        let target_arc = arc + lookahead;
        self.ahead = self.ahead.max(self.near);
        for _ in 0..MAX_SEARCH {
            let next = self.ahead.saturating_add(1);
            match path.segment(next) {
                Some((a, _)) if a.arc <= target_arc => self.ahead = next,
                _ => break,
            }
        }
        let Some((a, b)) = path.segment(self.ahead) else {
            // A stroke of one waypoint.
            let a = path.node(self.ahead)?;
            return Some(Lookahead {
                gate: Some(a.waypoint.position),
                ..on_node(a)
            });
        };
        let u = ((target_arc - a.arc) * a.inverse_length).clamp(0.0, 1.0);
        let chord = b.waypoint.position - a.waypoint.position;
        let at_end = u >= 1.0 && b.ends_stroke();
        Some(Lookahead {
            reference: Pose {
                position: a.waypoint.position + chord * u,
                orientation: nlerp(&a.waypoint.orientation, &b.waypoint.orientation, u),
            },
            segment: Some(if u < 0.5 {
                a.waypoint.segment
            } else {
                b.waypoint.segment
            }),
            tangent: chord * a.inverse_length,
            stroke: a.waypoint.stroke,
            gate: at_end.then_some(b.waypoint.position),
            done: false,
        })
    }
}

/// Arc length at the body's projection on segment `i` (or on waypoint `i` where no segment
/// starts), and the squared distance to it.
fn project<const N: usize>(path: &Path<N>, i: u32, p: &Vec3) -> Option<(f32, f32)> {
    match path.segment(i) {
        Some(segment) => Some(project_on(segment, p)),
        None => path
            .node(i)
            .map(|a| (a.arc, (p - a.waypoint.position).norm_squared())),
    }
}

fn project_on((a, b): (&Node, &Node), p: &Vec3) -> (f32, f32) {
    let chord = b.waypoint.position - a.waypoint.position;
    let k = a.inverse_length;
    let t = ((p - a.waypoint.position).dot(&chord) * (k * k)).clamp(0.0, 1.0);
    let foot = a.waypoint.position + chord * t;
    (a.arc + t * (b.arc - a.arc), (p - foot).norm_squared())
}

fn transit<const N: usize>(
    path: &Path<N>,
    from: &Vec3,
    to: u32,
    p: &Vec3,
    lookahead: f32,
) -> Option<Lookahead> {
    let dest = path.node(to)?;
    let line = dest.waypoint.position - from;
    let length = line.norm();
    let u = if length > 1e-9 {
        let t = ((p - from).dot(&line) / (length * length)).clamp(0.0, 1.0);
        (t + lookahead / length).min(1.0)
    } else {
        1.0
    };
    Some(Lookahead {
        reference: Pose {
            position: from + line * u,
            orientation: dest.waypoint.orientation,
        },
        segment: None,
        tangent: if length > 1e-9 {
            line / length
        } else {
            Vec3::zeros()
        },
        stroke: dest.waypoint.stroke,
        gate: (u >= 1.0).then_some(dest.waypoint.position),
        done: false,
    })
}

fn pose_of(n: &Node) -> Pose {
    Pose {
        position: n.waypoint.position,
        orientation: n.waypoint.orientation,
    }
}

fn on_node(n: &Node) -> Lookahead {
    Lookahead {
        reference: pose_of(n),
        segment: Some(n.waypoint.segment),
        tangent: Vec3::zeros(),
        stroke: n.waypoint.stroke,
        gate: None,
        done: false,
    }
}

fn hold_at(hold: Pose, stroke: u16) -> Lookahead {
    Lookahead {
        reference: hold,
        segment: None,
        tangent: Vec3::zeros(),
        stroke,
        gate: None,
        done: true,
    }
}
