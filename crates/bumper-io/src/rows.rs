//! The rows of a CSV log: lines split at commas, with the `csv` crate's parser for the rare
//! line that holds a quote (quoted fields, commas or newlines inside them). Splitting a plain
//! line is one pass over its bytes; logs of numbers never need more.

use crate::log::{parse_field, parse_prefix};
use std::io::{self, BufRead, BufReader, Read};

/// Where a [`Rows`] reads its lines from.
enum Source {
    /// A byte stream, read through a buffer: every row is copied into [`Rows::buf`].
    Stream(BufReader<Box<dyn Read + Send>>),
    /// A whole log in memory: `data[..end]` the log, followed by [`PAD`] zero bytes, `pos` the
    /// start of the next line. A plain row is split and parsed where it lies, without a copy.
    Memory { data: Vec<u8>, end: usize, pos: usize },
}

impl Source {
    /// Appends the next line (with its '\n', if any) to `buf`; its length, 0 at the end.
    fn append_line(&mut self, buf: &mut Vec<u8>) -> io::Result<usize> {
        match self {
            Source::Stream(r) => r.read_until(b'\n', buf),
            Source::Memory { data, end, pos, .. } => {
                let rest = data.get(*pos..*end).unwrap_or(&[]);
                let len = memchr::memchr(b'\n', rest).map_or(rest.len(), |k| k + 1);
                buf.extend_from_slice(&rest[..len]);
                *pos += len;
                Ok(len)
            }
        }
    }
}

/// A CSV row reader over any byte stream or a log in memory; the current row's fields are
/// [`Rows::get`].
pub(crate) struct Rows {
    src: Source,
    /// The current row's bytes when they are not in place in [`Source::Memory`] (fields back to
    /// back for a quoted row).
    buf: Vec<u8>,
    /// The current row starts at `data[at]` of [`Source::Memory`] (instead of in `buf`).
    at: Option<usize>,
    /// End offset of each field in the row (the next field starts one byte later).
    ends: Vec<usize>,
    /// Scratch of the SSE4.1 parser ([`crate::simd::split_parse`]): one per column, 1 between
    /// rows.
    divisors: Vec<f64>,
    /// Physical line (1-based) where the current row starts.
    line: u64,
    /// Lines read so far.
    lines_read: u64,
    quoted: csv::ByteRecord,
    /// Length of the current row (a plain row is followed by a line end or [`PAD`] zero bytes).
    n: usize,
    /// `ends` holds the current row's fields.
    split: bool,
}

impl Drop for Rows {
    /// A log's memory goes back to the thread's spare buffers ([`crate::inflate::recycle`]).
    fn drop(&mut self) {
        if let Source::Memory { data, .. } = &mut self.src {
            crate::inflate::recycle(std::mem::take(data));
        }
    }
}

/// Zero bytes after a plain row in [`Rows::buf`] and after a log in memory: the loads of the
/// field parsers (up to 26 bytes from a field's start, [`parse_field`]; sixteen,
/// [`crate::simd::LOOKAHEAD`]) stay inside the buffer. A row in place in memory is followed by
/// its line end and the next rows instead: the parsers stop at the line end, which is not a
/// digit, exactly as at a zero byte.
const PAD: usize = 64;
const _: () = assert!(PAD >= crate::simd::LOOKAHEAD && PAD >= 26);

impl Rows {
    pub(crate) fn new(inner: Box<dyn Read + Send>) -> Rows {
        Rows::with_source(Source::Stream(BufReader::with_capacity(1 << 16, inner)))
    }

    /// Rows of a log held in memory, read in place.
    pub(crate) fn from_bytes(mut data: Vec<u8>) -> Rows {
        let end = data.len();
        data.extend_from_slice(&[0; PAD]);
        Rows::with_source(Source::Memory { data, end, pos: 0 })
    }

    fn with_source(src: Source) -> Rows {
        Rows {
            src,
            buf: Vec::with_capacity(4096),
            at: None,
            ends: Vec::with_capacity(256),
            divisors: Vec::new(),
            line: 0,
            lines_read: 0,
            quoted: csv::ByteRecord::new(),
            n: 0,
            split: false,
        }
    }

    /// The current row's bytes from its start, at least [`PAD`] bytes past its end.
    #[inline]
    fn bytes(&self) -> &[u8] {
        match (&self.src, self.at) {
            (Source::Memory { data, .. }, Some(at)) => data.get(at..).unwrap_or(&[]),
            _ => &self.buf,
        }
    }

    /// Reads the next non-blank row; `Ok(false)` at the end of the stream.
    pub(crate) fn next_row(&mut self) -> io::Result<bool> {
        loop {
            self.buf.clear();
            self.at = None;
            if let Source::Memory { data, end, pos } = &mut self.src {
                let rest = data.get(*pos..*end).unwrap_or(&[]);
                if rest.is_empty() {
                    return Ok(false);
                }
                // One pass for the line's end and a quote before it (which sends the line to the
                // csv parser below); the pass also brings the row into the cache for the parser.
                let stop = memchr::memchr2(b'\n', b'"', rest);
                if stop.is_none_or(|k| rest[k] == b'\n') {
                    let len = stop.map_or(rest.len(), |k| k + 1);
                    let line = &rest[..len];
                    // A plain row, split and parsed in place.
                    self.lines_read += 1;
                    self.line = self.lines_read;
                    let n = line.len() - line.iter().rev().take_while(|&&c| c == b'\n' || c == b'\r').count();
                    let at = *pos;
                    *pos += len;
                    if n == 0 {
                        continue;
                    }
                    self.at = Some(at);
                    self.n = n;
                    self.ends.clear();
                    self.split = false;
                    return Ok(true);
                }
            }
            if self.src.append_line(&mut self.buf)? == 0 {
                return Ok(false);
            }
            self.lines_read += 1;
            self.line = self.lines_read;
            if memchr::memchr(b'"', &self.buf).is_some() {
                // A quoted field may hold newlines: take lines until the quotes balance.
                while self.buf.iter().filter(|&&c| c == b'"').count() % 2 == 1 {
                    if self.src.append_line(&mut self.buf)? == 0 {
                        break;
                    }
                    self.lines_read += 1;
                }
                let mut r = csv::ReaderBuilder::new().has_headers(false).flexible(true).from_reader(&self.buf[..]);
                if !r.read_byte_record(&mut self.quoted).map_err(io::Error::other)? {
                    continue;
                }
                self.ends.clear();
                let mut packed = Vec::with_capacity(self.buf.len());
                for f in self.quoted.iter() {
                    packed.extend_from_slice(f);
                    self.ends.push(packed.len());
                    packed.push(b',');
                }
                self.buf = packed;
                self.n = self.buf.len();
                self.split = true;
                return Ok(true);
            }
            while let Some(b'\n' | b'\r') = self.buf.last() {
                self.buf.pop();
            }
            if self.buf.is_empty() {
                continue;
            }
            self.n = self.buf.len();
            self.buf.extend_from_slice(&[0; PAD]);
            self.ends.clear();
            self.split = false;
            return Ok(true);
        }
    }

    /// Splits the current row into fields ([`Rows::len`], [`Rows::get`]) if not done yet.
    pub(crate) fn split(&mut self) {
        if !self.split {
            let n = self.n;
            let mut ends = std::mem::take(&mut self.ends);
            ends.clear();
            push_commas(self.bytes().get(..n).unwrap_or(&[]), &mut ends);
            ends.push(n);
            self.ends = ends;
            self.split = true;
        }
    }

    /// Splits the current row and parses each field `c` with `numeric[c]` into `vals[c]` when
    /// it is a plain decimal ([`field_value`]); the other numeric fields (NaN spellings, blanks,
    /// spaces, long or exotic numbers, and every field of a quoted row) are listed in `slow` for
    /// the general parser. With SSE4.1 ([`crate::simd`]) when the CPU has it, the same numbers.
    pub(crate) fn split_parse(&mut self, numeric: &[bool], vals: &mut [f64], slow: &mut Vec<usize>) {
        slow.clear();
        if self.split {
            slow.extend((0..self.ends.len().min(numeric.len())).filter(|&c| numeric[c]));
            return;
        }
        let mut ends = std::mem::take(&mut self.ends);
        let mut divisors = std::mem::take(&mut self.divisors);
        ends.clear();
        let (buf, n) = (self.bytes(), self.n);
        if !crate::simd::split_parse(buf, n, numeric, vals, slow, &mut ends, &mut divisors) {
            split_parse_portable(buf, n, numeric, vals, slow, &mut ends);
        }
        self.ends = ends;
        self.divisors = divisors;
        self.split = true;
    }

    /// Number of fields of the current row.
    pub(crate) fn len(&self) -> usize {
        self.ends.len()
    }

    /// Field `i` of the current row.
    #[inline]
    pub(crate) fn get(&self, i: usize) -> Option<&[u8]> {
        let end = *self.ends.get(i)?;
        let start = if i == 0 { 0 } else { self.ends[i - 1] + 1 };
        self.bytes().get(start..end)
    }

    /// The line on which the current row starts (1-based).
    pub(crate) fn line(&self) -> u64 {
        self.line
    }
}

/// [`Rows::split_parse`] on eight-byte words: the row's commas first ([`push_commas`]), so that
/// every field's start is known before it is parsed and the fields' parses do not wait for one
/// another. `buf` extends at least [`PAD`] bytes past the row's end `n`.
pub(crate) fn split_parse_portable(
    buf: &[u8],
    n: usize,
    numeric: &[bool],
    vals: &mut [f64],
    slow: &mut Vec<usize>,
    ends: &mut Vec<usize>,
) {
    push_commas(&buf[..n.min(buf.len())], ends);
    ends.push(n);
    let mut start = 0;
    for (c, &end) in ends.iter().enumerate() {
        if numeric.get(c) == Some(&true) {
            store(c, field_value(buf, start, end), vals, slow);
        }
        start = end + 1;
    }
}

/// The value of the numeric field `buf[start..end]` when it is a plain decimal on Clinger's
/// fast path ([`parse_field`], else [`parse_prefix`]); None for the general parser.
#[inline]
pub(crate) fn field_value(buf: &[u8], start: usize, end: usize) -> Option<f64> {
    parse_field(buf, start, end).or_else(|| match parse_prefix(buf, start) {
        Some((x, e)) if e == end => Some(x),
        _ => None,
    })
}

/// Field `c`'s value into `vals[c]`, or `c` onto the list for the general parser.
#[inline]
pub(crate) fn store(c: usize, x: Option<f64>, vals: &mut [f64], slow: &mut Vec<usize>) {
    match (x, vals.get_mut(c)) {
        (Some(x), Some(v)) => *v = x,
        (Some(_), None) => {}
        (None, _) => slow.push(c),
    }
}

/// The high bit of every byte of `word` (first byte lowest) that is a ',': a byte of
/// `x = word ^ ",,,,,,,,"` is zero exactly where the word has a comma; `(x & 0x7f..) + 0x7f..`
/// sets the high bit of every byte whose low seven bits are non-zero without carrying between
/// bytes, so `!(that | x)` keeps the high bit of the zero bytes only (exact, unlike the borrowing
/// `x - 0x01..` form, which also flags a '-' after a comma).
#[inline]
fn comma_bits(word: u64) -> u64 {
    const COMMAS: u64 = 0x2C2C_2C2C_2C2C_2C2C;
    const LOW7: u64 = 0x7F7F_7F7F_7F7F_7F7F;
    let x = word ^ COMMAS;
    !(((x & LOW7).wrapping_add(LOW7)) | x) & !LOW7
}

/// Appends the offset of every ',' in `buf` to `ends`, eight bytes at a time ([`comma_bits`]).
fn push_commas(buf: &[u8], ends: &mut Vec<usize>) {
    let mut chunks = buf.chunks_exact(8);
    let mut base = 0;
    for c in &mut chunks {
        let mut w = [0u8; 8];
        w.copy_from_slice(c);
        let mut m = comma_bits(u64::from_le_bytes(w));
        while m != 0 {
            ends.push(base + (m.trailing_zeros() / 8) as usize);
            m &= m - 1;
        }
        base += 8;
    }
    for (k, &b) in chunks.remainder().iter().enumerate() {
        if b == b',' {
            ends.push(base + k);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::{PAD, push_commas, split_parse_portable};

    /// A row of `fields` random fields (mostly the numbers loggers write, also long, signed,
    /// exponent, NaN, blank, spaced, stray-byte and dot-only ones), padded like a row of `Rows`.
    fn random_row(next: &mut impl FnMut() -> u64, fields: usize) -> (Vec<u8>, usize) {
        let mut row = Vec::new();
        for f in 0..fields {
            if f > 0 {
                row.push(b',');
            }
            let digits = |row: &mut Vec<u8>, k: u64, next: &mut dyn FnMut() -> u64| {
                for _ in 0..k {
                    row.push(b'0' + (next() % 10) as u8);
                }
            };
            match next() % 16 {
                0 => {}
                1 => row.extend_from_slice(b"nan"),
                2 => row.extend_from_slice(b" 1.5"),
                3 => {
                    digits(&mut row, 1 + next() % 3, next);
                    row.extend_from_slice(b"e-");
                    digits(&mut row, 1 + next() % 2, next);
                }
                4 => row.push(b"-+.x\"e"[(next() % 5) as usize]),
                5 => {
                    // Lengths around the vector path's 16 bytes and 2^53.
                    digits(&mut row, 14 + next() % 6, next);
                }
                6 => {
                    row.push(b'9');
                    digits(&mut row, next() % 20, next);
                    row.push(b'.');
                    digits(&mut row, next() % 20, next);
                }
                _ => {
                    match next() % 4 {
                        0 => row.push(b'-'),
                        1 => row.push(b'+'),
                        _ => {}
                    }
                    digits(&mut row, next() % 10, next);
                    if next() % 4 != 0 {
                        row.push(b'.');
                        digits(&mut row, next() % 18, next);
                    }
                    if next() % 50 == 0 && !row.is_empty() {
                        let at = row.len() - 1;
                        row[at] = (next() % 256) as u8;
                    }
                }
            }
        }
        let n = row.len();
        row.extend_from_slice(&[0; PAD]);
        (row, n)
    }

    #[test]
    fn row_parsers_agree_with_std() {
        // The portable path and (where the CPU has it) the SSE4.1 path, against `str::parse`,
        // the independent truth, on ~260,000 random fields: the same ends, the same list for the
        // general parser, and every value they give bit-equal to the standard library's.
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        let mut fast = 0;
        // The SSE4.1 parser's scratch, kept across rows of varying widths as a reader keeps it.
        let mut divisors = Vec::new();
        // A signalling NaN in the columns not parsed: both paths must leave their bits alone.
        let untouched = f64::from_bits(0x7ff0_0000_0000_0001);
        for _ in 0..4000 {
            let width = 1 + (next() % 130) as usize;
            let (row, n) = random_row(&mut next, width);
            let numeric: Vec<bool> = (0..width).map(|c| c % 17 != 5).collect();
            let (mut vals, mut slow, mut ends) = (vec![untouched; width], Vec::new(), Vec::new());
            split_parse_portable(&row, n, &numeric, &mut vals, &mut slow, &mut ends);
            let mut want_ends: Vec<usize> = (0..n).filter(|&i| row[i] == b',').collect();
            want_ends.push(n);
            assert_eq!(ends, want_ends);
            let text = |c: usize| {
                let start = if c == 0 { 0 } else { ends[c - 1] + 1 };
                String::from_utf8_lossy(&row[start..ends[c]]).into_owned()
            };
            // A stray byte may be a comma: a row of more fields than `width`, the extra ones unread.
            let read = width.min(ends.len());
            for c in 0..read {
                if numeric[c] && !slow.contains(&c) {
                    let want: f64 = text(c).parse().unwrap_or_else(|_| panic!("{:?} parsed", text(c)));
                    assert_eq!(vals[c].to_bits(), want.to_bits(), "field {:?}", text(c));
                    fast += 1;
                }
            }
            let (mut v2, mut s2, mut e2) = (vec![untouched; width], Vec::new(), Vec::new());
            if crate::simd::split_parse(&row, n, &numeric, &mut v2, &mut s2, &mut e2, &mut divisors) {
                assert_eq!(e2, ends);
                assert_eq!(s2, slow);
                for c in 0..read {
                    assert_eq!(v2[c].to_bits(), vals[c].to_bits(), "field {:?}", text(c));
                }
            }
        }
        assert!(fast > 100_000, "{fast} fields on the fast paths");
    }

    #[test]
    fn commas_are_found_exactly() {
        // Against a byte-by-byte scan, on every length up to 40 and every byte value next to
        // commas (the '-' after a comma broke the borrowing zero-byte test).
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        for len in 0..40 {
            for _ in 0..200 {
                let buf: Vec<u8> = (0..len)
                    .map(|_| match next() % 4 {
                        0 => b',',
                        1 => b'-',
                        2 => (next() % 256) as u8,
                        _ => b'0' + (next() % 10) as u8,
                    })
                    .collect();
                let mut got = Vec::new();
                push_commas(&buf, &mut got);
                let want: Vec<usize> = (0..buf.len()).filter(|&i| buf[i] == b',').collect();
                assert_eq!(got, want, "{buf:?}");
            }
        }
    }
}
