//! Text rows at speed: lines read into one reused buffer, fields split without allocating,
//! numbers parsed by `fast-float2` and written by `zmij` (shortest text that reads back to the
//! same bits, so a file written and read again holds the same numbers).

use std::io::{self, BufRead};

/// Longest piece of offending text an error message quotes, in characters.
pub const QUOTE_LIMIT: usize = 80;

/// The lines of a text file: `\n` or `\r\n` ends a line, a UTF-8 byte-order mark before the
/// first line is skipped, and [`Lines::number`] counts from 1.
pub struct Lines<R> {
    reader: R,
    buf: Vec<u8>,
    number: u64,
}

impl<R: BufRead> Lines<R> {
    pub fn new(reader: R) -> Self {
        Self {
            reader,
            buf: Vec::with_capacity(256),
            number: 0,
        }
    }

    /// The next line's number (1-based) and text without its ending, or `None` at the end.
    pub fn next_line(&mut self) -> io::Result<Option<(u64, &[u8])>> {
        self.buf.clear();
        if self.reader.read_until(b'\n', &mut self.buf)? == 0 {
            return Ok(None);
        }
        self.number += 1;
        let mut line = self.buf.as_slice();
        if self.number == 1 {
            line = line.strip_prefix(b"\xef\xbb\xbf").unwrap_or(line);
        }
        let line = line.strip_suffix(b"\n").unwrap_or(line);
        Ok(Some((
            self.number,
            line.strip_suffix(b"\r").unwrap_or(line),
        )))
    }
}

/// The fields of one row, split at `delimiter`, each trimmed of spaces and tabs and of one pair
/// of surrounding double quotes (as spreadsheet tools write header names).
pub fn fields(line: &[u8], delimiter: u8) -> Fields<'_> {
    Fields {
        rest: Some(line),
        delimiter,
    }
}

/// See [`fields`].
pub struct Fields<'a> {
    rest: Option<&'a [u8]>,
    delimiter: u8,
}

impl<'a> Iterator for Fields<'a> {
    type Item = &'a [u8];

    fn next(&mut self) -> Option<&'a [u8]> {
        let rest = self.rest?;
        let (field, rest) = match memchr::memchr(self.delimiter, rest) {
            Some(at) => (&rest[..at], Some(&rest[at + 1..])),
            None => (rest, None),
        };
        self.rest = rest;
        Some(trim(field))
    }
}

fn trim(field: &[u8]) -> &[u8] {
    let field = field.trim_ascii();
    match field {
        [b'"', inner @ .., b'"'] => inner.trim_ascii(),
        other => other,
    }
}

/// `text` as a number, if it is one (`nan` and `inf` are numbers here; check finiteness).
pub fn parse_f32(text: &[u8]) -> Option<f32> {
    fast_float2::parse(text).ok()
}

/// `text` as a number, if it is one (`nan` and `inf` are numbers here; check finiteness).
pub fn parse_f64(text: &[u8]) -> Option<f64> {
    fast_float2::parse(text).ok()
}

/// `text` in double quotes for an error message, cut to [`QUOTE_LIMIT`] characters.
pub fn quoted(text: &[u8]) -> String {
    let text = String::from_utf8_lossy(text);
    match text.char_indices().nth(QUOTE_LIMIT) {
        Some((cut, _)) => format!("{:?}… ({} bytes)", &text[..cut], text.len()),
        None => format!("{text:?}"),
    }
}

/// Appends the shortest decimal text that reads back as `x` ("1", "0.25", "1e-7").
pub fn push_f32(out: &mut Vec<u8>, x: f32) {
    push_shortest(out, zmij::Buffer::new().format(x));
}

/// Appends the shortest decimal text that reads back as `x`.
pub fn push_f64(out: &mut Vec<u8>, x: f64) {
    push_shortest(out, zmij::Buffer::new().format(x));
}

fn push_shortest(out: &mut Vec<u8>, text: &str) {
    out.extend_from_slice(text.strip_suffix(".0").unwrap_or(text).as_bytes());
}

/// Appends `n` in decimal.
pub fn push_u64(out: &mut Vec<u8>, n: u64) {
    out.extend_from_slice(itoa::Buffer::new().format(n).as_bytes());
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_read_back_to_the_same_bits() {
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut out = Vec::new();
        for _ in 0..100_000 {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            let x = f32::from_bits(state as u32);
            let y = f64::from_bits(state);
            if x.is_finite() {
                out.clear();
                push_f32(&mut out, x);
                assert!(!out.ends_with(b".0"));
                assert_eq!(parse_f32(&out).map(f32::to_bits), Some(x.to_bits()));
            }
            if y.is_finite() {
                out.clear();
                push_f64(&mut out, y);
                assert_eq!(parse_f64(&out).map(f64::to_bits), Some(y.to_bits()));
            }
        }
    }

    #[test]
    fn fields_are_trimmed_and_unquoted_and_lines_lose_their_endings() {
        let got: Vec<&[u8]> = fields(b" 1, \"x\" ,,2 ", b',').collect();
        assert_eq!(got, [&b"1"[..], b"x", b"", b"2"]);
        let mut lines = Lines::new(&b"\xef\xbb\xbfa,b\r\n1,2\n3,4"[..]);
        assert_eq!(lines.next_line().unwrap(), Some((1, &b"a,b"[..])));
        assert_eq!(lines.next_line().unwrap(), Some((2, &b"1,2"[..])));
        assert_eq!(lines.next_line().unwrap(), Some((3, &b"3,4"[..])));
        assert_eq!(lines.next_line().unwrap(), None);
    }

    #[test]
    fn quotes_are_cut() {
        let long = vec![b'x'; 1000];
        let q = quoted(&long);
        assert!(q.len() < 120 && q.contains("1000 bytes"), "{q}");
        assert_eq!(quoted(b"nan"), "\"nan\"");
    }
}
