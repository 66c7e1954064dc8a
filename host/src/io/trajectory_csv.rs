//! Trajectory CSV: `t,x,y,z,qw,qx,qy,qz,vx,vy,vz,speed,segment,stroke`, one row per sample.

use super::{write_atomically, IoError};
use knack_core::Output;
use std::path::Path;

/// Writes controller outputs sampled at `rate_hz` (their tick gives the time).
pub fn write_trajectory_csv(file: &Path, outputs: &[Output], rate_hz: u32) -> Result<(), IoError> {
    write_atomically(file, |w| {
        writeln!(w, "t,x,y,z,qw,qx,qy,qz,vx,vy,vz,speed,segment,stroke")?;
        for o in outputs {
            let (p, q, v) = (
                &o.pose.position,
                o.pose.orientation.quaternion(),
                &o.velocity,
            );
            let t = o.tick as f64 / f64::from(rate_hz);
            let segment = o.segment.map_or("none", |s| s.name());
            writeln!(
                w,
                "{t},{},{},{},{},{},{},{},{},{},{},{},{segment},{}",
                p.x, p.y, p.z, q.w, q.i, q.j, q.k, v.x, v.y, v.z, o.speed, o.stroke
            )?;
        }
        Ok(())
    })
}
