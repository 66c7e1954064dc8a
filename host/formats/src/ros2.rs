//! ROS 2 messages in CDR, as MCAP files carry them for Foxglove, Rerun and `ros2 bag`: the
//! few standard types a knack run log uses, their `ros2msg` schema texts, and the CDR
//! encoding (little-endian, the 4-byte encapsulation header, each field aligned to its size
//! from the end of that header).

use knack_core::Pose;

/// A message type: its ROS 2 name and its `ros2msg` schema text, dependencies included.
#[derive(Clone, Copy, Debug)]
pub struct MessageType {
    pub name: &'static str,
    pub schema: &'static str,
}

// The `ros2msg` parts the schemas share; a dependency follows its user after a line of 80
// `=` and `MSG: ` with its name, as `ros2 bag` writes them.
macro_rules! dep {
    ($text:expr) => {
        concat!(
            "================================================================================\nMSG: ",
            $text
        )
    };
}
macro_rules! header {
    () => {
        concat!(
            dep!("std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n"),
            dep!("builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n")
        )
    };
}
macro_rules! pose {
    () => {
        concat!(
            dep!("geometry_msgs/Pose\ngeometry_msgs/Point position\ngeometry_msgs/Quaternion orientation\n"),
            dep!("geometry_msgs/Point\nfloat64 x\nfloat64 y\nfloat64 z\n"),
            dep!("geometry_msgs/Quaternion\nfloat64 x\nfloat64 y\nfloat64 z\nfloat64 w\n")
        )
    };
}

pub const POSE_STAMPED: MessageType = MessageType {
    name: "geometry_msgs/msg/PoseStamped",
    schema: concat!(
        "std_msgs/Header header\ngeometry_msgs/Pose pose\n",
        header!(),
        pose!()
    ),
};

pub const PATH: MessageType = MessageType {
    name: "nav_msgs/msg/Path",
    schema: concat!(
        "std_msgs/Header header\ngeometry_msgs/PoseStamped[] poses\n",
        header!(),
        dep!("geometry_msgs/PoseStamped\nstd_msgs/Header header\ngeometry_msgs/Pose pose\n"),
        pose!()
    ),
};

pub const FLOAT32: MessageType = MessageType {
    name: "std_msgs/msg/Float32",
    schema: "float32 data\n",
};

pub const STRING: MessageType = MessageType {
    name: "std_msgs/msg/String",
    schema: "string data\n",
};

/// A CDR message being written.
pub struct Cdr(Vec<u8>);

impl Default for Cdr {
    fn default() -> Self {
        Self::new()
    }
}

impl Cdr {
    /// An empty little-endian CDR message (its encapsulation header written).
    pub fn new() -> Self {
        Self(vec![0, 1, 0, 0])
    }

    fn align(&mut self, size: usize) {
        while !(self.0.len() - 4).is_multiple_of(size) {
            self.0.push(0);
        }
    }

    /// A primitive's little-endian bytes, aligned to its size.
    fn primitive<const N: usize>(&mut self, bytes: [u8; N]) -> &mut Self {
        self.align(N);
        self.0.extend_from_slice(&bytes);
        self
    }

    pub fn u32(&mut self, v: u32) -> &mut Self {
        self.primitive(v.to_le_bytes())
    }

    pub fn i32(&mut self, v: i32) -> &mut Self {
        self.primitive(v.to_le_bytes())
    }

    pub fn f32(&mut self, v: f32) -> &mut Self {
        self.primitive(v.to_le_bytes())
    }

    pub fn f64(&mut self, v: f64) -> &mut Self {
        self.primitive(v.to_le_bytes())
    }

    /// A string: its length with the terminating NUL, its bytes, the NUL.
    pub fn string(&mut self, s: &str) -> &mut Self {
        self.u32(s.len() as u32 + 1);
        self.0.extend_from_slice(s.as_bytes());
        self.0.push(0);
        self
    }

    /// A `std_msgs/Header`: the stamp from nanoseconds, and the frame.
    pub fn header(&mut self, stamp_ns: u64, frame: &str) -> &mut Self {
        let sec = (stamp_ns / 1_000_000_000).min(i32::MAX as u64) as i32;
        self.i32(sec)
            .u32((stamp_ns % 1_000_000_000) as u32)
            .string(frame)
    }

    /// A `geometry_msgs/Pose`, each f32 widened exactly to f64.
    pub fn pose(&mut self, pose: &Pose) -> &mut Self {
        let (p, q) = (pose.position, pose.orientation.quaternion());
        for v in [p.x, p.y, p.z, q.i, q.j, q.k, q.w] {
            self.f64(f64::from(v));
        }
        self
    }

    pub fn finish(&mut self) -> Vec<u8> {
        std::mem::take(&mut self.0)
    }
}

/// A `geometry_msgs/msg/PoseStamped`.
pub fn pose_stamped(stamp_ns: u64, frame: &str, pose: &Pose) -> Vec<u8> {
    Cdr::new().header(stamp_ns, frame).pose(pose).finish()
}

/// A `nav_msgs/msg/Path` of `(stamp, pose)` pairs, all in `frame`.
pub fn path(stamp_ns: u64, frame: &str, poses: &[(u64, Pose)]) -> Vec<u8> {
    let mut cdr = Cdr::new();
    cdr.header(stamp_ns, frame).u32(poses.len() as u32);
    for (stamp, pose) in poses {
        cdr.header(*stamp, frame).pose(pose);
    }
    cdr.finish()
}

/// A `std_msgs/msg/Float32`.
pub fn float32(v: f32) -> Vec<u8> {
    Cdr::new().f32(v).finish()
}

/// A `std_msgs/msg/String`.
pub fn string(s: &str) -> Vec<u8> {
    Cdr::new().string(s).finish()
}

/// Why a CDR message could not be read.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum CdrError {
    #[error("{0} bytes: shorter than a CDR std_msgs/String")]
    Short(usize),
    #[error("encapsulation {0:02x?}: not little-endian CDR")]
    Encapsulation([u8; 4]),
    #[error("string length {length} past the message's {available} bytes")]
    Length { length: usize, available: usize },
    #[error("string not NUL-terminated or not UTF-8")]
    Text,
}

/// The text of a `std_msgs/msg/String` in little-endian CDR.
pub fn read_string(data: &[u8]) -> Result<&str, CdrError> {
    let (Some(head), Some(length)) = (data.get(..4), data.get(4..8)) else {
        return Err(CdrError::Short(data.len()));
    };
    if head != [0, 1, 0, 0] {
        let mut h = [0; 4];
        h.copy_from_slice(head);
        return Err(CdrError::Encapsulation(h));
    }
    let mut n = [0; 4];
    n.copy_from_slice(length);
    let length = u32::from_le_bytes(n) as usize;
    let available = data.len() - 8;
    let text = data
        .get(8..8usize.saturating_add(length))
        .ok_or(CdrError::Length { length, available })?;
    match text.split_last() {
        Some((0, text)) => std::str::from_utf8(text).map_err(|_| CdrError::Text),
        _ => Err(CdrError::Text),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use knack_core::{Quat, Vec3};

    #[test]
    fn schemas_name_each_dependency_once() {
        for name in [
            "std_msgs/Header",
            "geometry_msgs/Point",
            "geometry_msgs/Quaternion",
        ] {
            assert_eq!(PATH.schema.matches(&format!("MSG: {name}\n")).count(), 1);
        }
        assert!(POSE_STAMPED.schema.starts_with("std_msgs/Header header\n"));
    }

    /// Layout: header, stamp, the frame string padded to 8, then seven f64.
    #[test]
    fn a_pose_stamped_is_laid_out_as_cdr_says() {
        let pose = Pose {
            position: Vec3::new(1.0, 2.0, 3.0),
            orientation: Quat::identity(),
        };
        let m = pose_stamped(1_500_000_000, "w", &pose);
        assert_eq!(&m[..4], &[0, 1, 0, 0]);
        assert_eq!(&m[4..8], &1i32.to_le_bytes());
        assert_eq!(&m[8..12], &500_000_000u32.to_le_bytes());
        assert_eq!(&m[12..16], &2u32.to_le_bytes());
        assert_eq!(&m[16..18], b"w\0");
        // 18 bytes in, 14 after the header: padded to 16 after it.
        assert_eq!(&m[20..28], &1f64.to_le_bytes());
        assert_eq!(m.len(), 20 + 7 * 8);
        assert_eq!(&m[m.len() - 8..], &1f64.to_le_bytes(), "w last");
    }

    #[test]
    fn a_string_reads_back_and_damage_is_named() {
        let m = string("{\"kind\":\"end\"}");
        assert_eq!(read_string(&m), Ok("{\"kind\":\"end\"}"));
        assert_eq!(read_string(&m[..6]), Err(CdrError::Short(6)));
        assert!(matches!(
            read_string(&m[..m.len() - 3]),
            Err(CdrError::Length { .. })
        ));
        let mut big = m.clone();
        big[0] = 1;
        assert!(matches!(read_string(&big), Err(CdrError::Encapsulation(_))));
    }
}
