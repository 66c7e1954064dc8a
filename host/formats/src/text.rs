//! Text rows at speed: a file read whole, lines and fields split without allocating,
//! numbers parsed by `fast-float2` and written by `zmij` (shortest text that reads back to the
//! same bits, so a file written and read again holds the same numbers).

/// Longest piece of offending text an error message quotes, in characters.
pub const QUOTE_LIMIT: usize = 80;

/// The lines of a text held in memory, numbered from 1: `\n` or `\r\n` ends a line, and a
/// UTF-8 byte-order mark before the first line is skipped.
pub fn lines_of(text: &[u8]) -> impl Iterator<Item = (u64, &[u8])> {
    lines_from(text, 1)
}

/// The lines of a piece of text whose first line is number `first`.
fn lines_from(text: &[u8], first: u64) -> impl Iterator<Item = (u64, &[u8])> {
    let mut rest = text;
    let mut number = first - 1;
    std::iter::from_fn(move || {
        if rest.is_empty() {
            return None;
        }
        let (line, tail) = match memchr::memchr(b'\n', rest) {
            Some(at) => rest.split_at(at + 1),
            None => (rest, &rest[rest.len()..]),
        };
        rest = tail;
        number += 1;
        let line = match number {
            1 => line.strip_prefix(b"\xef\xbb\xbf").unwrap_or(line),
            _ => line,
        };
        let line = line.strip_suffix(b"\n").unwrap_or(line);
        Some((number, line.strip_suffix(b"\r").unwrap_or(line)))
    })
}

/// Texts smaller than this are read on one thread.
const PARALLEL_BYTES: usize = 1 << 20;

/// The cores a reader or writer spreads its pieces over (at most 8).
fn cores() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get().min(8))
}

/// Reads a regular file's rows a chunk at a time into a buffer that is reused, so the text is
/// never held whole: `header` reads the first line (a byte-order mark before it skipped), and
/// `read` appends the rows of the lines after it to a vector, given what `header` read, as in
/// [`read_into`], a chunk of whole lines at a time. The rows come back in file order; the
/// first error in file order is the one returned. What comes back does not depend on the
/// number of cores.
pub fn read_rows<H, T, F>(
    file: &std::path::Path,
    header: impl FnOnce(&[u8]) -> Result<H, crate::FileError>,
    read: F,
) -> Result<Vec<T>, crate::FileError>
where
    H: Sync,
    T: Send,
    F: Fn(&H, &mut dyn Iterator<Item = (u64, &[u8])>, &mut Vec<T>) -> Result<(), crate::FileError>
        + Sync,
{
    let mut f = crate::open_regular(file)?;
    let chunk = PARALLEL_BYTES * cores();
    let mut text = Vec::with_capacity(chunk);
    let mut ended = fill(&mut f, &mut text, chunk).map_err(|e| crate::FileError::io(file, e))?;
    // The header: the first line, read further while it has no end. A line longer than the
    // buffer doubles it, here and below, so a file of one long line is still read in O(n).
    let mut first_end = memchr::memchr(b'\n', &text);
    while first_end.is_none() && !ended {
        let more = 2 * text.len().max(chunk);
        ended = fill(&mut f, &mut text, more).map_err(|e| crate::FileError::io(file, e))?;
        first_end = memchr::memchr(b'\n', &text);
    }
    let header = header(lines_of(&text).next().map_or(&[][..], |(_, l)| l))?;
    let read = |lines: &mut dyn Iterator<Item = (u64, &[u8])>, rows: &mut Vec<T>| {
        read(&header, lines, rows)
    };
    let mut start = first_end.map_or(text.len(), |at| at + 1);
    let mut line = 2;
    let (mut rows, mut spare) = (Vec::new(), Vec::new());
    loop {
        // The whole lines held; all of what is left once the file has ended.
        let whole = match ended {
            true => text.len(),
            false => memchr::memrchr(b'\n', &text[start..]).map_or(start, |at| start + at + 1),
        };
        if whole > start {
            line += read_into(&text[start..whole], line, &read, &mut rows, &mut spare)?;
        }
        if ended {
            return Ok(rows);
        }
        text.drain(..whole);
        start = 0;
        let more = match whole {
            0 => 2 * text.len(),
            _ => text.len() + PARALLEL_BYTES,
        }
        .max(chunk);
        ended = fill(&mut f, &mut text, more).map_err(|e| crate::FileError::io(file, e))?;
    }
}

/// Reads from `f` until `text` holds `len` bytes or the file ends; whether it ended.
fn fill(f: &mut std::fs::File, text: &mut Vec<u8>, len: usize) -> std::io::Result<bool> {
    let want = len.saturating_sub(text.len()) as u64;
    let got = std::io::Read::read_to_end(&mut std::io::Read::take(&mut *f, want), text)?;
    Ok((got as u64) < want)
}

/// The lines of `body` (whose first line is number `first`), cut at line boundaries into one
/// piece per core and read on the cores at once: `read` appends a piece's rows to a vector, or
/// gives the piece's first error. The first piece's rows go straight onto `rows`, the others'
/// into the `spare` vectors (kept from chunk to chunk: a vector made for each would be mapped,
/// zeroed by the kernel and unmapped again every chunk), appended after them in file order.
/// The first error in file order is the one returned. Gives the number of line ends in `body`.
fn read_into<T, E, F>(
    body: &[u8],
    first: u64,
    read: &F,
    rows: &mut Vec<T>,
    spare: &mut Vec<Vec<T>>,
) -> Result<u64, E>
where
    T: Send,
    E: Send,
    F: Fn(&mut dyn Iterator<Item = (u64, &[u8])>, &mut Vec<T>) -> Result<(), E> + Sync,
{
    let count = match body.len() < PARALLEL_BYTES {
        true => 1,
        false => cores(),
    };
    // Each piece: its bytes, the number of its first line, its line count.
    let mut cuts = Vec::with_capacity(count);
    let (mut from, mut line) = (0, first);
    for k in 1..=count {
        let to = match k == count {
            true => body.len(),
            false => {
                let guess = (body.len() * k / count).max(from);
                memchr::memchr(b'\n', &body[guess..]).map_or(body.len(), |at| guess + at + 1)
            }
        };
        let lines = memchr::memchr_iter(b'\n', &body[from..to]).count();
        cuts.push((&body[from..to], line, lines + 1));
        line += lines as u64;
        from = to;
    }
    spare.resize_with(count - 1, Vec::new);
    let into = std::iter::once(&mut *rows).chain(spare.iter_mut());
    let work: Vec<_> = cuts.into_iter().zip(into).collect();
    let read = |((piece, first, lines), into): ((&[u8], u64, usize), &mut Vec<T>)| {
        into.reserve(lines);
        read(&mut lines_from(piece, first), into)
    };
    for result in on_the_cores(work, &read) {
        result?;
    }
    for piece in spare.iter_mut() {
        rows.append(piece);
    }
    Ok(line - first)
}

/// `work` done on each of `items` at once, the first on this thread and each other on a thread
/// of its own; the results in the items' order.
fn on_the_cores<I: Send, R: Send>(items: Vec<I>, work: &(impl Fn(I) -> R + Sync)) -> Vec<R> {
    let mut items = items.into_iter();
    let Some(mine) = items.next() else {
        return Vec::new();
    };
    std::thread::scope(|scope| {
        let handles: Vec<_> = items.map(|item| scope.spawn(move || work(item))).collect();
        std::iter::once(work(mine))
            .chain(
                handles
                    .into_iter()
                    .map(|h| h.join().unwrap_or_else(|e| std::panic::resume_unwind(e))),
            )
            .collect()
    })
}

/// Rows formatted at once by [`Formatter::write`], split between the cores: enough to keep
/// every core busy, few enough to keep the formatted text small.
pub const BLOCK: usize = 1 << 16;

/// Formats rows on every core, a block at a time, into text buffers kept from block to block
/// (and call to call), and writes the text in order.
#[derive(Default)]
pub struct Formatter {
    texts: Vec<Text>,
}

impl Formatter {
    /// Formats `items` with `format` (a piece at a time, into a buffer) and writes them. The
    /// bytes do not depend on the number of cores as long as `format` of a piece equals
    /// `format` of its parts one after the other.
    pub fn write<T, F>(
        &mut self,
        out: &mut dyn std::io::Write,
        items: &[T],
        format: F,
    ) -> std::io::Result<()>
    where
        T: Sync,
        F: Fn(&[T], &mut Text) + Sync,
    {
        let cores = cores();
        self.texts.resize_with(cores, Text::default);
        let format = &format;
        for block in items.chunks(BLOCK) {
            let pieces = block.chunks(block.len().div_ceil(cores));
            // Each buffer is moved to the thread that fills it: buffers side by side in
            // `texts` share a cache line, which two cores writing their lengths would fight over.
            let texts: Vec<_> = pieces
                .zip(self.texts.iter_mut().map(std::mem::take))
                .collect();
            let filled = on_the_cores(texts, &|(piece, mut text): (&[T], Text)| {
                text.clear();
                format(piece, &mut text);
                text
            });
            for (slot, text) in self.texts.iter_mut().zip(filled) {
                out.write_all(text.as_bytes())?;
                *slot = text;
            }
        }
        Ok(())
    }
}

/// A whole regular file in memory (see [`crate::open_regular`]).
pub fn read_regular(file: &std::path::Path) -> Result<Vec<u8>, crate::FileError> {
    let mut f = crate::open_regular(file)?;
    let mut text = Vec::new();
    std::io::Read::read_to_end(&mut f, &mut text).map_err(|e| crate::FileError::io(file, e))?;
    Ok(text)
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
        // Fields are short: a plain scan beats a vectorised search's set-up.
        let (field, rest) = match rest.iter().position(|&c| c == self.delimiter) {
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
/// Correctly rounded, as `str::parse` rounds.
pub fn parse_f32(text: &[u8]) -> Option<f32> {
    match exact_decimal(text) {
        // Rounding to f64 first gives the f32 that direct rounding gives, except when the f64
        // lands exactly halfway between two f32s: the decimal may lie on either side of it.
        Some(d) if d.to_bits() & F32_TAIL_MASK != F32_HALFWAY => Some(d as f32),
        _ => fast_float2::parse(text).ok(),
    }
}

/// `text` as a number, if it is one (`nan` and `inf` are numbers here; check finiteness).
/// Correctly rounded, as `str::parse` rounds.
pub fn parse_f64(text: &[u8]) -> Option<f64> {
    exact_decimal(text).or_else(|| fast_float2::parse(text).ok())
}

/// The 29 mantissa bits an f64 has beyond an f32's, and their pattern exactly halfway
/// between two f32s.
const F32_TAIL_MASK: u64 = (1 << 29) - 1;
const F32_HALFWAY: u64 = 1 << 28;

const POWERS_OF_TEN: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
    1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
];

/// Clinger's fast path: a plain decimal (`-12.345`, `1e-7`) whose digits fit 2⁵³ and whose
/// power of ten is at most 22 is one correctly rounded f64 product or quotient of two exact
/// numbers. Anything else is left to `fast-float2` (`None`).
fn exact_decimal(text: &[u8]) -> Option<f64> {
    match decimal_prefix(text) {
        Some((value, used)) if used == text.len() => Some(value),
        _ => None,
    }
}

/// The plain decimal at the start of `text` by Clinger's fast path, and the bytes it takes: the
/// scan stops at the first byte that is not part of the number. `None` when there is no digit
/// or the number is beyond the fast path.
#[inline(always)]
fn decimal_prefix(text: &[u8]) -> Option<(f64, usize)> {
    let (negative, mut i) = match text.first() {
        Some(b'-') => (true, 1),
        Some(b'+') => (false, 1),
        _ => (false, 0),
    };
    // 19 digits always fit a u64; longer numbers take the exact path.
    let mut mantissa = 0u64;
    let whole = digits_at(text, &mut i, &mut mantissa);
    let mut fraction = 0;
    if text.get(i) == Some(&b'.') {
        i += 1;
        fraction = digits_at(text, &mut i, &mut mantissa);
    }
    let digits = whole.saturating_add(fraction);
    if digits == 0 || digits > 19 {
        return None;
    }
    let mut exponent = -(fraction as i32);
    if let Some(b'e' | b'E') = text.get(i) {
        let mut j = i + 1;
        let sign = match text.get(j) {
            Some(b'-') => (j += 1, -1).1,
            Some(b'+') => (j += 1, 1).1,
            _ => 1,
        };
        let start = j;
        let mut e = 0i32;
        while let Some(d) = text
            .get(j)
            .map(|c| c.wrapping_sub(b'0'))
            .filter(|d| *d < 10)
        {
            e = e * 10 + i32::from(d);
            j += 1;
            if j - start > 3 {
                return None;
            }
        }
        if j == start {
            return None;
        }
        exponent += sign * e;
        i = j;
    }
    if mantissa > 1 << 53 {
        return None;
    }
    let power = *POWERS_OF_TEN.get(exponent.unsigned_abs() as usize)?;
    let value = if exponent >= 0 {
        mantissa as f64 * power
    } else {
        mantissa as f64 / power
    };
    Some((if negative { -value } else { value }, i))
}

/// Steps `i` past the digits of `text` from `i` on, folding them into `mantissa` (wrapping: the
/// caller counts the digits); gives their count.
#[inline(always)]
fn digits_at(text: &[u8], i: &mut usize, mantissa: &mut u64) -> u32 {
    let start = *i;
    // Eight at a time while they come in a row (a fraction's, mostly).
    while let Some(eight) = text.get(*i..*i + 8).and_then(eight_digits) {
        *mantissa = mantissa.wrapping_mul(100_000_000).wrapping_add(eight);
        *i += 8;
    }
    while let Some(d) = text
        .get(*i)
        .map(|c| c.wrapping_sub(b'0'))
        .filter(|d| *d < 10)
    {
        *mantissa = mantissa.wrapping_mul(10).wrapping_add(u64::from(d));
        *i += 1;
    }
    (*i - start).min(u32::MAX as usize) as u32
}

/// Eight ASCII digits as their number, or `None` if any byte is not a digit: one word's
/// arithmetic (the technique of `fast_float`).
fn eight_digits(bytes: &[u8]) -> Option<u64> {
    let word = u64::from_le_bytes(bytes.try_into().ok()?);
    let low = word.wrapping_sub(0x3030_3030_3030_3030);
    if (word.wrapping_add(0x4646_4646_4646_4646) | low) & 0x8080_8080_8080_8080 != 0 {
        return None;
    }
    let pairs = low.wrapping_mul(10).wrapping_add(low >> 8);
    let mask = 0x0000_00ff_0000_00ff;
    let high = (pairs & mask).wrapping_mul(100 + (1_000_000 << 32));
    let low = ((pairs >> 16) & mask).wrapping_mul(1 + (10_000 << 32));
    Some(high.wrapping_add(low) >> 32)
}

/// The cells of a row, read field by field from the left. Numbers in plain decimal are parsed as the scan
/// passes them; any other field (quoted, padded, `nan`, long) is split out, trimmed and parsed
/// on its own, so the two ways agree.
pub struct Cells<'a> {
    line: &'a [u8],
    pos: Option<usize>,
    delimiter: u8,
}

impl<'a> Cells<'a> {
    pub fn new(line: &'a [u8], delimiter: u8) -> Self {
        Self {
            line,
            pos: Some(0),
            delimiter,
        }
    }

    /// The next field, trimmed as [`fields`] trims it; `None` past the last.
    pub fn field(&mut self) -> Option<&'a [u8]> {
        let start = self.pos?;
        let rest = self.line.get(start..)?;
        let (field, next) = match rest.iter().position(|&c| c == self.delimiter) {
            Some(at) => (&rest[..at], Some(start + at + 1)),
            None => (rest, None),
        };
        self.pos = next;
        Some(trim(field))
    }

    /// Steps past a plain decimal that ends at a delimiter or the line's end.
    #[inline(always)]
    fn decimal(&mut self) -> Option<f64> {
        let start = self.pos?;
        let (value, used) = decimal_prefix(self.line.get(start..)?)?;
        let end = start + used;
        match self.line.get(end) {
            None => self.pos = None,
            Some(&c) if c == self.delimiter => self.pos = Some(end + 1),
            Some(_) => return None,
        }
        Some(value)
    }

    /// The next field as an f32 (correctly rounded), or its text when it is not a number;
    /// `None` past the last field.
    #[inline(always)]
    pub fn f32(&mut self) -> Option<Result<f32, &'a [u8]>> {
        let before = self.pos;
        match self.decimal() {
            Some(d) if d.to_bits() & F32_TAIL_MASK != F32_HALFWAY => return Some(Ok(d as f32)),
            _ => self.pos = before,
        }
        let cell = self.field()?;
        Some(parse_f32(cell).ok_or(cell))
    }

    /// The next field as an f64, or its text when it is not a number; `None` past the last.
    #[inline(always)]
    pub fn f64(&mut self) -> Option<Result<f64, &'a [u8]>> {
        let before = self.pos;
        if let Some(d) = self.decimal() {
            return Some(Ok(d));
        }
        self.pos = before;
        let cell = self.field()?;
        Some(parse_f64(cell).ok_or(cell))
    }

    /// The fields not read yet.
    pub fn remaining(mut self) -> usize {
        std::iter::from_fn(|| self.field()).count()
    }
}

/// `text` in double quotes for an error message, cut to [`QUOTE_LIMIT`] characters.
pub fn quoted(text: &[u8]) -> String {
    let text = String::from_utf8_lossy(text);
    match text.char_indices().nth(QUOTE_LIMIT) {
        Some((cut, _)) => format!("{:?}… ({} bytes)", &text[..cut], text.len()),
        None => format!("{text:?}"),
    }
}

/// The most bytes one number's text takes ("-1.2345678e-38", "18446744073709551615").
const NUMBER: usize = 24;

/// The longest line a writer builds: sixteen numbers, their commas and a class name.
const LINE: usize = 16 * (NUMBER + 1) + 32;

/// Text being formatted, a [`Line`] at a time, in place in a buffer kept from block to block (so
/// it is zeroed once): appending each field to a `Vec` costs a capacity check and a length
/// update a field, a number's text of its own length a call to `memcpy`, and a line built
/// elsewhere a copy that waits on its own stores.
#[derive(Default)]
pub struct Text {
    bytes: Vec<u8>,
    len: usize,
}

impl Text {
    /// The next line, written at the end of the text (it is kept when the line is dropped).
    #[inline(always)]
    pub fn line(&mut self) -> Line<'_> {
        if self.bytes.len() < self.len + LINE {
            let room = (self.len + LINE).max(2 * self.bytes.len());
            self.bytes.resize(room, 0);
        }
        let Text { bytes, len } = self;
        let window = &mut bytes[*len..*len + LINE];
        Line {
            bytes: window
                .try_into()
                .unwrap_or_else(|_| unreachable!("LINE bytes")),
            len: 0,
            text_len: len,
        }
    }

    /// The text so far.
    pub fn as_bytes(&self) -> &[u8] {
        &self.bytes[..self.len]
    }

    /// Empties the text, keeping its buffer.
    pub fn clear(&mut self) {
        self.len = 0;
    }
}

/// One line being written into a [`Text`] by fixed-size copies at a cursor, in a window of
/// [`LINE`] bytes of its own: the window and the cursor stay in registers, where writing through
/// the text's own buffer and length reloads both at every field. The line joins the text when
/// it is dropped.
pub struct Line<'a> {
    bytes: &'a mut [u8; LINE],
    len: usize,
    text_len: &'a mut usize,
}

impl Drop for Line<'_> {
    fn drop(&mut self) {
        *self.text_len += self.len;
    }
}

impl Line<'_> {
    /// Appends one byte (a comma, a newline).
    #[inline(always)]
    pub fn push(&mut self, b: u8) {
        self.bytes[self.len] = b;
        self.len += 1;
    }

    /// Appends a short text (a class name, a number's digits: at most [`NUMBER`] bytes).
    #[inline(always)]
    pub fn push_short(&mut self, t: &[u8]) {
        self.len += copy_short(&mut self.bytes[self.len..self.len + NUMBER], t);
    }

    /// Appends the first `len` bytes of a number's text: the whole array is copied, a copy of
    /// fixed size, and the rest is written over by what follows.
    #[inline(always)]
    fn push_number(&mut self, text: &[u8; NUMBER], len: usize) {
        self.bytes[self.len..self.len + NUMBER].copy_from_slice(text);
        self.len += len;
    }

    /// Appends the shortest decimal text that reads back as `x` ("1", "0.25", "1e-7").
    #[inline(always)]
    pub fn push_f32(&mut self, x: f32) {
        let (mut whole, mut float) = (itoa::Buffer::new(), zmij::Buffer::new());
        self.push_short(f32_text(&mut whole, &mut float, x));
    }

    /// Appends the shortest decimal text that reads back as `x`.
    pub fn push_f64(&mut self, x: f64) {
        if x.abs() < 1e15 && x == (x as i64) as f64 && x.to_bits() != (-0.0f64).to_bits() {
            self.push_short(itoa::Buffer::new().format(x as i64).as_bytes());
        } else {
            let mut b = zmij::Buffer::new();
            let t = b.format(x);
            self.push_short(t.strip_suffix(".0").unwrap_or(t).as_bytes());
        }
    }

    /// Appends `n` in decimal.
    #[inline(always)]
    pub fn push_u64(&mut self, n: u64) {
        self.push_short(itoa::Buffer::new().format(n).as_bytes());
    }

    /// The line so far.
    pub fn as_bytes(&self) -> &[u8] {
        &self.bytes[..self.len]
    }
}

/// The shortest decimal text that reads back as `x`, formatted in one of the two buffers.
#[inline(always)]
fn f32_text<'a>(whole: &'a mut itoa::Buffer, float: &'a mut zmij::Buffer, x: f32) -> &'a [u8] {
    // Whole numbers (a quaternion's 0 and 1, most often) need no float formatting.
    if x.abs() < 1e7 && x == (x as i32) as f32 && x.to_bits() != (-0.0f32).to_bits() {
        whole.format(x as i32).as_bytes()
    } else {
        let t = float.format(x);
        t.strip_suffix(".0").unwrap_or(t).as_bytes()
    }
}

/// Copies `t` (at most [`NUMBER`] bytes: a number's text) to the front of `to` (at least
/// that long) and gives its length, as two overlapping fixed-size copies, which the compiler
/// keeps in registers (a copy of `t.len()` bytes is a call to `memcpy`).
#[inline(always)]
fn copy_short(to: &mut [u8], t: &[u8]) -> usize {
    let n = t.len().min(NUMBER);
    match n {
        16.. => {
            to[..16].copy_from_slice(&t[..16]);
            to[n - 16..n].copy_from_slice(&t[n - 16..n]);
        }
        8..16 => {
            to[..8].copy_from_slice(&t[..8]);
            to[n - 8..n].copy_from_slice(&t[n - 8..n]);
        }
        4..8 => {
            to[..4].copy_from_slice(&t[..4]);
            to[n - 4..n].copy_from_slice(&t[n - 4..n]);
        }
        2..4 => {
            to[..2].copy_from_slice(&t[..2]);
            to[n - 2..n].copy_from_slice(&t[n - 2..n]);
        }
        1 => to[0] = t[0],
        _ => {}
    }
    n
}

/// Formats numbers column by column, reusing a column's text while its value repeats (a path's
/// height, the tool's orientation along a straight): the same bytes as [`Line::push_f32`].
pub struct Columns<const N: usize> {
    last: [(u32, [u8; NUMBER], usize); N],
}

impl<const N: usize> Default for Columns<N> {
    fn default() -> Self {
        // No f32 has these bits as a column's first value: NaNs are not written this way.
        Self {
            last: [(u32::MAX, [0; NUMBER], 0); N],
        }
    }
}

impl<const N: usize> Columns<N> {
    /// Appends `x` as column `k` would: [`Line::push_f32`]'s text.
    #[inline(always)]
    pub fn push_f32(&mut self, k: usize, out: &mut Line, x: f32) {
        let Some((bits, text, len)) = self.last.get_mut(k) else {
            return out.push_f32(x);
        };
        if *bits == x.to_bits() {
            return out.push_number(text, *len);
        }
        // Both copies from the formatter's buffer: copying the column's text just written
        // would wait on those stores.
        let (mut whole, mut float) = (itoa::Buffer::new(), zmij::Buffer::new());
        let t = f32_text(&mut whole, &mut float, x);
        out.push_short(t);
        *len = copy_short(text, t);
        *bits = x.to_bits();
    }
}

/// Writes tick counts as seconds at one rate, as [`Line::push_f64`] would write
/// `tick / rate_hz`. When the rate divides a power of ten (1 kHz, 500 Hz, 10 kHz ...), the
/// quotient is a short exact decimal, which is also the shortest text of the nearest f64: it
/// is written from integers.
#[derive(Clone, Copy)]
pub struct Seconds {
    rate_hz: u32,
    /// The decimal places and how many units of the last one a tick is, where the rate
    /// divides a power of ten.
    exact: Option<(usize, u64)>,
}

impl Seconds {
    pub fn at(rate_hz: u32) -> Self {
        // Up to five places: shortest text turns to exponents below 1e-5 ("1e-6").
        let exact = (0..=5u32).find_map(|k| {
            let unit = 10u64.pow(k);
            (rate_hz > 0 && unit % u64::from(rate_hz) == 0)
                .then(|| (k as usize, unit / u64::from(rate_hz)))
        });
        Self { rate_hz, exact }
    }

    /// Appends `tick`'s time in seconds.
    #[inline(always)]
    pub fn push(&self, line: &mut Line, tick: u64) {
        let scaled = self.exact.and_then(|(places, per_tick)| {
            let n = tick.checked_mul(per_tick)?;
            // Exact decimals of up to 15 digits are their nearest f64's shortest text.
            (n < 1_000_000_000_000_000).then_some((places, n))
        });
        let Some((places, n)) = scaled else {
            return line.push_f64(tick as f64 / f64::from(self.rate_hz));
        };
        // The digits of n with a point before the last `places`, zeros put in front as
        // needed; then no trailing zero, nor a point with nothing after it.
        let mut b = itoa::Buffer::new();
        let digits = b.format(n).as_bytes();
        let whole = digits.len().saturating_sub(places);
        if whole == 0 {
            line.push(b'0');
        } else {
            line.push_short(&digits[..whole]);
        }
        let fraction = &digits[whole..];
        let Some(last) = fraction.iter().rposition(|&d| d != b'0') else {
            return;
        };
        line.push(b'.');
        for _ in fraction.len()..places {
            line.push(b'0');
        }
        line.push_short(&fraction[..=last]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_file_read_in_chunks_gives_the_lines_of_the_whole_text() {
        // Invariant: `read_rows` hands over every line after the header, numbered, exactly as
        // `lines_of` splits the whole text: for lines that cross chunk boundaries, a header and
        // a line longer than a chunk, `\r\n` endings, blank lines, a byte-order mark and a
        // last line without an end.
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = |n: u64| {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state % n
        };
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("rows.csv");
        for case in 0..4 {
            let mut text = match case % 2 {
                0 => b"\xef\xbb\xbfhead\r\n".to_vec(),
                _ => [vec![b'h'; 3 << 20], b"\n".to_vec()].concat(),
            };
            while text.len() < 7 << 20 {
                let len = match next(200) {
                    0 => 3 << 20,
                    1 => 0,
                    _ => next(120) as usize,
                };
                text.extend((0..len).map(|i| b'a' + (i % 26) as u8));
                text.extend_from_slice(if next(3) == 0 { b"\r\n" } else { b"\n" });
            }
            if case >= 2 {
                text.extend_from_slice(b"last,without,an,end");
            }
            std::fs::write(&file, &text).unwrap();
            let mut header = Vec::new();
            let rows = read_rows(
                &file,
                |h| {
                    header = h.to_vec();
                    Ok(())
                },
                |(), lines, rows| {
                    rows.extend(lines.map(|(n, l)| (n, l.to_vec())));
                    Ok(())
                },
            )
            .unwrap();
            let whole: Vec<(u64, Vec<u8>)> =
                lines_of(&text).map(|(n, l)| (n, l.to_vec())).collect();
            assert_eq!(header, whole[0].1, "case {case}");
            assert_eq!(rows, whole[1..], "case {case}");
        }
    }

    #[test]
    fn numbers_read_back_to_the_same_bits() {
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut out = Text::default();
        for _ in 0..100_000 {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            let x = f32::from_bits(state as u32);
            let y = f64::from_bits(state);
            if x.is_finite() {
                let mut line = out.line();
                line.push_f32(x);
                assert!(!line.as_bytes().ends_with(b".0"));
                let back = parse_f32(line.as_bytes()).map(f32::to_bits);
                assert_eq!(back, Some(x.to_bits()));
            }
            if y.is_finite() {
                out.clear();
                let mut line = out.line();
                line.push_f64(y);
                let back = parse_f64(line.as_bytes()).map(f64::to_bits);
                assert_eq!(back, Some(y.to_bits()));
            }
            out.clear();
        }
    }

    #[test]
    fn parsing_rounds_as_the_standard_library_does() {
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        let mut texts: Vec<String> = [
            "0",
            "-0",
            "1",
            "0.5",
            "1e-7",
            "1E+21",
            "-12.345",
            ".5",
            "5.",
            "+3",
            "1e-45",
            "3.4028235e38",
            "123456789012345678901",
            "0.1000000000000000055511151231257827",
        ]
        .map(String::from)
        .to_vec();
        for _ in 0..200_000 {
            let r = next();
            texts.push(match r % 4 {
                0 => format!("{}.{:09}", r % 100, (r >> 20) % 1_000_000_000),
                1 => format!("{}e{}", (r >> 8) % 100_000_000, (r % 60) as i64 - 30),
                2 => format!("-{}.{:05}", (r >> 9) % 1000, (r >> 30) % 100_000),
                _ => f32::from_bits((r >> 32) as u32).to_string(),
            });
        }
        for t in &texts {
            let (a, b) = (t.parse::<f32>().ok(), parse_f32(t.as_bytes()));
            assert_eq!(a.map(f32::to_bits), b.map(f32::to_bits), "f32 {t}");
            let (a, b) = (t.parse::<f64>().ok(), parse_f64(t.as_bytes()));
            assert_eq!(a.map(f64::to_bits), b.map(f64::to_bits), "f64 {t}");
        }
        for bad in ["", "-", ".", "e5", "1e", "1.2.3", "1,2", "x", "1e+"] {
            assert_eq!(parse_f64(bad.as_bytes()), None, "{bad:?}");
        }
    }

    #[test]
    fn columns_and_seconds_write_what_the_plain_writers_write() {
        let mut cols = Columns::<2>::default();
        let (mut a, mut b) = (Text::default(), Text::default());
        for i in 0..10_000u32 {
            let x = if i % 7 < 4 { 0.15 } else { i as f32 * 1.37e-3 };
            let y = f32::from_bits(i.wrapping_mul(2_654_435_761) & 0x7f7f_ffff);
            let mut line = a.line();
            cols.push_f32(0, &mut line, x);
            line.push(b',');
            cols.push_f32(1, &mut line, y);
            line.push(b'\n');
            drop(line);
            let mut line = b.line();
            line.push_f32(x);
            line.push(b',');
            line.push_f32(y);
            line.push(b'\n');
        }
        assert_eq!(a.as_bytes(), b.as_bytes());
        let ticks = [
            0u64,
            1,
            2,
            5,
            10,
            999,
            1000,
            1001,
            1005,
            1050,
            123_456_789,
            86_400_000,
        ];
        for rate in [
            1000u32,
            500,
            250,
            3,
            7,
            1,
            2,
            80_000,
            62_500,
            100_000,
            200_000,
            333,
            1_000_000_000,
        ] {
            let seconds = Seconds::at(rate);
            for tick in ticks.into_iter().chain([u64::MAX / 3, u64::MAX]) {
                let (mut fast, mut plain) = (Text::default(), Text::default());
                seconds.push(&mut fast.line(), tick);
                plain.line().push_f64(tick as f64 / f64::from(rate));
                let std = format!("{}", tick as f64 / f64::from(rate));
                assert_eq!(
                    String::from_utf8_lossy(fast.as_bytes()),
                    String::from_utf8_lossy(plain.as_bytes()),
                    "tick {tick} at {rate} Hz"
                );
                assert_eq!(
                    parse_f64(fast.as_bytes()),
                    std.parse().ok(),
                    "tick {tick} at {rate} Hz"
                );
            }
        }
    }

    #[test]
    fn a_row_reads_as_its_fields_parse() {
        let line = b"1.5, 2 ,\"3e2\",-0,nan,1e400,0.1000000000000000055511151231257827,x,,7";
        let mut row = Cells::new(line, b',');
        let mut by_field = fields(line, b',');
        while let Some(got) = row.f64() {
            let cell = by_field.next().unwrap();
            match got {
                Ok(v) => assert_eq!(Some(v.to_bits()), parse_f64(cell).map(f64::to_bits)),
                Err(text) => assert_eq!(text, cell),
            }
        }
        assert!(by_field.next().is_none());
        let mut row = Cells::new(b"0.25,abc,3", b',');
        assert_eq!(row.f32(), Some(Ok(0.25)));
        assert_eq!(row.f32(), Some(Err(&b"abc"[..])));
        assert_eq!(row.remaining(), 1);
    }

    #[test]
    fn fields_are_trimmed_and_unquoted_and_lines_lose_their_endings() {
        let got: Vec<&[u8]> = fields(b" 1, \"x\" ,,2 ", b',').collect();
        assert_eq!(got, [&b"1"[..], b"x", b"", b"2"]);
        let mut lines = lines_of(b"\xef\xbb\xbfa,b\r\n1,2\n3,4");
        assert_eq!(lines.next(), Some((1, &b"a,b"[..])));
        assert_eq!(lines.next(), Some((2, &b"1,2"[..])));
        assert_eq!(lines.next(), Some((3, &b"3,4"[..])));
        assert_eq!(lines.next(), None);
    }

    #[test]
    fn quotes_are_cut() {
        let long = vec![b'x'; 1000];
        let q = quoted(&long);
        assert!(q.len() < 120 && q.contains("1000 bytes"), "{q}");
        assert_eq!(quoted(b"nan"), "\"nan\"");
    }
}
