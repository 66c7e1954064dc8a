//! npz files (numpy's `savez`: a zip of `.npy` arrays, stored uncompressed), written as the data
//! arrives and read back with the file and array named in every error.
//!
//! [`NpzStream`] keeps each array's elements in a temporary file until [`NpzStream::finish`]
//! writes the zip, so memory does not grow with the data. The bytes are exactly those that
//! `ndarray_npy::NpzWriter` writes for the same arrays held whole.

use crate::FileError;
use ndarray::{ArrayBase, DataOwned, Dimension};
use ndarray_npy::{ReadNpyExt, ReadableElement};
use std::fs::File;
use std::io::{self, BufReader, BufWriter, Read, Seek, Write};
use std::path::{Path, PathBuf};
use zip::write::SimpleFileOptions;
use zip::{CompressionMethod, ZipWriter};

/// An element type of an npy array: its numpy type descriptor and its little-endian bytes.
pub trait Element: Copy {
    /// numpy's `descr` for it.
    const DESCR: &'static str;
    /// Appends its little-endian bytes.
    fn put(self, out: &mut Vec<u8>);
}

macro_rules! element {
    ($t:ty, $descr:literal) => {
        impl Element for $t {
            const DESCR: &'static str = $descr;
            fn put(self, out: &mut Vec<u8>) {
                out.extend_from_slice(&self.to_le_bytes());
            }
        }
    };
}
element!(f32, "<f4");
element!(i32, "<i4");
element!(i64, "<i8");

/// The `.npy` (version 1.0) header of a C-order array, as numpy writes it: the magic string,
/// the version, the header length, the dictionary, padded with spaces to a multiple of 64.
fn npy_header(descr: &str, shape: &[usize]) -> io::Result<Vec<u8>> {
    let dims: Vec<String> = shape.iter().map(usize::to_string).collect();
    let dims = match dims.as_slice() {
        [one] => format!("({one},)"),
        _ => format!("({})", dims.join(", ")),
    };
    let dict = format!("{{'descr': '{descr}', 'fortran_order': False, 'shape': {dims}}}");
    let unpadded = 10 + dict.len() + 1;
    let total = unpadded + (64 - unpadded % 64);
    let length = u16::try_from(total - 10).map_err(|_| io::Error::other("npy header too long"))?;
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"\x93NUMPY\x01\x00");
    out.extend_from_slice(&length.to_le_bytes());
    out.extend_from_slice(dict.as_bytes());
    out.resize(total - 1, b' ');
    out.push(b'\n');
    Ok(out)
}

/// One array of an [`NpzStream`], as [`NpzStream::array`] made it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ArrayId(usize);

struct Column {
    name: String,
    descr: &'static str,
    /// The shape after the first axis.
    row_shape: Vec<usize>,
    /// Elements per row (the product of the shape after the first axis).
    per_row: usize,
    elements: usize,
    temp: PathBuf,
    writer: BufWriter<File>,
}

/// An npz file being written array by array, row by row (see the module doc).
pub struct NpzStream {
    dir: PathBuf,
    columns: Vec<Column>,
}

impl NpzStream {
    /// A stream whose temporary files go into `dir` (an existing folder the caller owns).
    pub fn new(dir: &Path) -> Self {
        Self {
            dir: dir.to_path_buf(),
            columns: Vec::new(),
        }
    }

    /// Adds array `name` of element type `T` whose rows have shape `row_shape` (empty for a
    /// one-dimensional array). Arrays are written in the order they were added.
    pub fn array<T: Element>(
        &mut self,
        name: &str,
        row_shape: &[usize],
    ) -> Result<ArrayId, FileError> {
        let temp = self.dir.join(format!("{name}.{}.raw", self.columns.len()));
        let file = File::create(&temp).map_err(|e| FileError::io(&temp, e))?;
        self.columns.push(Column {
            name: name.to_string(),
            descr: T::DESCR,
            row_shape: row_shape.to_vec(),
            per_row: row_shape.iter().product(),
            elements: 0,
            temp,
            writer: BufWriter::with_capacity(1 << 16, file),
        });
        Ok(ArrayId(self.columns.len() - 1))
    }

    fn column(&mut self, id: ArrayId) -> io::Result<&mut Column> {
        self.columns
            .get_mut(id.0)
            .ok_or_else(|| io::Error::other("no such array"))
    }

    /// Appends whole rows to array `id` (`values.len()` a multiple of its row size).
    pub fn push<T: Element>(&mut self, id: ArrayId, values: &[T]) -> io::Result<()> {
        let c = self.column(id)?;
        if c.descr != T::DESCR || !values.len().is_multiple_of(c.per_row.max(1)) {
            return Err(io::Error::other(format!(
                "array {}: {} elements of the wrong type or not whole rows",
                c.name,
                values.len()
            )));
        }
        let mut bytes = Vec::with_capacity(std::mem::size_of_val(values));
        values.iter().for_each(|v| v.put(&mut bytes));
        c.writer.write_all(&bytes)?;
        c.elements += values.len();
        Ok(())
    }

    /// Rows written so far to array `id`.
    pub fn rows(&self, id: ArrayId) -> usize {
        self.columns
            .get(id.0)
            .map_or(0, |c| c.elements / c.per_row.max(1))
    }

    /// The raw little-endian bytes written so far to array `id`, to read back (a second pass).
    pub fn read_back(&mut self, id: ArrayId) -> io::Result<impl Read> {
        let c = self.column(id)?;
        c.writer.flush()?;
        Ok(BufReader::with_capacity(1 << 16, File::open(&c.temp)?))
    }

    /// Writes the npz into `out` and removes the temporary files.
    pub fn finish<W: Write + Seek>(mut self, out: W) -> io::Result<W> {
        let mut zip = ZipWriter::new(out);
        for c in &mut self.columns {
            c.writer.flush()?;
            let mut shape = vec![c.elements / c.per_row.max(1)];
            shape.extend_from_slice(&c.row_shape);
            let header = npy_header(c.descr, &shape)?;
            let bytes = header.len() as u64 + std::fs::metadata(&c.temp)?.len();
            let options = SimpleFileOptions::default()
                .compression_method(CompressionMethod::Stored)
                .large_file(bytes >= u64::from(u32::MAX));
            zip.start_file(format!("{}.npy", c.name), options)
                .map_err(io::Error::other)?;
            zip.write_all(&header)?;
            io::copy(&mut File::open(&c.temp)?, &mut zip)?;
            let _ = std::fs::remove_file(&c.temp);
        }
        zip.finish().map_err(io::Error::other)
    }
}

impl Drop for NpzStream {
    fn drop(&mut self) {
        for c in &self.columns {
            let _ = std::fs::remove_file(&c.temp);
        }
    }
}

/// An npz file open for reading arrays by name.
pub struct Npz {
    file: PathBuf,
    zip: zip::ZipArchive<File>,
}

/// Deflate cannot expand data more than about 1032 times; a zip entry that claims more is lying
/// about its size.
const MAX_DEFLATE_RATIO: u64 = 1100;

impl Npz {
    /// Opens `file`.
    pub fn open(file: &Path) -> Result<Self, FileError> {
        let f = crate::open_regular(file)?;
        let zip = zip::ZipArchive::new(f)
            .map_err(|e| FileError::unusable(file, format!("not an npz file: {e}")))?;
        Ok(Self {
            file: file.to_path_buf(),
            zip,
        })
    }

    /// Array `name`, of element type and dimension `A`, `D`. Its header is checked against the
    /// bytes the file holds before anything is allocated for it.
    pub fn array<S, D>(&mut self, name: &str) -> Result<ArrayBase<S, D>, FileError>
    where
        S: DataOwned,
        S::Elem: ReadableElement,
        D: Dimension,
    {
        let bad = |what: String| FileError::unusable(&self.file, format!("array {name}: {what}"));
        let entry = [format!("{name}.npy"), name.to_string()]
            .into_iter()
            .find(|n| self.zip.index_for_name(n).is_some())
            .ok_or_else(|| bad("not in the file".into()))?;
        {
            let mut e = self.zip.by_name(&entry).map_err(|e| bad(e.to_string()))?;
            let (size, packed) = (e.size(), e.compressed_size());
            if e.compression() != CompressionMethod::Stored
                && size > packed.saturating_mul(MAX_DEFLATE_RATIO)
            {
                return Err(bad(format!(
                    "the zip entry claims {size} bytes from {packed} compressed"
                )));
            }
            let (header, data) = npy_extent(&mut e).map_err(bad)?;
            if Some(size) != header.checked_add(data) {
                return Err(bad(format!(
                    "its header claims {data} bytes of data, the file holds {}",
                    size.saturating_sub(header)
                )));
            }
        }
        let e = self.zip.by_name(&entry).map_err(|e| bad(e.to_string()))?;
        ArrayBase::<S, D>::read_npy(e).map_err(|e| bad(e.to_string()))
    }

    /// The file's name.
    pub fn file(&self) -> &Path {
        &self.file
    }
}

/// The length of an npy stream's header and the data bytes its shape and type claim.
fn npy_extent(r: &mut impl Read) -> Result<(u64, u64), String> {
    let mut start = [0u8; 8];
    r.read_exact(&mut start)
        .map_err(|_| "not an npy array (too short)".to_string())?;
    if &start[..6] != b"\x93NUMPY" {
        return Err("not an npy array (no magic string)".into());
    }
    let (len, prefix) = match start[6] {
        1 => {
            let mut l = [0u8; 2];
            r.read_exact(&mut l).map_err(|e| e.to_string())?;
            (u64::from(u16::from_le_bytes(l)), 10)
        }
        2 | 3 => {
            let mut l = [0u8; 4];
            r.read_exact(&mut l).map_err(|e| e.to_string())?;
            (u64::from(u32::from_le_bytes(l)), 12)
        }
        v => return Err(format!("npy version {v} is not one numpy writes")),
    };
    if len > 1 << 16 {
        return Err(format!("an npy header of {len} bytes"));
    }
    let mut dict = Vec::new();
    r.take(len)
        .read_to_end(&mut dict)
        .map_err(|e| e.to_string())?;
    let dict = String::from_utf8_lossy(&dict);
    let field = |key: &str| {
        let at = dict.find(&format!("'{key}':"))? + key.len() + 3;
        Some(dict[at..].trim_start())
    };
    let descr = field("descr").ok_or("the npy header has no descr")?;
    let width: u64 = descr
        .trim_start_matches(['\'', '<', '>', '|', '='])
        .trim_start_matches(char::is_alphabetic)
        .split('\'')
        .next()
        .and_then(|w| w.parse().ok())
        .ok_or("the npy header's descr has no element size")?;
    let shape = field("shape")
        .and_then(|s| s.strip_prefix('('))
        .and_then(|s| s.split(')').next())
        .ok_or("the npy header has no shape")?;
    let mut elements = 1u64;
    for dim in shape.split(',').map(str::trim).filter(|d| !d.is_empty()) {
        let dim: u64 = dim
            .parse()
            .map_err(|_| format!("shape entry {dim:?} is not a size"))?;
        elements = elements.checked_mul(dim).ok_or("its shape overflows")?;
    }
    let data = elements.checked_mul(width).ok_or("its shape overflows")?;
    Ok((prefix + len, data))
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::{Array1, Array2, Array3};

    #[test]
    fn streamed_npz_equals_ndarray_npy_byte_for_byte() {
        let dir = tempfile::tempdir().unwrap();
        let a = Array2::from_shape_fn((1000, 11), |(i, j)| (i * 11 + j) as f32 * 0.5);
        let b = Array1::from_iter((0..1001).map(|i| i as i64 * 3));
        let c = Array3::from_shape_fn((3, 4, 2), |(i, j, k)| (i + j + k) as i32);
        let whole = dir.path().join("whole.npz");
        let mut w = ndarray_npy::NpzWriter::new(File::create(&whole).unwrap());
        w.add_array("a", &a).unwrap();
        w.add_array("b", &b).unwrap();
        w.add_array("c", &c).unwrap();
        w.finish().unwrap();

        let mut s = NpzStream::new(dir.path());
        let (ia, ib, ic) = (
            s.array::<f32>("a", &[11]).unwrap(),
            s.array::<i64>("b", &[]).unwrap(),
            s.array::<i32>("c", &[4, 2]).unwrap(),
        );
        for row in a.rows() {
            s.push(ia, row.as_slice().unwrap()).unwrap();
        }
        s.push(ib, b.as_slice().unwrap()).unwrap();
        s.push(ic, c.as_slice().unwrap()).unwrap();
        assert!(s.push(ia, &[1.0f32; 3]).is_err(), "not a whole row");
        assert!(s.push(ib, &[1i32]).is_err(), "wrong type");
        assert_eq!(s.rows(ia), 1000);
        let streamed = dir.path().join("streamed.npz");
        s.finish(File::create(&streamed).unwrap()).unwrap();
        assert_eq!(
            std::fs::read(&whole).unwrap(),
            std::fs::read(&streamed).unwrap()
        );
        let left: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
        assert_eq!(left.len(), 2, "temporary files removed");

        let mut npz = Npz::open(&streamed).unwrap();
        let back: Array3<i32> = npz.array("c").unwrap();
        assert_eq!(back, c);
        let e = npz
            .array::<ndarray::OwnedRepr<f32>, ndarray::Ix1>("zz")
            .unwrap_err();
        assert!(e.to_string().contains("streamed.npz: array zz"), "{e}");
    }
}
