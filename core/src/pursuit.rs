//! Pure pursuit on a lookahead pose, with bounded work per tick, in a frame local to the path.
//!
//! The cursor keeps the tool's **progress** along the current stroke: a segment and a distance
//! along it. Progress never goes back. Each tick it moves to the point nearest the tool within
//! the window from the progress point to last tick's lookahead point, found over every segment
//! of the window (not by walking while the distance shrinks), so a hairpin, a U-turn narrower
//! than the lookahead, or a full reversal cannot trap it in a local minimum: the tool heads for
//! the lookahead point, which lies in the window, and the nearest point follows it there. The
//! lookahead point then lies `lookahead` metres of arc beyond the new progress.
//!
//! Both searches move at most [`MAX_SEARCH`] segments per tick, so a tick costs the same on a
//! path of ten waypoints or ten million (on a path whose segments are shorter than
//! lookahead / 16 the lookahead point catches up over a few ticks). Distances along the stroke
//! are kept relative to the progress point, never as arc lengths from the stroke's start, so
//! they stay as precise far along a stroke as near its start.
//!
//! Positions are relative to an origin the controller moves with the tool (see
//! `Controller`), given here as `origin`: every waypoint is taken as `waypoint − origin`.
//!
//! Strokes: the lookahead never runs past the end of the current stroke. Once the tool is
//! within `arrival_tolerance` of that end, a *transit* starts: pursuit along the straight line
//! from the stroke's end to the next stroke's first waypoint, toward that waypoint's
//! orientation, with no segment class (so no rule acts: the spray is off). A new path begins
//! with a transit from wherever the tool is. After the last stroke's end is reached, the
//! controller holds that pose and reports `done`.

use crate::geometry::{nlerp, Pose, Vec3};
use crate::path::{Node, Path, Proximity, SegmentClass};

/// Most segments the nearest-point or lookahead search advances in one tick.
pub const MAX_SEARCH: u32 = 16;

/// Most segments the rear nearest-point descent moves in one tick.
const REAR_STEPS: u32 = 2;

/// Two candidates for the progress point whose squared distances from the tool differ by
/// less than the square of this are a tie, metres: a margin of this much for a tool on the
/// path (the rest point of a full reversal), FOLD² / 2d for one d off it. The legs of a full
/// reversal 100 m from the origin are rounded apart by up to about 8 µm; on any other path
/// the tie moves the progress at most this far ahead of the nearest point.
const FOLD: f32 = 5e-5;

/// Progress smaller than this does not count as motion for the stall watch, metres.
const MOTION: f32 = 1e-6;

#[derive(Clone, Copy, Debug, PartialEq)]
enum Phase {
    /// Straight-line move from `from` (absolute) to waypoint `to`, the first of a stroke;
    /// `reached` is the fraction of the line the tool's projection has reached.
    Transit { from: Vec3, to: u32, reached: f32 },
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
    /// The segment the progress point lies on, and its distance along it, metres.
    near: u32,
    along: f32,
    /// The segment the lookahead point lies on, its distance along it, and the arc from the
    /// start of segment `near` to the start of segment `ahead`, metres.
    ahead: u32,
    ahead_along: f32,
    gap: f32,
    /// The second descent's segment (see [`Cursor::nearest`]) and the arc from its start to
    /// the start of segment `ahead`, metres.
    rear: u32,
    rear_gap: f32,
    /// Stall watch: the progress (or approach) gathered toward the next [`MOTION`], the ticks
    /// since it last reached it, and the target of the last tick with the closest the tool has
    /// come to it since the target last moved.
    moved: f32,
    still: u32,
    target: Vec3,
    closest: f32,
}

/// Where on a segment its point nearest the tool lies.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Side {
    Start,
    Inside,
    End,
}

/// A candidate for the progress point: a segment, the distance along it, the squared distance
/// from the tool, and the arc from the segment's start to the lookahead segment's start.
#[derive(Clone, Copy, Debug)]
struct Nearest {
    segment: u32,
    along: f32,
    d2: f32,
    gap: f32,
    side: Side,
}

/// The pursuit target for one tick, relative to the origin.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Lookahead {
    /// The untilted lookahead pose.
    pub(crate) reference: Pose,
    /// Class at the lookahead point (None in transit and when done).
    pub(crate) segment: Option<SegmentClass>,
    /// The tagged node distances at the progress point's nearer waypoint ([`Proximity::NONE`]
    /// in transit and when done).
    pub(crate) proximity: Proximity,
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
    /// A cursor that starts `path` from the body's (absolute) pose.
    pub(crate) fn start<const N: usize>(path: &Path<N>, body: &Pose) -> Self {
        Self::resume(path, body, 0)
    }

    /// A cursor that goes on with `path` from the body's pose at waypoint `next` (the last
    /// waypoint if `next` is past it): a transit there, then the stroke onward.
    pub(crate) fn resume<const N: usize>(path: &Path<N>, body: &Pose, next: u32) -> Self {
        let phase = match path.len().checked_sub(1) {
            None => Phase::Done {
                hold: *body,
                stroke: 0,
            },
            Some(last) => Phase::Transit {
                from: body.position,
                to: next.min(last as u32),
                reached: 0.0,
            },
        };
        Self {
            fingerprint: path.fingerprint(),
            phase,
            near: 0,
            along: 0.0,
            ahead: 0,
            ahead_along: 0.0,
            gap: 0.0,
            rear: 0,
            rear_gap: 0.0,
            moved: 0.0,
            still: 0,
            target: Vec3::zeros(),
            closest: f32::INFINITY,
        }
    }

    /// Fingerprint of the path this cursor belongs to.
    pub(crate) fn fingerprint(&self) -> u64 {
        self.fingerprint
    }

    /// The waypoint the tool is at or heading for: the start of the progress segment, or the
    /// transit's destination (the last one when done).
    pub(crate) fn waypoint(&self) -> u32 {
        match self.phase {
            Phase::Transit { to, .. } => to,
            _ => self.near,
        }
    }

    /// The absolute point the controller's origin should sit on: the waypoint of
    /// [`Self::waypoint`], or the pose held.
    pub(crate) fn anchor<const N: usize>(&self, path: &Path<N>) -> Option<Vec3> {
        match self.phase {
            Phase::Done { hold, .. } => Some(hold.position),
            _ => path.node(self.waypoint()).map(|n| n.waypoint.position),
        }
    }

    /// Ticks since the tool last made [`MOTION`] of progress along the path.
    pub(crate) fn still_ticks(&self) -> u32 {
        self.still
    }

    /// The target for a body at `p` (relative to `origin`); advances the searches.
    pub(crate) fn lookahead<const N: usize>(
        &mut self,
        path: &Path<N>,
        p: &Vec3,
        origin: &Vec3,
        lookahead: f32,
    ) -> Lookahead {
        let found = match self.phase {
            Phase::Transit { from, to, reached } => {
                self.transit(path, &from, to, reached, p, origin, lookahead)
            }
            Phase::Stroke => self.follow(path, p, origin, lookahead),
            Phase::Done { hold, stroke } => {
                self.still = 0;
                Some(hold_at(&hold, origin, stroke))
            }
        };
        // Unreachable for a path that matches the fingerprint; hold rather than fail.
        found.unwrap_or_else(|| {
            hold_at(
                &Pose {
                    position: p + origin,
                    orientation: nalgebra::UnitQuaternion::identity(),
                },
                origin,
                0,
            )
        })
    }

    /// Counts `progress` (metres gained this tick) toward the stall watch.
    fn progressed(&mut self, progress: f32) {
        self.moved += progress.max(0.0);
    }

    /// The stall watch, once a tick: the tool moves if it progresses along the path or comes
    /// closer to a target that stands still (a lookahead point it cuts toward across a small
    /// loop, or a stroke's end it creeps up on).
    fn watch(&mut self, target: Vec3, distance: f32) {
        if target != self.target {
            (self.target, self.closest) = (target, distance);
        } else if distance < self.closest {
            self.moved += self.closest - distance;
            self.closest = distance;
        }
        if self.moved >= MOTION {
            (self.moved, self.still) = (0.0, 0);
        } else {
            self.still = self.still.saturating_add(1);
        }
    }

    /// Moves to the next phase once the body at `p` is within `tolerance` of the gate.
    pub(crate) fn advance<const N: usize>(
        &mut self,
        path: &Path<N>,
        look: &Lookahead,
        p: &Vec3,
        tolerance: f32,
    ) {
        let target = look.gate.unwrap_or(look.reference.position);
        let distance = (p - target).norm();
        self.watch(target, distance);
        if look.gate.is_none() || distance >= tolerance {
            return;
        }
        self.phase = match self.phase {
            Phase::Transit { to, .. } => {
                (self.near, self.along) = (to, 0.0);
                (self.ahead, self.ahead_along, self.gap) = (to, 0.0, 0.0);
                (self.rear, self.rear_gap) = (to, 0.0);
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
                        reached: 0.0,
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
        origin: &Vec3,
        lookahead: f32,
    ) -> Option<Lookahead> {
        if !path.has_segment(self.near) {
            // A stroke of one waypoint: its end is its start.
            let a = path.node(self.near)?;
            let mut look = on_node(a, origin);
            look.gate = Some(look.reference.position);
            self.still = 0;
            return Some(look);
        }
        let before = (self.near, self.along, self.gap);
        self.nearest(path, p, origin);
        let gained = self.gained(before);
        self.progressed(gained);
        self.reach(path, lookahead);
        let (a, b) = path.segment(self.ahead)?;
        let length = a.length();
        let u = (self.ahead_along / length).clamp(0.0, 1.0);
        let (pa, pb) = (a.waypoint.position - origin, b.waypoint.position - origin);
        let chord = pb - pa;
        let at_end = u >= 1.0 && b.ends_stroke();
        Some(Lookahead {
            reference: Pose {
                position: pa + chord * u,
                orientation: nlerp(&a.waypoint.orientation, &b.waypoint.orientation, u),
            },
            segment: Some(if u < 0.5 {
                a.waypoint.segment
            } else {
                b.waypoint.segment
            }),
            proximity: self.progress_proximity(path),
            tangent: chord * a.inverse_length,
            stroke: a.waypoint.stroke,
            gate: at_end.then_some(pb),
            done: false,
        })
    }

    /// The node distances tagged on the progress segment's waypoint nearer the progress point.
    fn progress_proximity<const N: usize>(&self, path: &Path<N>) -> Proximity {
        match path.segment(self.near) {
            Some((a, b)) if self.along * a.inverse_length >= 0.5 => b.waypoint.proximity,
            Some((a, _)) => a.waypoint.proximity,
            None => Proximity::NONE,
        }
    }

    /// Moves the progress point to the point nearest `p` between it and the lookahead point.
    /// Two descents look for it, each moving to the neighbouring segment while the nearest
    /// point lies on the end shared with it and the neighbour is no farther: one forward from
    /// the progress point (at most [`MAX_SEARCH`] / 2 segments a tick), and a *rear* one that
    /// keeps its place from tick to tick, moves at most [`REAR_STEPS`] segments a tick, and
    /// starts over from the lookahead point whenever that is nearer. The nearer wins; on a tie
    /// the rear. A hairpin or a U-turn narrower than the lookahead leaves a local minimum near
    /// each end of the window: the tool heads for the lookahead point, so the rear minimum
    /// becomes the nearer and the progress jumps there, never back.
    fn nearest<const N: usize>(&mut self, path: &Path<N>, p: &Vec3, origin: &Vec3) {
        let Some(mut forward) = self.candidate(path, self.near, self.gap, p, origin) else {
            return;
        };
        for _ in 0..MAX_SEARCH / 2 {
            let k = forward.segment.saturating_add(1);
            if forward.side != Side::End || k > self.ahead {
                break;
            }
            let gap = forward.gap - path.node(forward.segment).map_or(0.0, Node::length);
            match self.candidate(path, k, gap, p, origin) {
                Some(next) if next.d2 <= forward.d2 => forward = next,
                _ => break,
            }
        }
        let best = match self.descend_rear(path, &forward, p, origin) {
            // On a near tie the rear wins: after a full reversal the two legs coincide, and
            // the point half a lookahead before the turn is also the lookahead point on the
            // way back, where the tool comes to rest; keeping the forward one there would hold
            // the progress for ever. Rounding parts the legs by a few micrometres, so a tie
            // is anything within `FOLD`.
            Some(rear) if rear.d2 <= forward.d2 + FOLD * FOLD => rear,
            _ => forward,
        };
        (self.near, self.along, self.gap) = (best.segment, best.along, best.gap);
        if self.near == self.ahead {
            self.gap = 0.0;
        }
    }

    /// Moves the rear descent within the window beyond the forward descent's segment; returns
    /// its point.
    fn descend_rear<const N: usize>(
        &mut self,
        path: &Path<N>,
        forward: &Nearest,
        p: &Vec3,
        origin: &Vec3,
    ) -> Option<Nearest> {
        let floor = forward.segment;
        if self.ahead <= floor {
            return None;
        }
        if self.rear <= floor || self.rear > self.ahead {
            // Merged with the forward descent (or a stale place): rest just beyond it.
            let k = floor + 1;
            let length = path.node(floor).map_or(0.0, Node::length);
            (self.rear, self.rear_gap) = (k, forward.gap - length);
        }
        let mut at = self.candidate(path, self.rear, self.rear_gap, p, origin)?;
        if self.rear != self.ahead {
            if let Some(look) = self.candidate(path, self.ahead, 0.0, p, origin) {
                if look.d2 < at.d2 {
                    at = look;
                }
            }
        }
        for _ in 0..REAR_STEPS {
            let step = match at.side {
                Side::Start if at.segment > floor + 1 => {
                    let k = at.segment - 1;
                    let gap = at.gap + path.node(k).map_or(0.0, Node::length);
                    self.candidate(path, k, gap, p, origin)
                }
                Side::End if at.segment < self.ahead => {
                    let gap = at.gap - path.node(at.segment).map_or(0.0, Node::length);
                    self.candidate(path, at.segment + 1, gap, p, origin)
                }
                _ => None,
            };
            match step {
                Some(next) if next.d2 < at.d2 => at = next,
                _ => break,
            }
        }
        (self.rear, self.rear_gap) = (at.segment, at.gap);
        Some(at)
    }

    /// The point of segment `k` nearest `p`, within the window (not behind the progress point,
    /// not beyond the lookahead point); `gap` is the arc from the segment's start to the start
    /// of segment `ahead`.
    fn candidate<const N: usize>(
        &self,
        path: &Path<N>,
        k: u32,
        gap: f32,
        p: &Vec3,
        origin: &Vec3,
    ) -> Option<Nearest> {
        let (a, b) = path.segment(k)?;
        let lo = if k == self.near { self.along } else { 0.0 };
        let hi = if k == self.ahead {
            self.ahead_along
        } else {
            a.length()
        }
        .max(lo);
        let pa = a.waypoint.position - origin;
        let chord = b.waypoint.position - a.waypoint.position;
        let t = (p - pa).dot(&chord) * a.inverse_length;
        let (along, side) = if t <= lo {
            (lo, Side::Start)
        } else if t >= hi {
            (hi, Side::End)
        } else {
            (t, Side::Inside)
        };
        let d2 = (p - (pa + chord * (along * a.inverse_length))).norm_squared();
        Some(Nearest {
            segment: k,
            along,
            d2,
            gap,
            side,
        })
    }

    /// Metres of stroke between the progress point `before` (with its gap to the lookahead
    /// segment, which has not moved since) and the current one.
    fn gained(&self, before: (u32, f32, f32)) -> f32 {
        let (_, along, gap) = before;
        (gap - self.gap) + (self.along - along)
    }

    /// Places the lookahead point `lookahead` metres of stroke beyond the progress point,
    /// advancing at most [`MAX_SEARCH`] segments; clamped at the stroke's end.
    fn reach<const N: usize>(&mut self, path: &Path<N>, lookahead: f32) {
        let mut target = self.along + lookahead - self.gap;
        for _ in 0..MAX_SEARCH {
            let length = path.node(self.ahead).map_or(0.0, Node::length);
            if target <= length || !path.has_segment(self.ahead.saturating_add(1)) {
                break;
            }
            target -= length;
            self.gap += length;
            self.rear_gap += length;
            self.ahead += 1;
        }
        let length = path.node(self.ahead).map_or(0.0, Node::length);
        self.ahead_along = target.clamp(0.0, length);
    }

    #[allow(clippy::too_many_arguments)]
    fn transit<const N: usize>(
        &mut self,
        path: &Path<N>,
        from: &Vec3,
        to: u32,
        reached: f32,
        p: &Vec3,
        origin: &Vec3,
        lookahead: f32,
    ) -> Option<Lookahead> {
        let dest = path.node(to)?;
        let start = from - origin;
        let end = dest.waypoint.position - origin;
        let line = end - start;
        let length = line.norm();
        let (t, u) = if length > 1e-9 {
            let t = ((p - start).dot(&line) / (length * length)).clamp(reached, 1.0);
            (t, (t + lookahead / length).min(1.0))
        } else {
            (1.0, 1.0)
        };
        self.progressed((t - reached) * length);
        self.phase = Phase::Transit {
            from: *from,
            to,
            reached: t,
        };
        Some(Lookahead {
            reference: Pose {
                position: start + line * u,
                orientation: dest.waypoint.orientation,
            },
            segment: None,
            proximity: Proximity::NONE,
            tangent: if length > 1e-9 {
                line / length
            } else {
                Vec3::zeros()
            },
            stroke: dest.waypoint.stroke,
            gate: (u >= 1.0).then_some(end),
            done: false,
        })
    }
}

fn pose_of(n: &Node) -> Pose {
    Pose {
        position: n.waypoint.position,
        orientation: n.waypoint.orientation,
    }
}

fn on_node(n: &Node, origin: &Vec3) -> Lookahead {
    Lookahead {
        reference: Pose {
            position: n.waypoint.position - origin,
            orientation: n.waypoint.orientation,
        },
        segment: Some(n.waypoint.segment),
        proximity: n.waypoint.proximity,
        tangent: Vec3::zeros(),
        stroke: n.waypoint.stroke,
        gate: None,
        done: false,
    }
}

fn hold_at(hold: &Pose, origin: &Vec3, stroke: u16) -> Lookahead {
    Lookahead {
        reference: Pose {
            position: hold.position - origin,
            orientation: hold.orientation,
        },
        segment: None,
        proximity: Proximity::NONE,
        tangent: Vec3::zeros(),
        stroke,
        gate: None,
        done: true,
    }
}
