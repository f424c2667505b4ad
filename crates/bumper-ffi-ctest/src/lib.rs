//! Test support for the C interface: `c/control_loop.c`, a control loop written in C against
//! `bumper.h`, compiled by this crate's build script and linked with `bumper-ffi`, so that the
//! tests exercise the header's declarations and struct layouts from real C code.

use std::ffi::{c_char, c_int};

// Links bumper-ffi's symbols, which the C code calls.
pub use bumper_ffi;

unsafe extern "C" {
    /// `c/control_loop.c`: runs a pipeline of the bundled robot over the ticks of the text file
    /// `data` (one tick per line: t, mode, q, v, tau, contact flags) and writes its starts,
    /// events and counters to `out`; first checks the error paths (NULL, lengths, mode, a
    /// missing URDF). Returns 0, or the number of the failed check (message on stderr).
    fn bumper_c_control_loop(data: *const c_char, out: *const c_char) -> c_int;
    /// `c/control_loop.c`: sizes and field offsets of bumper.h's structs as C sees them.
    fn bumper_c_layout(out: *mut usize, n: usize) -> usize;
    /// `c/header_check.cpp`: 1 when bumper.h's declarations work from C++.
    fn bumper_cpp_header_check() -> c_int;
}

/// Sizes and field offsets of bumper.h's structs as the C compiler lays them out (each struct:
/// its size, then its fields' offsets in declaration order).
pub fn c_layout() -> Vec<usize> {
    let mut out = vec![0; 64];
    // SAFETY: `out` has 64 writable entries; the C function writes at most that many.
    let n = unsafe { bumper_c_layout(out.as_mut_ptr(), out.len()) };
    out.truncate(n.min(64));
    out
}

/// Whether the C++ translation unit compiled against bumper.h works (see the declaration).
pub fn cpp_header_check() -> bool {
    // SAFETY: no arguments; the C++ function only calls bumper-ffi with NULL pointers.
    unsafe { bumper_cpp_header_check() == 1 }
}

/// Runs the C control loop (see the declaration): 0 on success.
pub fn run_c_control_loop(data: &std::ffi::CStr, out: &std::ffi::CStr) -> i32 {
    // SAFETY: two NUL-terminated paths, valid for the call; the C function only reads them.
    unsafe { bumper_c_control_loop(data.as_ptr(), out.as_ptr()) }
}
