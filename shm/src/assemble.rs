//! Reassembly of a chunked path into a core [`Path`], without allocating once made.

use crate::wire::{PathChunk, WireError, CHUNK};
use knack_core::Path;

/// Collects [`PathChunk`]s into a path. A path becomes available only when every chunk arrived
/// in order and every waypoint passed the core's validation; anything else discards the partial
/// path (the path in force is untouched).
pub struct PathAssembler<const N: usize> {
    building: Box<Path<N>>,
    ready: Box<Path<N>>,
    path_id: u64,
    next: u32,
}

impl<const N: usize> Default for PathAssembler<N> {
    fn default() -> Self {
        Self {
            building: Box::new(Path::new()),
            ready: Box::new(Path::new()),
            path_id: 0,
            next: 0,
        }
    }
}

impl<const N: usize> PathAssembler<N> {
    /// Takes one chunk. `Ok(Some(id))` when it completed path `id`, now in [`Self::path`].
    pub fn push(&mut self, chunk: &PathChunk) -> Result<Option<u64>, WireError> {
        let result = self.take(chunk);
        if result.is_err() {
            self.building.clear();
            self.next = 0;
        }
        result
    }

    /// The last completed path.
    pub fn path(&self) -> &Path<N> {
        &self.ready
    }

    /// The last completed path's box, for a caller to swap with its own (no copy, no
    /// allocation); [`Self::path`] then returns what the caller left there.
    pub fn completed_mut(&mut self) -> &mut Box<Path<N>> {
        &mut self.ready
    }

    fn take(&mut self, c: &PathChunk) -> Result<Option<u64>, WireError> {
        if c.format != crate::wire::FORMAT {
            return Err(WireError::Format { got: c.format });
        }
        let inconsistent = WireError::Chunk {
            path_id: c.path_id,
            index: c.index,
            chunks: c.chunks,
        };
        if c.index == 0 {
            self.building.clear();
            self.path_id = c.path_id;
            self.next = 0;
        }
        let fits = (c.total as usize) <= N
            && (c.total as usize).div_ceil(CHUNK).max(1) == c.chunks as usize;
        if c.path_id != self.path_id || c.index != self.next || !fits {
            return Err(inconsistent);
        }
        let count = c.count as usize;
        let part = c.waypoints.get(..count).ok_or(WireError::Count {
            what: "waypoint",
            count: c.count,
            max: CHUNK,
        })?;
        let base = self.building.len();
        for (k, w) in part.iter().enumerate() {
            let waypoint = w.waypoint(base + k)?;
            self.building.push(waypoint).map_err(WireError::Path)?;
        }
        self.next += 1;
        if self.next < c.chunks {
            return Ok(None);
        }
        if self.building.len() != c.total as usize {
            return Err(WireError::Total {
                path_id: c.path_id,
                got: self.building.len(),
                total: c.total,
            });
        }
        core::mem::swap(&mut self.building, &mut self.ready);
        self.building.clear();
        self.next = 0;
        Ok(Some(c.path_id))
    }
}
