//! FNV-1a digests of bit patterns: a cheap, platform-independent way to prove that two runs
//! (host and firmware, today and yesterday) produced the same bits.

use crate::controller::Output;
use crate::path::Waypoint;

const OFFSET: u64 = 0xcbf2_9ce4_8422_2325;
const PRIME: u64 = 0x0000_0100_0000_01b3;

/// 64-bit FNV-1a hasher.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Fnv64(u64);

impl Default for Fnv64 {
    fn default() -> Self {
        Self::new()
    }
}

impl Fnv64 {
    /// The empty digest.
    pub const fn new() -> Self {
        Self(OFFSET)
    }

    /// Mixes in bytes.
    pub fn write(&mut self, bytes: &[u8]) {
        for b in bytes {
            self.0 = (self.0 ^ u64::from(*b)).wrapping_mul(PRIME);
        }
    }

    /// Mixes in a float's bit pattern (little-endian).
    pub fn write_f32(&mut self, x: f32) {
        self.write(&x.to_bits().to_le_bytes());
    }

    fn write_f32s<'a>(&mut self, xs: impl IntoIterator<Item = &'a f32>) {
        for x in xs {
            self.write_f32(*x);
        }
    }

    pub(crate) fn write_waypoint(&mut self, w: &Waypoint) {
        self.write_f32s(w.position.iter());
        self.write_f32s(w.orientation.coords.iter());
        self.write(&w.stroke.to_le_bytes());
        self.write(&[w.segment as u8]);
    }

    /// Mixes in every field of a controller output sample.
    pub fn write_output(&mut self, o: &Output) {
        self.write(&o.tick.to_le_bytes());
        self.write_f32s(o.pose.position.iter());
        self.write_f32s(o.pose.orientation.coords.iter());
        self.write_f32s(o.velocity.iter());
        self.write_f32s(o.angular_velocity.iter());
        self.write_f32(o.speed);
        self.write_f32s(o.reference.position.iter());
        self.write_f32s(o.reference.orientation.coords.iter());
        self.write(&[
            o.segment.map_or(0xff, |s| s as u8),
            o.rules_acted.bits(),
            u8::from(o.done),
        ]);
        self.write(&o.stroke.to_le_bytes());
    }

    /// The digest so far.
    pub fn finish(&self) -> u64 {
        self.0
    }
}
