//! Whole-file gzip decompression with libdeflate, for log files that fit in memory.
//!
//! A gzip log of the 24-DoF robot holds ~860 bytes of digits per tick, which compress only 2.7:1
//! and are mostly literals, the slow case of an inflater. zlib-rs, the streaming decoder, spends
//! about 2.5 us per tick on them, a quarter of `bumper run`'s time on one core. libdeflate does
//! not stream (it wants the whole input and an output buffer large enough) but decodes the same
//! bytes in about half the time (`cargo run --release -p bumper-io --example inflate -- LOG.csv.gz`
//! times both), so a file whose decompressed size is at most [`WHOLE_LIMIT`]
//! is decompressed at once into memory; a larger file, standard input, and anything libdeflate
//! refuses (a corrupt or truncated member, trailing bytes that are not a gzip member) go through
//! the streaming decoder instead, which reads them exactly as before (the same rows, the same
//! error after the same line). The memory held is then the log itself, compressed and not, up to
//! that limit: bounded, though no longer by the windows alone (`ReadOptions::stream`, `bumper run
//! --stream`, streams every file).
//!
//! This module holds the crate's only `unsafe`: the calls into libdeflate's C functions, with
//! pointers and lengths taken from live slices.
#![allow(unsafe_code)]

use libdeflate_sys::{
    libdeflate_alloc_decompressor, libdeflate_decompressor, libdeflate_free_decompressor,
    libdeflate_gzip_decompress_ex, libdeflate_result_LIBDEFLATE_INSUFFICIENT_SPACE,
    libdeflate_result_LIBDEFLATE_SUCCESS,
};
use std::ffi::c_void;
use std::ptr::NonNull;

/// The largest decompressed log (bytes) held in memory whole: 128 MiB, about 150,000 ticks (6
/// minutes at 400 Hz) of the 24-DoF robot; with the compressed file, under 200 MB per log read at
/// once (one per `--jobs` worker). Longer logs stream.
pub const WHOLE_LIMIT: usize = 128 << 20;

/// A libdeflate decompressor (its tables; freed on drop).
struct Decompressor(NonNull<libdeflate_decompressor>);

impl Decompressor {
    fn new() -> Option<Decompressor> {
        // SAFETY: no arguments; the result is checked for NULL (out of memory).
        NonNull::new(unsafe { libdeflate_alloc_decompressor() }).map(Decompressor)
    }

    /// One gzip member from the start of `input` into `out`: `Ok((consumed, written))`,
    /// `Err(true)` when `out` is too small, `Err(false)` for anything else.
    fn member(&mut self, input: &[u8], out: &mut [std::mem::MaybeUninit<u8>]) -> Result<(usize, usize), bool> {
        let (mut used, mut written) = (0usize, 0usize);
        // SAFETY: the decompressor is live; libdeflate reads at most `input.len()` bytes from
        // `input` and writes at most `out.len()` bytes to `out` (uninitialised memory it only
        // writes), both valid for those lengths and not aliased while the call runs; the two
        // result pointers are to local integers.
        let r = unsafe {
            libdeflate_gzip_decompress_ex(
                self.0.as_ptr(),
                input.as_ptr().cast::<c_void>(),
                input.len(),
                out.as_mut_ptr().cast::<c_void>(),
                out.len(),
                &mut used,
                &mut written,
            )
        };
        #[allow(non_upper_case_globals)]
        match r {
            libdeflate_result_LIBDEFLATE_SUCCESS if used <= input.len() && written <= out.len() => Ok((used, written)),
            libdeflate_result_LIBDEFLATE_INSUFFICIENT_SPACE => Err(true),
            _ => Err(false),
        }
    }
}

impl Drop for Decompressor {
    fn drop(&mut self) {
        // SAFETY: allocated by libdeflate_alloc_decompressor and freed once, here.
        unsafe { libdeflate_free_decompressor(self.0.as_ptr()) }
    }
}

/// Buffers a thread has finished with (at most `KEEP`, each of at most `KEEP_BYTES`
/// capacity): the next whole-file read on the thread reuses one instead of asking the kernel for
/// fresh pages, whose first touch is a page fault each (~4,000 for a 16 MB log).
const KEEP: usize = 2;
/// The largest buffer [`recycle`] keeps (64 MiB): a thread holds at most 128 MiB of them.
const KEEP_BYTES: usize = 64 << 20;

thread_local! {
    static SPARES: std::cell::RefCell<Vec<Vec<u8>>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// An empty buffer, with the capacity of one this thread gave back ([`recycle`]) if any.
pub fn take_buffer() -> Vec<u8> {
    SPARES.with(|s| s.borrow_mut().pop()).unwrap_or_default()
}

/// Gives `buf` back for [`take_buffer`] on this thread (dropped when too large or when
/// `KEEP` are kept already).
pub fn recycle(mut buf: Vec<u8>) {
    if buf.capacity() == 0 || buf.capacity() > KEEP_BYTES {
        return;
    }
    buf.clear();
    SPARES.with(|s| {
        let mut s = s.borrow_mut();
        if s.len() < KEEP {
            s.push(buf);
        }
    });
}

/// Every member of the gzip data `gz` decompressed, or `None` when the result would exceed
/// `limit` bytes or libdeflate cannot decode it (the caller then streams the file, which reports
/// the fault where it lies). Members follow each other with nothing between them or after the
/// last, as `MultiGzDecoder` reads them. The vector has room for 64 more bytes (a reader's
/// padding) without reallocating.
pub fn gunzip_whole(gz: &[u8], limit: usize) -> Option<Vec<u8>> {
    let mut out = Vec::new();
    gunzip_whole_into(gz, limit, &mut out).then_some(out)
}

/// [`gunzip_whole`] into `out` (its contents replaced, its capacity reused: no page of it is
/// touched twice); false, and `out` empty, when it returns `None`.
pub fn gunzip_whole_into(gz: &[u8], limit: usize, out: &mut Vec<u8>) -> bool {
    out.clear();
    if gz.is_empty() || !inflate_into(gz, limit, out) {
        out.clear();
        return false;
    }
    true
}

/// Bytes left free at the end of [`gunzip_whole`]'s vector.
const SPARE: usize = 64;

fn inflate_into(gz: &[u8], limit: usize, out: &mut Vec<u8>) -> bool {
    let Some(mut d) = Decompressor::new() else {
        return false;
    };
    // The last member's trailer holds its size mod 2^32: the whole output for a single member
    // (the usual file), a first guess otherwise; the buffer grows (doubling) while a member
    // does not fit.
    let last_isize = gz.len().checked_sub(4).and_then(|k| gz.get(k..)).and_then(|b| <[u8; 4]>::try_from(b).ok());
    let isize = last_isize.map_or(0, |b| u32::from_le_bytes(b) as usize);
    let guess = if isize >= gz.len() / 2 { isize } else { gz.len().saturating_mul(3) };
    let mut room = guess.clamp(1 << 16, limit.max(1 << 16));
    out.reserve(room + SPARE);
    let mut pos = 0usize;
    while pos < gz.len() {
        let Some(input) = gz.get(pos..) else {
            return false;
        };
        let free = room.saturating_sub(out.len()).min(out.capacity() - out.len());
        let spare = &mut out.spare_capacity_mut()[..free];
        match d.member(input, spare) {
            Ok((used, written)) if used > 0 => {
                pos += used;
                // SAFETY: libdeflate initialised the first `written` (<= `free`) bytes of the
                // spare capacity (its result was checked in `member`).
                unsafe { out.set_len(out.len() + written) };
            }
            Err(true) if room < limit => {
                room = room.saturating_mul(2).min(limit);
                out.reserve(room + SPARE - out.len());
            }
            _ => return false,
        }
    }
    out.len() <= limit
}

#[cfg(test)]
mod tests {
    use super::gunzip_whole;
    use flate2::Compression;
    use flate2::write::GzEncoder;
    use std::io::{Read, Write};

    fn gzip(data: &[u8]) -> Vec<u8> {
        let mut e = GzEncoder::new(Vec::new(), Compression::default());
        e.write_all(data).expect("write");
        e.finish().expect("finish")
    }

    fn stream(gz: &[u8]) -> std::io::Result<Vec<u8>> {
        let mut out = Vec::new();
        flate2::read::MultiGzDecoder::new(gz).read_to_end(&mut out).map(|_| out)
    }

    /// Rows of digits like a log's (poorly compressible).
    fn rows(n: usize, seed: u64) -> Vec<u8> {
        let mut s = seed | 1;
        let mut out = Vec::new();
        for i in 0..n {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            writeln!(out, "{i},{:.8},{:.6e}", (s >> 11) as f64 / (1u64 << 53) as f64, (s % 977) as f64 - 488.0)
                .expect("vec");
        }
        out
    }

    #[test]
    fn equals_flate2_for_one_and_several_members() {
        let a = rows(50_000, 7);
        let b = rows(3, 9);
        let one = gzip(&a);
        assert_eq!(gunzip_whole(&one, 1 << 30).as_deref(), Some(&a[..]));
        // Three members, the last one small: the first guess at the size is far too small and
        // the buffer has to grow.
        let mut three = gzip(&a);
        three.extend(gzip(&a));
        three.extend(gzip(&b));
        let want = stream(&three).expect("flate2");
        assert_eq!(want.len(), 2 * a.len() + b.len());
        assert_eq!(gunzip_whole(&three, 1 << 30), Some(want));
        // An empty member among them.
        let mut with_empty = gzip(&b);
        with_empty.extend(gzip(b""));
        with_empty.extend(gzip(&b));
        assert_eq!(gunzip_whole(&with_empty, 1 << 30), Some(stream(&with_empty).expect("flate2")));
    }

    #[test]
    fn refuses_what_it_cannot_hold_or_decode() {
        let a = rows(20_000, 3);
        let gz = gzip(&a);
        // Over the limit: streamed instead.
        assert_eq!(gunzip_whole(&gz, a.len() - 1), None);
        assert_eq!(gunzip_whole(&gz, a.len()).as_deref(), Some(&a[..]));
        // Truncated, corrupt, trailing garbage, not gzip, empty: None (flate2 reports them).
        for bad in [
            gz[..gz.len() / 2].to_vec(),
            gz[..gz.len() - 1].to_vec(),
            {
                let mut g = gz.clone();
                let k = g.len() / 3;
                g[k] ^= 0x55;
                g
            },
            {
                let mut g = gz.clone();
                g.extend_from_slice(b"trailing bytes");
                g
            },
            a[..1000].to_vec(),
            Vec::new(),
        ] {
            if !bad.is_empty() {
                assert!(stream(&bad).is_err() || stream(&bad).ok() != Some(a.clone()));
            }
            assert_eq!(gunzip_whole(&bad, 1 << 30), None, "{} bytes", bad.len());
        }
    }
}
