//! The C interface of bumper's per-tick [`Pipeline`], for C and C++ control loops: the
//! functions and `#[repr(C)]` types of `include/bumper.h`, which documents them for C callers.
//!
//! Construction ([`bumper_pipeline_new`]) loads the URDF and the TOML configuration as
//! `bumper run --urdf U --config C` does and reports errors as text; every per-tick function
//! ([`bumper_pipeline_step`], [`bumper_pipeline_take_start`], [`bumper_pipeline_take_event`])
//! allocates nothing, checks its arguments (NULL pointers, lengths, the mode) and returns a
//! negative code for bad ones without touching the pipeline. A panic — a bug — never unwinds
//! into C: it is caught and returned as [`BUMPER_ERR_INTERNAL`].

use bumper_dynamics::Model;
use bumper_io::config::ConfigFile;
use bumper_io::robots::load_robot;
use bumper_pipeline::pipeline::{
    CollisionEvent, HypothesisOutput, Mode, Pipeline, PipelineStats, TickInput, TickStatus,
};
use std::ffi::{CStr, CString, c_char, c_int};
use std::panic::{AssertUnwindSafe, catch_unwind};

/// Success.
pub const BUMPER_OK: c_int = 0;
/// A required pointer is NULL (or an array pointer is NULL with a non-zero length).
pub const BUMPER_ERR_NULL: c_int = -1;
/// An array's length does not match the model.
pub const BUMPER_ERR_LENGTH: c_int = -2;
/// The tick's mode is not one of the `BUMPER_MODE_*` values.
pub const BUMPER_ERR_MODE: c_int = -3;
/// An internal error (a caught panic): the pipeline must not be used any more.
pub const BUMPER_ERR_INTERNAL: c_int = -4;

/// The configuration's mode rule decides.
pub const BUMPER_MODE_RULE: i32 = -1;
/// [`Mode::Stance`].
pub const BUMPER_MODE_STANCE: i32 = 0;
/// [`Mode::ArmMotion`].
pub const BUMPER_MODE_ARM_MOTION: i32 = 1;
/// [`Mode::Trot`].
pub const BUMPER_MODE_TROT: i32 = 2;

/// `BUMPER_STATUS_*` (bumper.h): [`TickStatus`] as codes.
pub const BUMPER_STATUS_NOT_STARTED: c_int = 0;
/// See [`BUMPER_STATUS_NOT_STARTED`].
pub const BUMPER_STATUS_ARMED: c_int = 1;
/// See [`BUMPER_STATUS_NOT_STARTED`].
pub const BUMPER_STATUS_WARMING_UP: c_int = 2;
/// See [`BUMPER_STATUS_NOT_STARTED`].
pub const BUMPER_STATUS_BRIDGED: c_int = 3;
/// See [`BUMPER_STATUS_NOT_STARTED`].
pub const BUMPER_STATUS_REANCHORED: c_int = 4;
/// See [`BUMPER_STATUS_NOT_STARTED`].
pub const BUMPER_STATUS_SKIPPED_TIME: c_int = 5;
/// See [`BUMPER_STATUS_NOT_STARTED`].
pub const BUMPER_STATUS_DUPLICATE: c_int = 6;
/// See [`BUMPER_STATUS_NOT_STARTED`].
pub const BUMPER_STATUS_SKIPPED_INPUT: c_int = 7;

/// The pipeline behind `bumper_pipeline *`, with the names handed out to C.
pub struct BumperPipeline {
    pipe: Pipeline,
    body_names: Vec<CString>,
    hyp_names: Vec<CString>,
    /// The tick's contact flags as `bool` (C passes bytes), one per configured foot.
    contact: Vec<bool>,
}

/// `bumper_tick_input`: one tick of input (see `TickInput`; arrays with their lengths).
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct BumperTickInput {
    /// Time (s).
    pub t: f64,
    /// Configuration (nq).
    pub q: *const f64,
    /// Its length.
    pub nq: usize,
    /// Velocity (nv).
    pub v: *const f64,
    /// Its length.
    pub nv: usize,
    /// `Sᵀ τ_m` (nv).
    pub tau: *const f64,
    /// Its length.
    pub ntau: usize,
    /// Desired velocities (nv), or NULL with length 0.
    pub vdes: *const f64,
    /// Its length (0 or nv).
    pub nvdes: usize,
    /// Contact flags of the configured feet, or NULL with length 0 (all in contact).
    pub contact: *const u8,
    /// Its length (0 or the number of feet).
    pub ncontact: usize,
    /// Raw F/T reading (6), or NULL.
    pub ft: *const f64,
    /// `BUMPER_MODE_*`.
    pub mode: i32,
    /// Non-zero: ticks were lost before this one.
    pub gap: u8,
}

/// `bumper_hypothesis_output`: a hypothesis's outputs at one tick (see `HypothesisOutput`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BumperHypothesisOutput {
    /// `F_ext` (N, world).
    pub force: [f64; 3],
    /// `F'` (N).
    pub filtered: [f64; 3],
    /// Threshold (N).
    pub threshold: [f64; 3],
    /// ε of Eq. (14).
    pub epsilon: f64,
    /// `F_dis` (N).
    pub f_dis: [f64; 3],
    /// `F_c` (N).
    pub f_c: [f64; 3],
    /// `|F_c|` (N).
    pub f_c_magnitude: f64,
    /// `F_c / |F_c|`.
    pub f_c_direction: [f64; 3],
    /// In collision.
    pub collision: u8,
    /// Time-span detector phase.
    pub phase: u8,
    /// Stacked Jacobian rank-deficient.
    pub rank_deficient: u8,
}

/// `bumper_event`: a collision (see `CollisionEvent`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BumperEvent {
    /// Start (s).
    pub start: f64,
    /// End (s).
    pub end: f64,
    /// Isolated body group.
    pub body: usize,
    /// Peak `|F_c|` (N).
    pub peak_force: f64,
    /// Direction of `F_c` at the peak.
    pub direction: [f64; 3],
    /// Peak `|F_ext|`, low-passed like `F_c` (N).
    pub peak_raw: f64,
    /// Peak `|F_ext|` as the thesis's baseline reads it (N).
    pub peak_observer: f64,
}

/// `bumper_stats`: the pipeline's counters, [`PipelineStats`] itself (`#[repr(C)]`, all `u64`, in
/// the header's order; the layout test of `bumper-ffi-ctest` fails when the two drift apart).
pub type BumperStats = PipelineStats;

impl From<&HypothesisOutput> for BumperHypothesisOutput {
    fn from(o: &HypothesisOutput) -> Self {
        let id = &o.identification;
        BumperHypothesisOutput {
            force: o.force,
            filtered: o.filtered,
            threshold: o.threshold,
            epsilon: o.detection.epsilon,
            f_dis: id.f_dis,
            f_c: id.f_c,
            f_c_magnitude: id.magnitude,
            f_c_direction: id.direction,
            collision: u8::from(o.detection.collision),
            phase: o.detection.phase,
            rank_deficient: u8::from(o.rank_deficient),
        }
    }
}

impl From<&CollisionEvent> for BumperEvent {
    fn from(e: &CollisionEvent) -> Self {
        BumperEvent {
            start: e.start,
            end: e.end,
            body: e.body,
            peak_force: e.peak_force,
            direction: e.direction,
            peak_raw: e.peak_raw,
            peak_observer: e.peak_observer,
        }
    }
}

impl BumperPipeline {
    /// The pipeline of `bumper run --urdf urdf [--floating-base] [--config config]`.
    pub fn new(urdf: &str, floating_base: bool, config: Option<&str>) -> Result<BumperPipeline, String> {
        let (model, _) = load_robot(urdf, floating_base).map_err(|e| e.to_string())?;
        let file = ConfigFile::load(config, &model).map_err(|e| e.to_string())?;
        let name = config.unwrap_or(bumper_io::config::DEFAULT_CONFIG_NAME);
        let cfg = file.to_pipeline(&model, name).map_err(|e| e.to_string())?;
        let pipe = Pipeline::new(&cfg, &model).map_err(|e| format!("{name}: {e}"))?;
        // Names with a NUL inside cannot come from URDF/TOML text; they are cut there.
        let c_name = |s: &str| CString::new(s.split('\0').next().unwrap_or("")).unwrap_or_default();
        let body_names = pipe.body_names().iter().map(|s| c_name(s)).collect();
        let hyp_names = cfg.wrench.hypotheses.iter().map(|h| c_name(&h.name)).collect();
        Ok(BumperPipeline { pipe, body_names, hyp_names, contact: vec![true; cfg.wrench.feet.len()] })
    }

    /// One tick from C's arrays (already turned into slices): validates the lengths and the
    /// mode, then [`Pipeline::step`]. Returns the number of hypotheses or a negative code.
    pub fn step(&mut self, t: &SliceInput<'_>, out: &mut [BumperHypothesisOutput]) -> c_int {
        let input = match tick_input(self.pipe.model(), &mut self.contact, t) {
            Ok(i) => i,
            Err(code) => return code,
        };
        let outputs = self.pipe.step(&input);
        for (o, h) in out.iter_mut().zip(outputs) {
            *o = h.into();
        }
        c_int::try_from(outputs.len()).unwrap_or(c_int::MAX)
    }

    /// [`Pipeline::warm_up`] on C's arrays, checked as [`BumperPipeline::step`] checks them: 0 or
    /// a negative code (then nothing ran).
    pub fn warm_up(&mut self, t: &SliceInput<'_>) -> c_int {
        match tick_input(self.pipe.model(), &mut self.contact, t) {
            Ok(input) => {
                self.pipe.warm_up(&input);
                0
            }
            Err(code) => code,
        }
    }
}

/// `t` as the pipeline's input: the lengths and the mode checked (a negative code otherwise),
/// the contact flags converted into `contact` (one per foot).
fn tick_input<'a>(model: &Model, contact: &'a mut [bool], t: &SliceInput<'a>) -> Result<TickInput<'a>, c_int> {
    let (nq, nv) = (model.nq, model.nv);
    if t.q.len() != nq || t.v.len() != nv || t.tau.len() != nv {
        return Err(BUMPER_ERR_LENGTH);
    }
    if !(t.vdes.is_empty() || t.vdes.len() == nv) || !(t.contact.is_empty() || t.contact.len() == contact.len()) {
        return Err(BUMPER_ERR_LENGTH);
    }
    let mode = match t.mode {
        BUMPER_MODE_RULE => None,
        BUMPER_MODE_STANCE => Some(Mode::Stance),
        BUMPER_MODE_ARM_MOTION => Some(Mode::ArmMotion),
        BUMPER_MODE_TROT => Some(Mode::Trot),
        _ => return Err(BUMPER_ERR_MODE),
    };
    let contact: &[bool] = if t.contact.is_empty() {
        &[]
    } else {
        for (c, &b) in contact.iter_mut().zip(t.contact) {
            *c = b != 0;
        }
        contact
    };
    Ok(TickInput { t: t.t, q: t.q, v: t.v, tau: t.tau, vdes: t.vdes, contact, mode, ft: t.ft, gap: t.gap })
}

/// A tick's input as slices (what [`bumper_pipeline_step`] makes of a `bumper_tick_input`).
#[derive(Clone, Copy, Debug)]
pub struct SliceInput<'a> {
    /// Time (s).
    pub t: f64,
    /// q (nq).
    pub q: &'a [f64],
    /// v (nv).
    pub v: &'a [f64],
    /// `Sᵀ τ_m` (nv).
    pub tau: &'a [f64],
    /// Desired velocities (nv or empty).
    pub vdes: &'a [f64],
    /// Contact bytes (feet or empty).
    pub contact: &'a [u8],
    /// F/T reading.
    pub ft: Option<&'a [f64; 6]>,
    /// `BUMPER_MODE_*`.
    pub mode: i32,
    /// Ticks lost before this one.
    pub gap: bool,
}

/// A slice from C's (pointer, length); None for a NULL pointer with a non-zero length.
///
/// # Safety
/// A non-NULL `ptr` must point to `len` initialised `T` that stay valid and unmodified for `'a`.
unsafe fn slice<'a, T>(ptr: *const T, len: usize) -> Option<&'a [T]> {
    if len == 0 {
        return Some(&[]);
    }
    if ptr.is_null() {
        return None;
    }
    // SAFETY: non-NULL, and the caller guarantees `len` valid elements for 'a.
    Some(unsafe { std::slice::from_raw_parts(ptr, len) })
}

/// Runs `f`, turning a panic into `on_panic` (a panic must not unwind into C).
fn guard<R>(on_panic: R, f: impl FnOnce() -> R) -> R {
    catch_unwind(AssertUnwindSafe(f)).unwrap_or(on_panic)
}

/// A C string argument as UTF-8, or None (NULL or not UTF-8).
///
/// # Safety
/// A non-NULL `s` must point to a NUL-terminated string valid for `'a`.
unsafe fn c_str<'a>(s: *const c_char) -> Option<Result<&'a str, std::str::Utf8Error>> {
    if s.is_null() {
        return None;
    }
    // SAFETY: non-NULL and NUL-terminated by the caller's contract.
    Some(unsafe { CStr::from_ptr(s) }.to_str())
}

/// Writes `msg` NUL-terminated into `err` (`len` bytes), cut at a character boundary.
///
/// # Safety
/// A non-NULL `err` must point to `len` writable bytes.
unsafe fn write_err(err: *mut c_char, len: usize, msg: &str) {
    if err.is_null() || len == 0 {
        return;
    }
    let mut n = msg.len().min(len - 1);
    while !msg.is_char_boundary(n) {
        n -= 1;
    }
    // SAFETY: `err` has `len` bytes and n + 1 <= len.
    unsafe {
        std::ptr::copy_nonoverlapping(msg.as_ptr(), err.cast::<u8>(), n);
        *err.add(n) = 0;
    }
}

/// `bumper_pipeline_new` (bumper.h): NULL and a message in `err` on error.
///
/// # Safety
/// `urdf` and a non-NULL `config` must be NUL-terminated strings; a non-NULL `err` must point
/// to `err_len` writable bytes.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn bumper_pipeline_new(
    urdf: *const c_char,
    floating_base: c_int,
    config: *const c_char,
    err: *mut c_char,
    err_len: usize,
) -> *mut BumperPipeline {
    let made = guard(Err("internal error while building the pipeline".to_string()), || {
        // SAFETY: the caller's contract on `urdf` and `config`.
        let urdf = match unsafe { c_str(urdf) } {
            None => return Err("urdf: NULL (give a URDF path or builtin:NAME)".to_string()),
            Some(Err(e)) => return Err(format!("urdf: not UTF-8 ({e})")),
            Some(Ok(s)) => s,
        };
        // SAFETY: as above.
        let config = match unsafe { c_str(config) } {
            None => None,
            Some(Err(e)) => return Err(format!("config: not UTF-8 ({e})")),
            Some(Ok(s)) => Some(s),
        };
        BumperPipeline::new(urdf, floating_base != 0, config)
    });
    match made {
        Ok(p) => {
            // SAFETY: the caller's contract on `err` (nothing to report).
            unsafe { write_err(err, err_len, "") };
            Box::into_raw(Box::new(p))
        }
        Err(msg) => {
            // SAFETY: the caller's contract on `err`.
            unsafe { write_err(err, err_len, &msg) };
            std::ptr::null_mut()
        }
    }
}

/// `bumper_pipeline_free` (bumper.h).
///
/// # Safety
/// `p` is NULL or a pointer from [`bumper_pipeline_new`] not freed before; it is invalid after.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn bumper_pipeline_free(p: *mut BumperPipeline) {
    if !p.is_null() {
        // SAFETY: from Box::into_raw in bumper_pipeline_new, freed once by the contract.
        drop(unsafe { Box::from_raw(p) });
    }
}

/// The pipeline behind a C pointer, or None for NULL.
///
/// # Safety
/// `p` is NULL or a live pointer from [`bumper_pipeline_new`].
unsafe fn get<'a>(p: *const BumperPipeline) -> Option<&'a BumperPipeline> {
    // SAFETY: the caller's contract.
    unsafe { p.as_ref() }
}

macro_rules! size_getter {
    ($(#[$doc:meta])* $name:ident, $get:expr) => {
        $(#[$doc])*
        ///
        /// # Safety
        /// `p` is NULL or a live pointer from [`bumper_pipeline_new`].
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn $name(p: *const BumperPipeline) -> usize {
            // SAFETY: the caller's contract.
            unsafe { get(p) }.map_or(0, $get)
        }
    };
}

size_getter!(
    /// `bumper_pipeline_nq`: configuration size.
    bumper_pipeline_nq,
    |p: &BumperPipeline| p.pipe.model().nq
);
size_getter!(
    /// `bumper_pipeline_nv`: velocity size.
    bumper_pipeline_nv,
    |p: &BumperPipeline| p.pipe.model().nv
);
size_getter!(
    /// `bumper_pipeline_feet`: configured feet (contact flags per tick).
    bumper_pipeline_feet,
    |p: &BumperPipeline| p.contact.len()
);
size_getter!(
    /// `bumper_pipeline_hypotheses`: outputs per tick.
    bumper_pipeline_hypotheses,
    |p: &BumperPipeline| p.hyp_names.len()
);
size_getter!(
    /// `bumper_pipeline_bodies`: isolation body groups.
    bumper_pipeline_bodies,
    |p: &BumperPipeline| p.body_names.len()
);

/// `bumper_pipeline_ts`: the sampling time T_s (s), 0 for NULL.
///
/// # Safety
/// `p` is NULL or a live pointer from [`bumper_pipeline_new`].
#[unsafe(no_mangle)]
pub unsafe extern "C" fn bumper_pipeline_ts(p: *const BumperPipeline) -> f64 {
    // SAFETY: the caller's contract.
    unsafe { get(p) }.map_or(0.0, |p| p.pipe.ts())
}

/// `bumper_pipeline_body_name`: body group `i`'s name, NULL out of range.
///
/// # Safety
/// `p` is NULL or a live pointer from [`bumper_pipeline_new`]; the name lives as long as `p`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn bumper_pipeline_body_name(p: *const BumperPipeline, i: usize) -> *const c_char {
    // SAFETY: the caller's contract.
    unsafe { get(p) }.and_then(|p| p.body_names.get(i)).map_or(std::ptr::null(), |s| s.as_ptr())
}

/// `bumper_pipeline_hypothesis_name`: hypothesis `i`'s name, NULL out of range.
///
/// # Safety
/// As [`bumper_pipeline_body_name`].
#[unsafe(no_mangle)]
pub unsafe extern "C" fn bumper_pipeline_hypothesis_name(p: *const BumperPipeline, i: usize) -> *const c_char {
    // SAFETY: the caller's contract.
    unsafe { get(p) }.and_then(|p| p.hyp_names.get(i)).map_or(std::ptr::null(), |s| s.as_ptr())
}

/// Index of joint `joint` by `f` (q or v), -1 when unknown or an argument is NULL.
///
/// # Safety
/// `p` NULL or live; `joint` NULL or a NUL-terminated string.
unsafe fn index_of(p: *const BumperPipeline, joint: *const c_char, f: impl Fn(&Model, &str) -> Option<usize>) -> i64 {
    // SAFETY: the caller's contract.
    let (Some(p), Some(Ok(name))) = (unsafe { get(p) }, unsafe { c_str(joint) }) else {
        return -1;
    };
    f(p.pipe.model(), name).and_then(|i| i64::try_from(i).ok()).unwrap_or(-1)
}

/// `bumper_pipeline_q_index`: index into q of a 1-DoF joint, -1 when unknown.
///
/// # Safety
/// `p` NULL or a live pointer from [`bumper_pipeline_new`]; `joint` NULL or NUL-terminated.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn bumper_pipeline_q_index(p: *const BumperPipeline, joint: *const c_char) -> i64 {
    // SAFETY: forwarded contract.
    unsafe {
        index_of(p, joint, |m, n| {
            m.joint_id(n).map(|j| &m.joints[j]).filter(|j| j.nv == 1 && j.nq == 1).map(|j| j.idx_q)
        })
    }
}

/// `bumper_pipeline_v_index`: index into v of a 1-DoF joint or a `base.*` entry, -1 when
/// unknown.
///
/// # Safety
/// As [`bumper_pipeline_q_index`].
#[unsafe(no_mangle)]
pub unsafe extern "C" fn bumper_pipeline_v_index(p: *const BumperPipeline, joint: *const c_char) -> i64 {
    // SAFETY: forwarded contract.
    unsafe { index_of(p, joint, |m, n| m.dof_index(n)) }
}

/// `bumper_pipeline_step` (bumper.h): the number of hypotheses, or a negative code.
///
/// # Safety
/// `p` NULL or a live pointer from [`bumper_pipeline_new`], used by no other thread now; `input`
/// NULL or valid, its arrays valid for their lengths (`ft`: 6 values); `out` NULL or `n_out`
/// writable outputs.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn bumper_pipeline_step(
    p: *mut BumperPipeline,
    input: *const BumperTickInput,
    out: *mut BumperHypothesisOutput,
    n_out: usize,
) -> c_int {
    // SAFETY: the caller's contract on `p` and `input`.
    let (Some(p), Some(i)) = (unsafe { p.as_mut() }, unsafe { input.as_ref() }) else {
        return BUMPER_ERR_NULL;
    };
    // SAFETY: the caller's contract on the arrays and on `out`.
    let (Some(t), Some(out)) = (unsafe { slice_input(i) }, unsafe { slice_mut(out, n_out) }) else {
        return BUMPER_ERR_NULL;
    };
    guard(BUMPER_ERR_INTERNAL, || p.step(&t, out))
}

/// C's tick input as slices; None when an array is NULL with a non-zero length.
///
/// # Safety
/// The arrays of `i` valid for their lengths (`ft`: NULL or 6 values), for `'a`.
unsafe fn slice_input<'a>(i: &'a BumperTickInput) -> Option<SliceInput<'a>> {
    // SAFETY: the caller's contract on the arrays.
    let slices = unsafe {
        (slice(i.q, i.nq), slice(i.v, i.nv), slice(i.tau, i.ntau), slice(i.vdes, i.nvdes), slice(i.contact, i.ncontact))
    };
    let (Some(q), Some(v), Some(tau), Some(vdes), Some(contact)) = slices else {
        return None;
    };
    // SAFETY: a non-NULL `ft` points to 6 values by the contract.
    let ft = unsafe { i.ft.cast::<[f64; 6]>().as_ref() };
    Some(SliceInput { t: i.t, q, v, tau, vdes, contact, ft, mode: i.mode, gap: i.gap != 0 })
}

/// `bumper_pipeline_warm_up` (bumper.h): 0, or a negative code.
///
/// # Safety
/// `p` NULL or a live pointer from [`bumper_pipeline_new`], used by no other thread now; `input`
/// NULL or valid, its arrays valid for their lengths (`ft`: 6 values).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn bumper_pipeline_warm_up(p: *mut BumperPipeline, input: *const BumperTickInput) -> c_int {
    // SAFETY: the caller's contract on `p` and `input`.
    let (Some(p), Some(i)) = (unsafe { p.as_mut() }, unsafe { input.as_ref() }) else {
        return BUMPER_ERR_NULL;
    };
    // SAFETY: the caller's contract on the arrays.
    let Some(t) = (unsafe { slice_input(i) }) else {
        return BUMPER_ERR_NULL;
    };
    guard(BUMPER_ERR_INTERNAL, || p.warm_up(&t))
}

/// A mutable slice from C's (pointer, length); None for NULL with a non-zero length.
///
/// # Safety
/// A non-NULL `ptr` must point to `len` writable `T`, not aliased, valid for `'a`.
unsafe fn slice_mut<'a, T>(ptr: *mut T, len: usize) -> Option<&'a mut [T]> {
    if len == 0 {
        return Some(&mut []);
    }
    if ptr.is_null() {
        return None;
    }
    // SAFETY: non-NULL, and the caller guarantees `len` writable, unaliased elements for 'a.
    Some(unsafe { std::slice::from_raw_parts_mut(ptr, len) })
}

/// An event into `out`: 1 if `e` is some, else 0; `BUMPER_ERR_NULL` for a NULL `out`.
///
/// # Safety
/// `out` NULL or writable.
unsafe fn put_event(e: Option<CollisionEvent>, out: *mut BumperEvent) -> c_int {
    // SAFETY: the caller's contract.
    let Some(out) = (unsafe { out.as_mut() }) else {
        return BUMPER_ERR_NULL;
    };
    match e {
        Some(e) => {
            *out = (&e).into();
            1
        }
        None => 0,
    }
}

/// An event taken from the pipeline by `take` into `out` ([`put_event`]), after the NULL checks.
///
/// # Safety
/// `p` NULL or live and not used by another thread now; `out` NULL or writable.
unsafe fn take_into(
    p: *mut BumperPipeline,
    out: *mut BumperEvent,
    take: impl FnOnce(&mut Pipeline) -> Option<CollisionEvent>,
) -> c_int {
    // SAFETY: the caller's contract.
    let Some(p) = (unsafe { p.as_mut() }) else {
        return BUMPER_ERR_NULL;
    };
    if out.is_null() {
        return BUMPER_ERR_NULL;
    }
    // SAFETY: `out` is non-NULL and writable by the contract.
    guard(BUMPER_ERR_INTERNAL, || unsafe { put_event(take(&mut p.pipe), out) })
}

/// `bumper_pipeline_take_start` (bumper.h).
///
/// # Safety
/// `p` NULL or live and not used by another thread now; `out` NULL or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn bumper_pipeline_take_start(p: *mut BumperPipeline, out: *mut BumperEvent) -> c_int {
    // SAFETY: forwarded contract.
    unsafe { take_into(p, out, Pipeline::take_start) }
}

/// `bumper_pipeline_take_event` (bumper.h).
///
/// # Safety
/// As [`bumper_pipeline_take_start`].
#[unsafe(no_mangle)]
pub unsafe extern "C" fn bumper_pipeline_take_event(p: *mut BumperPipeline, out: *mut BumperEvent) -> c_int {
    // SAFETY: forwarded contract.
    unsafe { take_into(p, out, Pipeline::take_event) }
}

/// `bumper_pipeline_ongoing` (bumper.h).
///
/// # Safety
/// `p` NULL or live; `out` NULL or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn bumper_pipeline_ongoing(p: *const BumperPipeline, out: *mut BumperEvent) -> c_int {
    // SAFETY: the caller's contract.
    let Some(p) = (unsafe { get(p) }) else {
        return BUMPER_ERR_NULL;
    };
    // SAFETY: as above.
    unsafe { put_event(p.pipe.ongoing(), out) }
}

/// `bumper_pipeline_tau_ext` (bumper.h): the estimated external torques τ̂_ext of the last tick.
///
/// # Safety
/// `p` NULL or live; `out` NULL or `n` writable doubles.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn bumper_pipeline_tau_ext(p: *const BumperPipeline, out: *mut f64, n: usize) -> c_int {
    // SAFETY: the caller's contract.
    let (Some(p), Some(out)) = (unsafe { get(p) }, unsafe { slice_mut(out, n) }) else {
        return BUMPER_ERR_NULL;
    };
    let tau = p.pipe.tau_ext();
    if n != tau.len() {
        return BUMPER_ERR_LENGTH;
    }
    out.copy_from_slice(tau.as_slice());
    BUMPER_OK
}

/// `bumper_pipeline_contact_set` (bumper.h): the contact set the last used tick's wrench
/// estimate took (`Pipeline::contact_set`), one byte (0 or 1) per configured foot.
///
/// # Safety
/// `p` NULL or live; `out` NULL or `n` writable bytes.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn bumper_pipeline_contact_set(p: *const BumperPipeline, out: *mut u8, n: usize) -> c_int {
    // SAFETY: the caller's contract.
    let (Some(p), Some(out)) = (unsafe { get(p) }, unsafe { slice_mut(out, n) }) else {
        return BUMPER_ERR_NULL;
    };
    let set = p.pipe.contact_set();
    if n != set.len() {
        return BUMPER_ERR_LENGTH;
    }
    for (o, &c) in out.iter_mut().zip(set) {
        *o = u8::from(c);
    }
    BUMPER_OK
}

/// `bumper_pipeline_isolated_body` (bumper.h): the isolated body group while in collision, -1
/// otherwise or for NULL.
///
/// # Safety
/// `p` NULL or a live pointer from [`bumper_pipeline_new`].
#[unsafe(no_mangle)]
pub unsafe extern "C" fn bumper_pipeline_isolated_body(p: *const BumperPipeline) -> i64 {
    // SAFETY: the caller's contract.
    unsafe { get(p) }.and_then(|p| p.pipe.isolated_body()).and_then(|b| i64::try_from(b).ok()).unwrap_or(-1)
}

/// `bumper_pipeline_mode` (bumper.h): the last tick's mode, -1 for NULL.
///
/// # Safety
/// `p` NULL or a live pointer from [`bumper_pipeline_new`].
#[unsafe(no_mangle)]
pub unsafe extern "C" fn bumper_pipeline_mode(p: *const BumperPipeline) -> c_int {
    // SAFETY: the caller's contract.
    unsafe { get(p) }.map_or(-1, |p| match p.pipe.mode() {
        Mode::Stance => BUMPER_MODE_STANCE,
        Mode::ArmMotion => BUMPER_MODE_ARM_MOTION,
        Mode::Trot => BUMPER_MODE_TROT,
    })
}

/// `bumper_pipeline_status` (bumper.h): the last tick's `BUMPER_STATUS_*`, and the count of
/// unused ticks in a row into `unused_ticks` when it is not NULL.
///
/// # Safety
/// `p` NULL or live; `unused_ticks` NULL or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn bumper_pipeline_status(p: *const BumperPipeline, unused_ticks: *mut u64) -> c_int {
    // SAFETY: the caller's contract.
    let Some(p) = (unsafe { get(p) }) else {
        return BUMPER_ERR_NULL;
    };
    // SAFETY: the caller's contract.
    if let Some(u) = unsafe { unused_ticks.as_mut() } {
        *u = p.pipe.unused_ticks();
    }
    match p.pipe.status() {
        TickStatus::NotStarted => BUMPER_STATUS_NOT_STARTED,
        TickStatus::Armed => BUMPER_STATUS_ARMED,
        TickStatus::WarmingUp => BUMPER_STATUS_WARMING_UP,
        TickStatus::Bridged => BUMPER_STATUS_BRIDGED,
        TickStatus::Reanchored => BUMPER_STATUS_REANCHORED,
        TickStatus::SkippedTime => BUMPER_STATUS_SKIPPED_TIME,
        TickStatus::Duplicate => BUMPER_STATUS_DUPLICATE,
        TickStatus::SkippedInput => BUMPER_STATUS_SKIPPED_INPUT,
    }
}

/// `bumper_pipeline_stats` (bumper.h).
///
/// # Safety
/// `p` NULL or live; `out` NULL or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn bumper_pipeline_stats(p: *const BumperPipeline, out: *mut BumperStats) -> c_int {
    // SAFETY: the caller's contract.
    let (Some(p), Some(out)) = (unsafe { get(p) }, unsafe { out.as_mut() }) else {
        return BUMPER_ERR_NULL;
    };
    *out = p.pipe.stats();
    BUMPER_OK
}
