//! The CSV log reader (format: docs/log-format.md).
//!
//! [`LogReader`] maps the columns of a log to a [`Model`]'s joints by name once, at open, and then
//! yields one [`Sample`] per row into a caller-owned buffer ([`LogReader::next_into`]): no
//! allocation per row after the first rows have sized the string buffers. A `.gz` file is
//! decompressed on the fly (streaming: a 1-hour log is never loaded whole).
//!
//! Sensor dropouts (NaN/Inf or empty data fields) and gaps in `t` are passed on *flagged*
//! ([`Sample::flags`]) and counted ([`ReadStats`]); with [`ReadOptions::strict`] they are errors.

use crate::columns::{ColumnMap, VelocityFrame};
use crate::rows::Rows;
use bumper_dynamics::spatial::rotation_from_xyzw;
use bumper_dynamics::{JointKind, Model, RootJoint};
use flate2::read::MultiGzDecoder;
use nalgebra::Vector3;
use std::fs::File;
use std::io::{BufRead, BufReader, Read, Seek, SeekFrom};
use std::path::Path;
use std::sync::Arc;
use thiserror::Error;

/// How far from 1 the norm of a logged base quaternion may be and still be normalised.
pub const QUATERNION_TOLERANCE: f64 = 1e-2;
/// A tick is a gap when its interval exceeds this many nominal intervals.
pub const GAP_FACTOR: f64 = 1.5;

/// A log could not be read.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum LogError {
    /// The file could not be opened or read (a truncated gzip file ends up here too).
    #[error("{file}: {message}")]
    Io {
        /// File.
        file: String,
        /// What failed (with the line when known).
        message: String,
    },
    /// The header lacks a required column.
    #[error("{file}: line 1: missing column '{column}' ({why})")]
    MissingColumn {
        /// File.
        file: String,
        /// Column name.
        column: String,
        /// Why it is required.
        why: &'static str,
    },
    /// The header is one field holding another separator: the log is not comma-separated.
    #[error(
        "{file}: line 1: the header's fields are separated by {separator}, not commas: bumper reads comma-separated logs (docs/log-format.md)"
    )]
    NotCommaSeparated {
        /// File.
        file: String,
        /// The separator found (`';'`, `tabs`, `'|'`).
        separator: &'static str,
    },
    /// A header names a joint or frame the model does not have.
    #[error("{file}: line 1: column '{column}': {what}")]
    UnknownColumn {
        /// File.
        file: String,
        /// Column.
        column: String,
        /// What is wrong.
        what: String,
    },
    /// A row with more or fewer fields than the header.
    #[error("{file}: line {line}: {found} fields, the header has {expected}")]
    Ragged {
        /// File.
        file: String,
        /// Line (1-based, header = 1).
        line: u64,
        /// Header width.
        expected: usize,
        /// Fields found.
        found: usize,
    },
    /// A field that is not a number (nor a NaN/Inf spelling).
    #[error("{file}: line {line}, column '{column}': \"{value}\" is not a number")]
    NotANumber {
        /// File.
        file: String,
        /// Line.
        line: u64,
        /// Column.
        column: String,
        /// Text found.
        value: String,
    },
    /// `t` does not increase, or is not finite.
    #[error("{file}: line {line}, column 't': {message}")]
    Time {
        /// File.
        file: String,
        /// Line.
        line: u64,
        /// What is wrong.
        message: String,
    },
    /// A base quaternion far from unit.
    #[error("{file}: line {line}, columns base.q*: quaternion ({x}, {y}, {z}, {w}) has norm {norm}, expected 1")]
    Quaternion {
        /// File.
        file: String,
        /// Line.
        line: u64,
        /// Components.
        x: f64,
        /// Components.
        y: f64,
        /// Components.
        z: f64,
        /// Components.
        w: f64,
        /// Norm.
        norm: f64,
    },
    /// With `strict`: a dropout or gap.
    #[error("{file}: line {line}, column '{column}': {message} (--strict)")]
    Strict {
        /// File.
        file: String,
        /// Line.
        line: u64,
        /// Column.
        column: String,
        /// What.
        message: String,
    },
    /// A file without any data row.
    #[error("{file}: no data rows")]
    Empty {
        /// File.
        file: String,
    },
}

impl LogError {
    /// [`LogError::Io`] of `file` for an I/O error while opening or reading it.
    fn io(file: &str) -> impl Fn(std::io::Error) -> LogError + Copy + '_ {
        move |e| LogError::Io { file: file.into(), message: e.to_string() }
    }
}

/// The command-line spelling of standard input as a log (`bumper run -`).
pub const STDIN_ARG: &str = "-";
/// Standard input's name as a log, in messages and outputs (its per-tick file:
/// `stdin.timeseries.csv`).
pub const STDIN_NAME: &str = "stdin";

/// Options of the reader.
#[derive(Clone, Debug, Default)]
pub struct ReadOptions {
    /// Refuse dropouts and time gaps instead of flagging them.
    pub strict: bool,
    /// Decompress a gzip log on a thread of its own ([`crate::prefetch::Prefetch`]): the same
    /// rows, one more core.
    pub read_ahead: bool,
    /// Decompress a gzip file as it is read (memory bounded by the reader's buffers) even when
    /// it is small enough to be decoded whole ([`crate::inflate::WHOLE_LIMIT`]): the same rows.
    pub stream: bool,
    /// The log's column names and conventions ([`crate::columns::LogColumns::map_for`], the `[log]` section of
    /// a configuration file); `None`: bumper's own format.
    pub columns: Option<Arc<ColumnMap>>,
}

/// The operating mode of a tick (`mode` column).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Mode {
    /// No `mode` column, or an empty field.
    #[default]
    Unknown,
    /// Standing still.
    Stance,
    /// Standing, the arm moving.
    ArmMotion,
    /// Trotting.
    Trot,
}

impl Mode {
    /// The log spelling.
    pub fn as_str(self) -> &'static str {
        match self {
            Mode::Unknown => "",
            Mode::Stance => "stance",
            Mode::ArmMotion => "arm_motion",
            Mode::Trot => "trot",
        }
    }
}

/// Per-tick flags.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SampleFlags {
    /// Some data field was NaN/Inf/empty (a dropout): the pipeline skips this tick.
    pub nonfinite: bool,
    /// The interval to the previous tick exceeds [`GAP_FACTOR`] nominal intervals.
    pub gap: bool,
    /// The base quaternion's norm was off by more than 1e-6 (it is always normalised).
    pub quaternion_normalised: bool,
}

/// Ground truth of one tick (never read by estimators).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct GroundTruth {
    /// Collision force on the robot, world frame (N); NaN when the log has no `gt.f*`.
    pub force: [f64; 3],
    /// Contact point, world (m).
    pub point: [f64; 3],
    /// Link hit ("" when none).
    pub link: String,
    /// Label ("" when none).
    pub label: String,
}

/// One tick of a log, in the model's conventions.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Sample {
    /// Time (s).
    pub t: f64,
    /// Configuration (nq): base position, quaternion (x, y, z, w), joints.
    pub q: Vec<f64>,
    /// Velocity (nv): base linear and angular in the base frame, joints.
    pub v: Vec<f64>,
    /// Measured joint torques mapped to velocity entries (nv): `Sᵀ τ_m` (zeros on the base).
    pub tau: Vec<f64>,
    /// Desired joint velocities (nv, zeros where the log has none); `has_vdes` tells.
    pub vdes: Vec<f64>,
    /// True when the log has `vdes.*` columns.
    pub has_vdes: bool,
    /// Stance flag per contact frame listed by [`LogReader::contact_frames`] (all true when absent).
    pub contact: Vec<bool>,
    /// Mode.
    pub mode: Mode,
    /// Raw F/T wrench `[fx, fy, fz, mx, my, mz]` (sensor frame), when the log has it.
    pub ft: Option<[f64; 6]>,
    /// Ground truth, when the log has it.
    pub gt: Option<GroundTruth>,
    /// Flags.
    pub flags: SampleFlags,
    /// 1-based line in the file.
    pub line: u64,
}

/// Counts over the rows read so far.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ReadStats {
    /// Rows read.
    pub rows: u64,
    /// Rows with a dropout.
    pub nonfinite_rows: u64,
    /// Rows after a time gap.
    pub gaps: u64,
    /// Rows whose quaternion was normalised.
    pub normalised_quaternions: u64,
}

#[derive(Clone, Debug)]
struct Columns {
    t: usize,
    base: Option<[usize; 13]>,
    /// (column of q, v, tau, vdes) per joint, with the joint's idx_q / idx_v.
    joints: Vec<JointCols>,
    contact: Vec<(usize, String)>,
    mode: Option<usize>,
    ft: Option<[usize; 6]>,
    gt_f: Option<[usize; 3]>,
    gt_p: Option<[usize; 3]>,
    gt_link: Option<usize>,
    gt_label: Option<usize>,
    names: Vec<String>,
    /// Columns read as numbers with dropout semantics.
    data_cols: Vec<usize>,
    /// Per column: read as a number (data, contact, F/T, ground-truth force and point), each
    /// parsed once per row.
    numeric: Vec<bool>,
}

#[derive(Clone, Debug)]
struct JointCols {
    q: usize,
    v: usize,
    tau: usize,
    vdes: Option<usize>,
    idx_q: usize,
    idx_v: usize,
    /// Model units per log unit of q, v and vdes (π/180 for a revolute joint logged in degrees).
    scale: f64,
}

/// `why` of a missing required column, with where a log's other column names are described.
macro_rules! required {
    ($why:literal) => {
        concat!($why, "; a log with other column names needs [log] in the configuration (docs/log-format.md)")
    };
}

fn map_columns(headers: &csv::StringRecord, model: &Model, map: &ColumnMap, file: &str) -> Result<Columns, LogError> {
    let names: Vec<String> = headers.iter().map(|h| h.trim().to_string()).collect();
    let find = |n: &str| names.iter().position(|h| h == n);
    let missing = |c: &str, why: &'static str| LogError::MissingColumn { file: file.into(), column: c.into(), why };
    let t = find(&map.time).ok_or_else(|| missing(&map.time, required!("time is required")))?;
    let base = if model.root == RootJoint::Floating {
        let mut idx = [0; 13];
        for (k, n) in map.base.iter().enumerate() {
            idx[k] = find(n).ok_or_else(|| missing(n, required!("the model has a floating base")))?;
        }
        Some(idx)
    } else {
        None
    };
    // Every column of a joint template's shape must be a column of an actuated joint of the
    // model (a typo in a joint's name is not an extra column).
    let actuated = || model.joints.iter().filter(|j| j.nv == 1);
    let expected: std::collections::HashSet<String> =
        actuated().flat_map(|j| (0..4).map(|w| map.joint_column(w, &j.name))).collect();
    for n in &names {
        for template in &map.joint {
            if let Some(j) = template.name_in(n)
                && template.claims()
                && !expected.contains(n)
            {
                return Err(LogError::UnknownColumn {
                    file: file.into(),
                    column: n.clone(),
                    what: format!("the URDF has no actuated joint '{j}'"),
                });
            }
        }
    }
    let mut joints = Vec::new();
    for j in actuated() {
        let name = |which: usize| map.joint_column(which, &j.name);
        let req = |which: usize| {
            let c = name(which);
            find(&c).ok_or_else(|| missing(&c, required!("every URDF joint needs its position, velocity and torque")))
        };
        joints.push(JointCols {
            q: req(0)?,
            v: req(1)?,
            tau: req(2)?,
            vdes: find(&name(3)),
            idx_q: j.idx_q,
            idx_v: j.idx_v,
            scale: if matches!(j.kind, JointKind::Revolute { .. }) { map.angle_scale } else { 1.0 },
        });
    }
    let mut contact = Vec::new();
    for (i, n) in names.iter().enumerate() {
        if let Some(f) = map.contact.name_in(n) {
            if model.frame_id(f).is_none() {
                if !map.contact.claims() {
                    continue;
                }
                return Err(LogError::UnknownColumn {
                    file: file.into(),
                    column: n.clone(),
                    what: format!("the URDF has no frame '{f}'"),
                });
            }
            contact.push((i, f.to_string()));
        }
    }
    let group = |cols: &[&str]| -> Result<Option<Vec<usize>>, LogError> {
        let found: Vec<Option<usize>> = cols.iter().map(|c| find(c)).collect();
        if found.iter().all(Option::is_none) {
            return Ok(None);
        }
        for (c, f) in cols.iter().zip(&found) {
            if f.is_none() {
                return Err(missing(c, "its group of columns is only partly present"));
            }
        }
        Ok(Some(found.into_iter().flatten().collect()))
    };
    let ft_names: Vec<&str> = map.ft.iter().map(String::as_str).collect();
    let ft = group(&ft_names)?.map(|v| [v[0], v[1], v[2], v[3], v[4], v[5]]);
    let gt_f = group(&["gt.fx", "gt.fy", "gt.fz"])?.map(|v| [v[0], v[1], v[2]]);
    let gt_p = group(&["gt.px", "gt.py", "gt.pz"])?.map(|v| [v[0], v[1], v[2]]);
    let mut cols = Columns {
        t,
        base,
        joints,
        contact,
        mode: find(&map.mode),
        ft,
        gt_f,
        gt_p,
        gt_link: find("gt.link"),
        gt_label: find("gt.label"),
        names,
        numeric: Vec::new(),
        data_cols: Vec::new(),
    };
    cols.index();
    Ok(cols)
}

impl Columns {
    /// The columns parsed per row (`numeric`) and those with dropout semantics (`data_cols`)
    /// from the columns mapped.
    fn index(&mut self) {
        self.data_cols = vec![self.t];
        self.data_cols.extend(self.base.into_iter().flatten());
        for j in &self.joints {
            self.data_cols.extend([j.q, j.v, j.tau]);
            self.data_cols.extend(j.vdes);
        }
        self.numeric = vec![false; self.names.len()];
        let others = self.contact.iter().map(|(c, _)| *c).chain(self.ft.into_iter().flatten());
        let gt = self.gt_f.into_iter().flatten().chain(self.gt_p.into_iter().flatten());
        for c in self.data_cols.iter().copied().chain(others).chain(gt) {
            if let Some(m) = self.numeric.get_mut(c) {
                *m = true;
            }
        }
    }
}

/// Optional column groups a consumer of a [`LogReader`] reads ([`LogReader::select`]); the others
/// are treated as extra columns: not parsed, not validated, and a dropout in them does not flag
/// the tick.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Wanted {
    /// `vdes.*` (the velocity-based threshold, and the mode rule of a log without `mode`).
    pub vdes: bool,
    /// `ft.*` (the F/T sensor path).
    pub ft: bool,
    /// `gt.px gt.py gt.pz` (the ground-truth contact point).
    pub gt_point: bool,
}

/// Streaming reader of one log for one model.
pub struct LogReader {
    rows: Rows,
    file: String,
    cols: Columns,
    map: Arc<ColumnMap>,
    opts: ReadOptions,
    last_t: Option<f64>,
    nominal_dt: f64,
    intervals_seen: u32,
    stats: ReadStats,
    width: usize,
    /// This row's numbers by column (the columns of `cols.numeric`).
    vals: Vec<f64>,
    /// This row's numeric fields for the general parser ([`Rows::split_parse`]).
    slow: Vec<usize>,
}

/// A data field: a decimal number, a NaN/Inf spelling, or empty (a dropout, NaN). Plain decimals
/// of at most 19 digits whose significand fits 53 bits and whose power of ten is within ±22 (what
/// loggers write) take Clinger's fast path, exact because both factors are exact doubles and one
/// multiplication or division rounds once; everything else goes to fast-float2 (Eisel–Lemire,
/// exact like `str::parse`).
pub fn parse_number(field: &[u8]) -> Option<f64> {
    let s = field.trim_ascii();
    if s.is_empty() {
        return Some(f64::NAN);
    }
    if let Some(x) = parse_plain_decimal(s) {
        return Some(x);
    }
    fast_float2::parse::<f64, _>(s).ok()
}

/// Exact powers of ten representable as doubles.
pub(crate) const POW10: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16, 1e17, 1e18, 1e19, 1e20,
    1e21, 1e22,
];

/// Appends the run of ASCII digits starting at `s[i]` to `mant` (wrapping: the caller checks
/// `digits`) and returns the index after it. Up to eight digits per step from one 64-bit load
/// ([`leading_digits`], [`digits_value`]); the last seven bytes of a slice one at a time (a row
/// of the log reader has eight bytes of padding, so its fields never get there).
#[inline]
fn digit_run(s: &[u8], mut i: usize, mant: &mut u64, digits: &mut u32) -> usize {
    while let Some(chunk) = s.get(i..i + 8) {
        let Ok(w) = <[u8; 8]>::try_from(chunk) else {
            break;
        };
        let v = u64::from_le_bytes(w);
        let len = leading_digits(v);
        if len == 0 {
            return i;
        }
        *mant = mant.wrapping_mul(POW10U[len]).wrapping_add(digits_value(v, len));
        *digits += len as u32;
        i += len;
        if len < 8 {
            return i;
        }
    }
    while let Some(&c) = s.get(i) {
        if !c.is_ascii_digit() {
            break;
        }
        *mant = mant.wrapping_mul(10).wrapping_add(u64::from(c - b'0'));
        *digits += 1;
        i += 1;
    }
    i
}

/// `10^k` for k = 0..=8.
const POW10U: [u64; 9] = [1, 10, 100, 1_000, 10_000, 100_000, 1_000_000, 10_000_000, 100_000_000];

/// How many of the eight bytes of `v` (first byte lowest) are ASCII digits before the first that
/// is not (0..=8), without a branch: a byte is a digit when its high nibble is 3 and stays 3
/// after adding 6. The addition carries out of a byte only for bytes 0xFA..0xFF, which are not
/// digits, and a carry only reaches the bytes after it, so the first non-digit is found exactly.
#[inline]
fn leading_digits(v: u64) -> usize {
    const HI: u64 = 0xF0F0_F0F0_F0F0_F0F0;
    const ZEROS: u64 = 0x3030_3030_3030_3030;
    const LOW7: u64 = 0x7F7F_7F7F_7F7F_7F7F;
    // Non-zero bytes: not a digit.
    let z = ((v & HI) ^ ZEROS) | ((v.wrapping_add(0x0606_0606_0606_0606) & HI) ^ ZEROS);
    // High bit of every non-zero byte (no carry between bytes: at most 0x7F + 0x7F).
    let t = (((z & LOW7).wrapping_add(LOW7)) | z) & !LOW7;
    (t.trailing_zeros() / 8) as usize
}

/// The value of the first `len` (1..=8) bytes of `v`, ASCII digits, as a decimal number: the
/// digits moved to the top of the word (leading zeros below them) and combined pairwise by
/// three multiply-shift steps.
#[inline]
fn digits_value(v: u64, len: usize) -> u64 {
    const ZEROS: u64 = 0x3030_3030_3030_3030;
    // A borrow of the subtraction starts at a byte below '0', after the digits: it only reaches
    // bytes that the shift drops.
    let v = v.wrapping_sub(ZEROS) << (8 * (8 - len.clamp(1, 8)));
    let v = v.wrapping_mul(10).wrapping_add(v >> 8);
    const MASK: u64 = 0x0000_00FF_0000_00FF;
    (v & MASK).wrapping_mul(100 + (1_000_000 << 32)).wrapping_add(((v >> 16) & MASK).wrapping_mul(1 + (10_000 << 32)))
        >> 32
}

/// `[+-]digits[.digits][(e|E)[+-]digits]` on Clinger's fast path, or None (not that shape, or
/// outside the exact range: the caller falls back to the general parser).
#[inline]
fn parse_plain_decimal(s: &[u8]) -> Option<f64> {
    match parse_prefix(s, 0) {
        Some((x, end)) if end == s.len() => Some(x),
        _ => None,
    }
}

/// [`parse_plain_decimal`] of the number that starts at `s[i0]`, wherever it ends: the value and
/// the index after it (the caller checks what follows).
#[inline]
pub(crate) fn parse_prefix(s: &[u8], i0: usize) -> Option<(f64, usize)> {
    // Signs, the power of ten and its direction are data, not branches (a logged signal's sign
    // is a coin flip for the branch predictor).
    let c = *s.get(i0)?;
    let neg = c == b'-';
    let mut i = i0 + usize::from(neg | (c == b'+'));
    let mut mant: u64 = 0;
    let mut digits = 0u32;
    let int_start = i;
    i = digit_run(s, i, &mut mant, &mut digits);
    let mut any = i > int_start;
    let mut exp10: i32 = 0;
    if s.get(i) == Some(&b'.') {
        i += 1;
        let frac_start = i;
        i = digit_run(s, i, &mut mant, &mut digits);
        exp10 -= (i - frac_start) as i32;
        any |= i > frac_start;
    }
    if !any || digits > 19 {
        return None;
    }
    if let Some(b'e' | b'E') = s.get(i) {
        i += 1;
        let eneg = match s.get(i) {
            Some(b'-') => {
                i += 1;
                true
            }
            Some(b'+') => {
                i += 1;
                false
            }
            _ => false,
        };
        let e_start = i;
        let mut e: i32 = 0;
        while let Some(&c) = s.get(i) {
            if !c.is_ascii_digit() || i - e_start >= 4 {
                break;
            }
            e = e * 10 + i32::from(c - b'0');
            i += 1;
        }
        if i == e_start {
            return None;
        }
        exp10 += if eneg { -e } else { e };
    }
    if mant > (1u64 << 53) {
        return None;
    }
    if !(-22..=22).contains(&exp10) {
        return None;
    }
    // m 10^e for e >= 0, m / 10^-e otherwise: one of the two factors is 1 (exact), the other
    // rounds once.
    let k = (exp10 + 22) as usize;
    let v = (mant as f64 * SCALE_UP[k]) / SCALE_DOWN[k];
    Some((f64::from_bits(v.to_bits() | (u64::from(neg) << 63)), i))
}

/// The eight bytes of `s` from `i` as a little-endian word, zero where `s` ends.
#[inline]
fn word_at(s: &[u8], i: usize) -> u64 {
    match s.get(i..i + 8).map(<[u8; 8]>::try_from) {
        Some(Ok(w)) => u64::from_le_bytes(w),
        _ => 0,
    }
}

/// The field `s[i0..end]` (its end known, from the row's commas) when it has the shape loggers
/// write, `[+-]d{0,8}[.d{0,16}]` with at least one digit and at most 19 in all, and its value is
/// on Clinger's fast path (significand at most 2^53): the same value as [`parse_prefix`], which
/// the caller asks when this returns None. Without a branch on the data: the integer part and
/// the two eight-byte halves of the fraction are each measured ([`leading_digits`]) and valued
/// ([`digits_value`]) whatever their lengths, and one comparison accepts the field, so the fields
/// of a row, their starts known, are parsed side by side by an out-of-order core.
#[inline]
pub(crate) fn parse_field(s: &[u8], i0: usize, end: usize) -> Option<f64> {
    let c = s.get(i0).copied().unwrap_or(0);
    let neg = c == b'-';
    let p = i0 + usize::from(neg | (c == b'+'));
    let w = word_at(s, p);
    let li = leading_digits(w);
    let q = p + li;
    let dot = s.get(q) == Some(&b'.');
    let f = q + usize::from(dot);
    let (wa, wb) = (word_at(s, f), word_at(s, f + 8));
    // No fraction without a dot; its second half only after eight digits in the first.
    let la = leading_digits(wa) & 0usize.wrapping_sub(usize::from(dot));
    let lb = leading_digits(wb) & 0usize.wrapping_sub(usize::from(la == 8));
    let value = |v: u64, len: usize| digits_value(v, len) & 0u64.wrapping_sub(u64::from(len != 0));
    let mant = (value(w, li).wrapping_mul(POW10U[la]).wrapping_add(value(wa, la)))
        .wrapping_mul(POW10U[lb])
        .wrapping_add(value(wb, lb));
    let digits = li + la + lb;
    let ok = (f + la + lb == end) & (1..=19).contains(&digits) & (mant <= 1u64 << 53);
    let v = mant as f64 / POW10[la + lb];
    ok.then(|| f64::from_bits(v.to_bits() | (u64::from(neg) << 63)))
}

/// `10^e` for e = -22..=22 at index e + 22 when e > 0, else 1.
const SCALE_UP: [f64; 45] = {
    let mut t = [1.0; 45];
    let mut e = 1;
    while e <= 22 {
        t[22 + e] = POW10[e];
        e += 1;
    }
    t
};

/// `10^-e` for e = -22..=22 at index e + 22 when e < 0, else 1.
const SCALE_DOWN: [f64; 45] = {
    let mut t = [1.0; 45];
    let mut e = 1;
    while e <= 22 {
        t[22 - e] = POW10[e];
        e += 1;
    }
    t
};

/// The first two bytes of every gzip member (RFC 1952): how a log is recognised as compressed.
const GZIP_MAGIC: [u8; 2] = [0x1f, 0x8b];

impl LogReader {
    /// Opens a log file (`.csv` or `.csv.gz`, by content: gzip magic bytes) for `model`. A gzip
    /// file that decompresses to at most [`crate::inflate::WHOLE_LIMIT`] bytes is decompressed
    /// whole, in memory, unless `opts.stream` asks for the streaming decoder or `opts.read_ahead`
    /// for it on a thread of its own; the rows and errors are the same either way.
    pub fn open(path: impl AsRef<Path>, model: &Model, opts: ReadOptions) -> Result<LogReader, LogError> {
        let path = path.as_ref();
        let file = path.display().to_string();
        let io = LogError::io(&file);
        let mut f = File::open(path).map_err(io)?;
        if !opts.read_ahead && !opts.stream {
            if let Some(bytes) = Self::whole_gzip(&mut f).map_err(io)? {
                return Self::from_bytes(bytes, &file, model, opts);
            }
            f.seek(SeekFrom::Start(0)).map_err(io)?;
        }
        Self::from_stream(Box::new(f), &file, model, opts)
    }

    /// The decompressed bytes of `f` when it is a gzip file that [`crate::inflate::gunzip_whole`]
    /// decodes within the limit; `None` otherwise (the file then streams from its start).
    fn whole_gzip(f: &mut File) -> std::io::Result<Option<Vec<u8>>> {
        let size = f.metadata()?.len();
        let mut magic = [0u8; 2];
        if size > crate::inflate::WHOLE_LIMIT as u64 || f.read_exact(&mut magic).is_err() || magic != GZIP_MAGIC {
            return Ok(None);
        }
        f.seek(SeekFrom::Start(0))?;
        let mut gz = crate::inflate::take_buffer();
        gz.reserve(usize::try_from(size).unwrap_or(0));
        f.read_to_end(&mut gz)?;
        let mut out = crate::inflate::take_buffer();
        let ok = crate::inflate::gunzip_whole_into(&gz, crate::inflate::WHOLE_LIMIT, &mut out);
        crate::inflate::recycle(gz);
        if ok {
            return Ok(Some(out));
        }
        crate::inflate::recycle(out);
        Ok(None)
    }

    /// Reads a log streamed on standard input, plain or gzip, named [`STDIN_NAME`]; without the
    /// read-ahead thread, which hands rows over 256 KiB at a time (a live stream would wait for
    /// them).
    pub fn stdin(model: &Model, opts: ReadOptions) -> Result<LogReader, LogError> {
        let opts = ReadOptions { read_ahead: false, ..opts };
        Self::from_stream(Box::new(std::io::stdin()), STDIN_NAME, model, opts)
    }

    /// Reads a log from a byte stream that may be gzip-compressed (by its magic bytes): a file,
    /// or standard input (`file` names it in messages).
    pub fn from_stream(
        inner: Box<dyn Read + Send>,
        file: &str,
        model: &Model,
        opts: ReadOptions,
    ) -> Result<LogReader, LogError> {
        let io = LogError::io(file);
        let mut b = BufReader::with_capacity(1 << 16, inner);
        let inner: Box<dyn Read + Send> = if b.fill_buf().map_err(io)?.starts_with(&GZIP_MAGIC) {
            let gz = Box::new(MultiGzDecoder::new(b));
            if opts.read_ahead { Box::new(crate::prefetch::Prefetch::new(gz).map_err(io)?) } else { gz }
        } else {
            Box::new(b)
        };
        Self::from_reader(inner, file, model, opts)
    }

    /// Reads a log from any byte stream (`file` names it in messages).
    pub fn from_reader(
        inner: Box<dyn Read + Send>,
        file: &str,
        model: &Model,
        opts: ReadOptions,
    ) -> Result<LogReader, LogError> {
        Self::with_rows(Rows::new(inner), file, model, opts)
    }

    /// Reads a log held in memory, uncompressed (`file` names it in messages): the rows are
    /// parsed where they lie, without the copy of a stream's buffer. The same rows and errors
    /// as [`LogReader::from_reader`] over the same bytes.
    pub fn from_bytes(bytes: Vec<u8>, file: &str, model: &Model, opts: ReadOptions) -> Result<LogReader, LogError> {
        Self::with_rows(Rows::from_bytes(bytes), file, model, opts)
    }

    fn with_rows(mut rows: Rows, file: &str, model: &Model, opts: ReadOptions) -> Result<LogReader, LogError> {
        let io = LogError::io(file);
        let mut headers = csv::StringRecord::new();
        if rows.next_row().map_err(io)? {
            rows.split();
            for i in 0..rows.len() {
                let f = rows.get(i).unwrap_or(b"");
                let name = std::str::from_utf8(f).map_err(|_| LogError::Io {
                    file: file.into(),
                    message: format!("line {}: header field {} is not UTF-8", rows.line(), i + 1),
                })?;
                // A UTF-8 byte order mark (spreadsheet exports write one) is not part of the
                // first column's name.
                headers.push_field(if i == 0 { name.strip_prefix('\u{feff}').unwrap_or(name) } else { name });
            }
        }
        if headers.is_empty() || (headers.len() == 1 && headers[0].trim().is_empty()) {
            return Err(LogError::Empty { file: file.into() });
        }
        if headers.len() == 1 {
            let seps = [(';', "';'"), ('\t', "tabs"), ('|', "'|'")];
            if let Some(&(_, separator)) = seps.iter().find(|(c, _)| headers[0].contains(*c)) {
                return Err(LogError::NotCommaSeparated { file: file.into(), separator });
            }
        }
        let map = match &opts.columns {
            Some(m) => Arc::clone(m),
            None => Arc::new(ColumnMap::bumper(model)),
        };
        let cols = map_columns(&headers, model, &map, file)?;
        Ok(LogReader {
            rows,
            file: file.into(),
            width: headers.len(),
            vals: vec![f64::NAN; headers.len()],
            slow: Vec::with_capacity(headers.len()),
            cols,
            map,
            opts,
            last_t: None,
            nominal_dt: f64::INFINITY,
            intervals_seen: 0,
            stats: ReadStats::default(),
        })
    }

    /// Reads only the optional column groups in `wanted` from now on (all of them until the
    /// first call; a group dropped is not read again): the others count as absent
    /// ([`Sample::has_vdes`], [`Sample::ft`], [`GroundTruth::point`] stays zero). Call before
    /// [`LogReader::new_sample`].
    pub fn select(&mut self, wanted: Wanted) {
        if !wanted.vdes {
            for j in &mut self.cols.joints {
                j.vdes = None;
            }
        }
        if !wanted.ft {
            self.cols.ft = None;
        }
        if !wanted.gt_point {
            self.cols.gt_p = None;
        }
        self.cols.index();
    }

    /// A sample sized for this reader's model and columns (reuse it for every row).
    pub fn new_sample(&self, model: &Model) -> Sample {
        Sample {
            q: model.neutral(),
            v: vec![0.0; model.nv],
            tau: vec![0.0; model.nv],
            vdes: vec![0.0; model.nv],
            has_vdes: self.cols.joints.iter().any(|j| j.vdes.is_some()),
            contact: vec![true; self.cols.contact.len()],
            ft: self.cols.ft.map(|_| [0.0; 6]),
            gt: (self.cols.gt_f.is_some() || self.cols.gt_link.is_some()).then(GroundTruth::default),
            ..Default::default()
        }
    }

    /// True when the header has all thirteen `base.*` columns of a floating base, whether or not
    /// the model reads them (a fixed-base model ignores them: a floating-base robot's URDF
    /// loaded without a free-flyer root, most likely).
    pub fn has_base_columns(&self) -> bool {
        self.map.base_columns().iter().all(|b| self.cols.names.iter().any(|n| n == b))
    }

    /// Contact frames named by `contact.*` columns, in the order of [`Sample::contact`].
    pub fn contact_frames(&self) -> impl Iterator<Item = &str> {
        self.cols.contact.iter().map(|(_, f)| f.as_str())
    }

    /// True when column `c` of the header is read (a data, flag, F/T, mode or ground-truth
    /// column of the groups selected); the others are extra columns.
    pub fn reads_column(&self, c: usize) -> bool {
        let text = [self.cols.mode, self.cols.gt_link, self.cols.gt_label];
        self.cols.numeric.get(c).copied().unwrap_or(false) || text.contains(&Some(c))
    }

    /// Column names of the header.
    pub fn column_names(&self) -> &[String] {
        &self.cols.names
    }

    /// True when the log has the F/T columns.
    pub fn has_ft(&self) -> bool {
        self.cols.ft.is_some()
    }

    /// True when the log has ground-truth force columns.
    pub fn has_ground_truth(&self) -> bool {
        self.cols.gt_f.is_some()
    }

    /// True when the log has a `mode` column.
    pub fn has_mode(&self) -> bool {
        self.cols.mode.is_some()
    }

    /// Counts so far.
    pub fn stats(&self) -> ReadStats {
        self.stats
    }

    /// The file name given at open.
    pub fn file(&self) -> &str {
        &self.file
    }

    fn num(&self, line: u64, col: usize) -> Result<f64, LogError> {
        let field = self.rows.get(col).unwrap_or(b"");
        parse_number(field).ok_or_else(|| LogError::NotANumber {
            file: self.file.clone(),
            line,
            column: self.cols.names[col].clone(),
            value: String::from_utf8_lossy(field).into_owned(),
        })
    }

    fn text(&self, col: Option<usize>, out: &mut String) {
        out.clear();
        if let Some(c) = col
            && let Some(f) = self.rows.get(c)
        {
            out.push_str(String::from_utf8_lossy(f).trim());
        }
    }

    /// Reads the next row into `s` (made by [`LogReader::new_sample`]); `Ok(false)` at the end.
    pub fn next_into(&mut self, s: &mut Sample) -> Result<bool, LogError> {
        let more = self.rows.next_row().map_err(|e| LogError::Io {
            file: self.file.clone(),
            message: format!("after line {}: {e}", self.rows.line()),
        })?;
        if !more {
            if self.stats.rows == 0 {
                return Err(LogError::Empty { file: self.file.clone() });
            }
            return Ok(false);
        }
        let line = self.rows.line();
        self.rows.split_parse(&self.cols.numeric, &mut self.vals, &mut self.slow);
        if self.rows.len() != self.width {
            return Err(LogError::Ragged {
                file: self.file.clone(),
                line,
                expected: self.width,
                found: self.rows.len(),
            });
        }
        s.line = line;
        s.flags = SampleFlags::default();
        // Every numeric field once (plain decimals parsed while splitting, the rest here, with
        // the error naming the field); then the data columns: numbers or dropouts.
        for k in 0..self.slow.len() {
            let c = self.slow[k];
            self.vals[c] = self.num(line, c)?;
        }
        for &c in &self.cols.data_cols {
            let x = self.vals[c];
            if !x.is_finite() {
                if c == self.cols.t {
                    return Err(LogError::Time {
                        file: self.file.clone(),
                        line,
                        message: format!("{x} is not a finite time"),
                    });
                }
                if self.opts.strict {
                    return Err(LogError::Strict {
                        file: self.file.clone(),
                        line,
                        column: self.cols.names[c].clone(),
                        message: format!("non-finite value {x}"),
                    });
                }
                s.flags.nonfinite = true;
            }
        }
        let t = self.vals[self.cols.t] * self.map.time_scale;
        if let Some(last) = self.last_t {
            let dt = t - last;
            if dt <= 0.0 {
                return Err(LogError::Time {
                    file: self.file.clone(),
                    line,
                    message: format!("t = {t} does not increase (previous {last})"),
                });
            }
            if self.intervals_seen < 100 {
                self.nominal_dt = self.nominal_dt.min(dt);
                self.intervals_seen += 1;
            }
            if dt > GAP_FACTOR * self.nominal_dt {
                if self.opts.strict {
                    return Err(LogError::Strict {
                        file: self.file.clone(),
                        line,
                        column: self.map.time.clone(),
                        message: format!("gap of {dt} s (nominal {} s)", self.nominal_dt),
                    });
                }
                s.flags.gap = true;
            }
        }
        self.last_t = Some(t);
        s.t = t;
        if let Some(b) = self.cols.base {
            let mut x = [0.0; 13];
            for (k, &c) in b.iter().enumerate() {
                x[k] = self.vals[c];
            }
            let (qx, qy, qz, qw) = (x[3], x[4], x[5], x[6]);
            let n = (qx * qx + qy * qy + qz * qz + qw * qw).sqrt();
            let mut quat = [qx, qy, qz, qw];
            if n.is_finite() {
                if (n - 1.0).abs() > QUATERNION_TOLERANCE {
                    return Err(LogError::Quaternion {
                        file: self.file.clone(),
                        line,
                        x: qx,
                        y: qy,
                        z: qz,
                        w: qw,
                        norm: n,
                    });
                }
                if (n - 1.0).abs() > 1e-6 {
                    s.flags.quaternion_normalised = true;
                    self.stats.normalised_quaternions += 1;
                }
                for c in &mut quat {
                    *c /= n;
                }
            }
            s.q[0..3].copy_from_slice(&x[0..3]);
            s.q[3..7].copy_from_slice(&quat);
            s.v[0..6].copy_from_slice(&x[7..13]);
            for w in &mut s.v[3..6] {
                *w *= self.map.angle_scale;
            }
            if self.map.base_velocity_frame == VelocityFrame::World {
                // v_B = Rᵀ v_W for both velocities, R from the dynamics' own quaternion convention.
                let rt = rotation_from_xyzw(quat[0], quat[1], quat[2], quat[3]).transpose();
                for k in [0, 3] {
                    let v = rt * Vector3::new(s.v[k], s.v[k + 1], s.v[k + 2]);
                    s.v[k..k + 3].copy_from_slice(v.as_slice());
                }
            }
        }
        for j in &self.cols.joints {
            s.q[j.idx_q] = self.vals[j.q] * j.scale;
            s.v[j.idx_v] = self.vals[j.v] * j.scale;
            s.tau[j.idx_v] = self.vals[j.tau];
            if let Some(c) = j.vdes {
                s.vdes[j.idx_v] = self.vals[c] * j.scale;
            }
        }
        for (k, (c, _)) in self.cols.contact.iter().enumerate() {
            let x = self.vals[*c];
            s.contact[k] = !(x.is_finite() && x == 0.0);
        }
        s.mode = match self.cols.mode.and_then(|c| self.rows.get(c)) {
            None => Mode::Unknown,
            Some(f) => match f {
                b"stance" => Mode::Stance,
                b"arm_motion" => Mode::ArmMotion,
                b"trot" => Mode::Trot,
                b"" => Mode::Unknown,
                other => {
                    return Err(LogError::NotANumber {
                        file: self.file.clone(),
                        line,
                        column: self.map.mode.clone(),
                        value: format!("{} (expected stance, arm_motion or trot)", String::from_utf8_lossy(other)),
                    });
                }
            },
        };
        if let (Some(cols), Some(ft)) = (self.cols.ft, s.ft.as_mut()) {
            for (o, c) in ft.iter_mut().zip(cols) {
                *o = self.vals[c];
            }
        }
        if let Some(mut gt) = s.gt.take() {
            match self.cols.gt_f {
                Some(c) => {
                    for (o, col) in gt.force.iter_mut().zip(c) {
                        *o = self.vals[col];
                    }
                }
                None => gt.force = [f64::NAN; 3],
            }
            if let Some(c) = self.cols.gt_p {
                for (o, col) in gt.point.iter_mut().zip(c) {
                    *o = self.vals[col];
                }
            }
            self.text(self.cols.gt_link, &mut gt.link);
            self.text(self.cols.gt_label, &mut gt.label);
            s.gt = Some(gt);
        }
        self.stats.rows += 1;
        self.stats.nonfinite_rows += u64::from(s.flags.nonfinite);
        self.stats.gaps += u64::from(s.flags.gap);
        Ok(true)
    }
}

/// Ground-truth collisions: maximal intervals where |gt.f| >= `threshold` N, merged when closer
/// than `merge` s. Feed ticks in time order with [`GtIntervals::push`].
///
/// Missing ticks (a hole in the log's time) say nothing about the force: a collision whose last
/// tick before the hole and first tick after it are both above the threshold, with the same
/// label, is one collision however long the hole (ticks whose force is not finite count as
/// missing). Without this a hole longer than `merge` inside a push split it in two, which
/// counted one true collision twice in a log with dropouts.
#[derive(Clone, Debug)]
pub struct GtIntervals {
    threshold: f64,
    merge: f64,
    open: Option<GtCollision>,
    /// Time of the last tick seen with a finite force below the threshold.
    last_below: f64,
    /// Closed collisions.
    pub done: Vec<GtCollision>,
}

/// One ground-truth collision.
#[derive(Clone, Debug, PartialEq)]
pub struct GtCollision {
    /// First tick at or above the threshold (s).
    pub start: f64,
    /// Last tick at or above the threshold (s).
    pub end: f64,
    /// Peak |F| (N).
    pub peak: f64,
    /// Link at the peak.
    pub link: String,
    /// Label at the first tick.
    pub label: String,
}

impl GtIntervals {
    /// With the evaluation's defaults: 1 N, 0.1 s.
    pub fn new(threshold: f64, merge: f64) -> Self {
        GtIntervals { threshold, merge, open: None, last_below: f64::NEG_INFINITY, done: Vec::new() }
    }

    /// Adds one tick.
    pub fn push(&mut self, t: f64, gt: &GroundTruth) {
        let f = (gt.force[0].powi(2) + gt.force[1].powi(2) + gt.force[2].powi(2)).sqrt();
        if f.is_finite() && f < self.threshold {
            self.last_below = t;
        }
        if f.is_finite() && f >= self.threshold {
            let last_below = self.last_below;
            match &mut self.open {
                Some(c) if t - c.end <= self.merge || (last_below < c.end && c.label == gt.label) => {
                    c.end = t;
                    if f > c.peak {
                        c.peak = f;
                        c.link.clone_from(&gt.link);
                    }
                }
                _ => {
                    if let Some(c) = self.open.take() {
                        self.done.push(c);
                    }
                    self.open =
                        Some(GtCollision { start: t, end: t, peak: f, link: gt.link.clone(), label: gt.label.clone() });
                }
            }
        }
    }

    /// Closes the last interval and returns all.
    pub fn finish(mut self) -> Vec<GtCollision> {
        if let Some(c) = self.open.take() {
            self.done.push(c);
        }
        self.done
    }
}
