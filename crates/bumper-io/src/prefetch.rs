//! A byte stream read ahead on a thread of its own: [`Prefetch`] runs the inner reader (a gzip
//! decoder: about 2 µs per tick of a 24-DoF log, a fifth of `bumper run`'s time on one core) on
//! a second core and hands its bytes over in chunks, so that a single long log uses two cores.
//! The bytes, and the place of an error among them, are exactly the inner reader's.
//!
//! Bounded memory: [`CHUNKS`] buffers of [`CHUNK`] bytes, recycled between the two threads.

use std::io::{self, Read};
use std::sync::mpsc::{Receiver, SyncSender, sync_channel};
use std::thread::JoinHandle;

/// Bytes per hand-over.
pub const CHUNK: usize = 1 << 18;
/// Buffers in flight (one being read, the others filled or being filled).
pub const CHUNKS: usize = 4;

/// What the reading thread sends: a buffer and how many of its bytes it filled (0: the end), or
/// the inner reader's error. Buffers keep their length, so they are zeroed only once.
type Msg = io::Result<(Vec<u8>, usize)>;

/// [`Read`] of `inner`'s bytes, produced on a background thread.
pub struct Prefetch {
    full: Option<Receiver<Msg>>,
    empty: Option<SyncSender<Vec<u8>>>,
    cur: Vec<u8>,
    /// Bytes of `cur` filled, and read so far.
    len: usize,
    pos: usize,
    done: bool,
    thread: Option<JoinHandle<()>>,
}

impl Prefetch {
    /// Starts reading `inner` ahead.
    pub fn new(mut inner: Box<dyn Read + Send>) -> io::Result<Prefetch> {
        let (full_tx, full) = sync_channel::<Msg>(CHUNKS);
        let (empty, empty_rx) = sync_channel::<Vec<u8>>(CHUNKS);
        for _ in 0..CHUNKS - 1 {
            // Cannot fail: the channel has room for CHUNKS and its receiver is alive.
            let _ = empty.send(vec![0; CHUNK]);
        }
        let thread = std::thread::Builder::new().name("bumper-prefetch".into()).spawn(move || {
            while let Ok(mut buf) = empty_rx.recv() {
                if buf.len() < CHUNK {
                    buf.resize(CHUNK, 0);
                }
                let mut n = 0;
                let msg = loop {
                    match inner.read(&mut buf[n..]) {
                        Ok(0) => break Ok(()),
                        Ok(k) => {
                            n += k;
                            if n == buf.len() {
                                break Ok(());
                            }
                        }
                        Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
                        Err(e) => break Err(e),
                    }
                };
                match msg {
                    Err(e) => {
                        // The bytes before an error first, then the error, as a direct read has it.
                        if n > 0 {
                            let _ = full_tx.send(Ok((buf, n)));
                        }
                        let _ = full_tx.send(Err(e));
                        return;
                    }
                    // No bytes is the end; a closed channel, a reader that stopped.
                    Ok(()) => {
                        if full_tx.send(Ok((buf, n))).is_err() || n == 0 {
                            return;
                        }
                    }
                }
            }
        })?;
        Ok(Prefetch {
            full: Some(full),
            empty: Some(empty),
            cur: Vec::new(),
            len: 0,
            pos: 0,
            done: false,
            thread: Some(thread),
        })
    }
}

impl Read for Prefetch {
    fn read(&mut self, out: &mut [u8]) -> io::Result<usize> {
        while self.pos == self.len {
            if self.done {
                return Ok(0);
            }
            let Some(full) = &self.full else {
                return Ok(0);
            };
            match full.recv() {
                Ok(Ok((buf, len))) => {
                    let old = std::mem::replace(&mut self.cur, buf);
                    (self.len, self.pos) = (len, 0);
                    // The reader may have ended: then the buffer is not needed any more.
                    if let Some(e) = &self.empty {
                        let _ = e.try_send(old);
                    }
                    if len == 0 {
                        self.done = true;
                    }
                }
                Ok(Err(e)) => {
                    self.done = true;
                    return Err(e);
                }
                Err(_) => {
                    self.done = true;
                    return Err(io::Error::other("the prefetching thread ended early"));
                }
            }
        }
        let n = out.len().min(self.len - self.pos);
        out[..n].copy_from_slice(&self.cur[self.pos..self.pos + n]);
        self.pos += n;
        Ok(n)
    }
}

impl Drop for Prefetch {
    fn drop(&mut self) {
        // Closing both channels ends the thread at its next hand-over or wait for a buffer.
        self.full = None;
        self.empty = None;
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::{CHUNK, Prefetch};
    use std::io::{self, Read};

    /// `len` bytes of a pattern, then an error (when `fail`), in reads of at most `step` bytes.
    struct Source {
        pos: usize,
        len: usize,
        step: usize,
        fail: bool,
    }

    impl Read for Source {
        fn read(&mut self, out: &mut [u8]) -> io::Result<usize> {
            if self.pos == self.len {
                return if self.fail { Err(io::Error::other("corrupt deflate stream")) } else { Ok(0) };
            }
            let n = out.len().min(self.step).min(self.len - self.pos);
            for (k, b) in out[..n].iter_mut().enumerate() {
                *b = ((self.pos + k) * 7 % 251) as u8;
            }
            self.pos += n;
            Ok(n)
        }
    }

    fn drain(r: &mut impl Read) -> (Vec<u8>, Option<String>) {
        let mut all = Vec::new();
        let mut buf = [0u8; 1000];
        loop {
            match r.read(&mut buf) {
                Ok(0) => return (all, None),
                Ok(n) => all.extend_from_slice(&buf[..n]),
                Err(e) => return (all, Some(e.to_string())),
            }
        }
    }

    #[test]
    fn same_bytes_and_the_error_at_the_same_place() {
        for (len, step, fail) in
            [(0, 10, false), (5, 10, false), (CHUNK, 4096, false), (3 * CHUNK + 17, 65536, true), (1000, 7, true)]
        {
            let direct = drain(&mut Source { pos: 0, len, step, fail });
            let mut p = Prefetch::new(Box::new(Source { pos: 0, len, step, fail })).expect("thread");
            let ahead = drain(&mut p);
            assert_eq!(ahead.0.len(), len);
            assert!(ahead == direct, "len {len} step {step} fail {fail}: {:?} vs {:?}", ahead.1, direct.1);
            // After the end (or the error) it stays at the end.
            assert_eq!(p.read(&mut [0u8; 8]).expect("end"), 0);
        }
    }

    #[test]
    fn dropping_it_early_ends_the_thread() {
        // A reader that would go on for a long time: dropping the Prefetch must not wait for it.
        let mut p =
            Prefetch::new(Box::new(Source { pos: 0, len: usize::MAX, step: 1 << 16, fail: false })).expect("thread");
        let mut buf = [0u8; 100];
        assert_eq!(p.read(&mut buf).expect("read"), 100);
        drop(p);
    }
}
