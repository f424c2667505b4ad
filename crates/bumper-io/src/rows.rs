//! The rows of a CSV log: lines split at commas, with the `csv` crate's parser for the rare
//! line that holds a quote (quoted fields, commas or newlines inside them). Splitting a plain
//! line is one pass over its bytes; logs of numbers never need more.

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
}

impl Rows {
    pub(crate) fn new(inner: Box<dyn Read + Send>) -> Rows {
        Rows {
            inner: BufReader::with_capacity(1 << 16, inner),
            buf: Vec::with_capacity(4096),
            ends: Vec::with_capacity(256),
            line: 0,
            lines_read: 0,
            quoted: csv::ByteRecord::new(),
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
                return Ok(true);
            }
            while let Some(b'\n' | b'\r') = self.buf.last() {
                self.buf.pop();
            }
            if self.buf.is_empty() {
                continue;
            }
            self.ends.clear();
            self.ends.extend(memchr::memchr_iter(b',', &self.buf));
            self.ends.push(self.buf.len());
            return Ok(true);
        }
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
