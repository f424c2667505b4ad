//! The rows of a CSV log: lines split at commas, with the `csv` crate's parser for the rare
//! line that holds a quote (quoted fields, commas or newlines inside them). Splitting a plain
//! line is one pass over its bytes; logs of numbers never need more.

use crate::log::parse_prefix;
use std::io::{self, BufRead, BufReader, Read};

/// A CSV row reader over any byte stream; the current row's fields are [`Rows::get`].
pub(crate) struct Rows {
    inner: BufReader<Box<dyn Read + Send>>,
    /// The current row's bytes (fields back to back for a quoted row).
    buf: Vec<u8>,
    /// End offset of each field in `buf` (the next field starts one byte later).
    ends: Vec<usize>,
    /// Physical line (1-based) where the current row starts.
    line: u64,
    /// Lines read so far.
    lines_read: u64,
    quoted: csv::ByteRecord,
    /// Length of the current row in `buf` (a plain row is followed there by [`PAD`] zero bytes).
    n: usize,
    /// `ends` holds the current row's fields.
    split: bool,
}

/// Zero bytes after a plain row in [`Rows::buf`]: an eight-byte load at any of its fields stays
/// inside the buffer.
const PAD: usize = 8;

impl Rows {
    pub(crate) fn new(inner: Box<dyn Read + Send>) -> Rows {
        Rows {
            inner: BufReader::with_capacity(1 << 16, inner),
            buf: Vec::with_capacity(4096),
            ends: Vec::with_capacity(256),
            line: 0,
            lines_read: 0,
            quoted: csv::ByteRecord::new(),
            n: 0,
            split: false,
        }
    }

    /// Reads the next non-blank row; `Ok(false)` at the end of the stream.
    pub(crate) fn next_row(&mut self) -> io::Result<bool> {
        loop {
            self.buf.clear();
            if self.inner.read_until(b'\n', &mut self.buf)? == 0 {
                return Ok(false);
            }
            self.lines_read += 1;
            self.line = self.lines_read;
            if memchr::memchr(b'"', &self.buf).is_some() {
                // A quoted field may hold newlines: take lines until the quotes balance.
                while self.buf.iter().filter(|&&c| c == b'"').count() % 2 == 1 {
                    if self.inner.read_until(b'\n', &mut self.buf)? == 0 {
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
            self.ends.clear();
            push_commas(&self.buf[..self.n], &mut self.ends);
            self.ends.push(self.n);
            self.split = true;
        }
    }

    /// Splits the current row and, in the same pass, parses each field `c` with `numeric[c]`
    /// into `vals[c]` when it is a plain decimal followed by its comma ([`parse_prefix`]); the
    /// other numeric fields (NaN spellings, blanks, spaces, long or exotic numbers, and every
    /// field of a quoted row) are listed in `slow` for the general parser.
    pub(crate) fn split_parse(&mut self, numeric: &[bool], vals: &mut [f64], slow: &mut Vec<usize>) {
        slow.clear();
        if self.split {
            slow.extend((0..self.ends.len().min(numeric.len())).filter(|&c| numeric[c]));
            return;
        }
        self.ends.clear();
        let (buf, n) = (&self.buf[..], self.n);
        let (mut pos, mut c) = (0, 0);
        loop {
            let mut end = None;
            if numeric.get(c) == Some(&true) {
                match parse_prefix(buf, pos) {
                    Some((x, e)) if e == n || buf.get(e) == Some(&b',') => {
                        if let Some(v) = vals.get_mut(c) {
                            *v = x;
                        }
                        end = Some(e);
                    }
                    _ => slow.push(c),
                }
            }
            let end = end.unwrap_or_else(|| field_end(buf, pos, n));
            self.ends.push(end);
            if end >= n {
                break;
            }
            pos = end + 1;
            c += 1;
        }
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
        self.buf.get(start..end)
    }

    /// The line on which the current row starts (1-based).
    pub(crate) fn line(&self) -> u64 {
        self.line
    }
}

/// The offset of the first ',' in `buf[i..n]`, or `n`: eight bytes at a time ([`comma_bits`];
/// `buf` extends at least [`PAD`] bytes past `n`, with no comma there).
#[inline]
fn field_end(buf: &[u8], mut i: usize, n: usize) -> usize {
    while i < n {
        let Some(Ok(w)) = buf.get(i..i + 8).map(<[u8; 8]>::try_from) else {
            break;
        };
        let m = comma_bits(u64::from_le_bytes(w));
        if m != 0 {
            return (i + (m.trailing_zeros() / 8) as usize).min(n);
        }
        i += 8;
    }
    while i < n {
        if buf.get(i) == Some(&b',') {
            return i;
        }
        i += 1;
    }
    n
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
    use super::push_commas;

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
