//! Reading test logs: the CSV and text exports of DAQ software, bytes in, uniformly sampled SI
//! channels (or a precise error) out.
//!
//! [`read_log`] sniffs the dialect (delimiter `,` `;` or tab, decimal point or comma, BOM, CRLF),
//! keeps a metadata preamble as key/values, finds the header and an optional units row, maps
//! columns to [`Channel`]s by their names and units (or by the caller's [`ColumnMapping`]s),
//! reads only the mapped columns, converts them to SI and checks the time base. Every rejection
//! is a [`LogError`] naming the source, line, column and header, and what was expected.
//! `docs/logs.md` lists the accepted formats.
//!
//! - **Files without a header** (rows of numbers, optionally after a preamble) are read when the
//!   mapping names every required channel by 0-based index ([`ColumnRef::Index`]) with its
//!   unit; the columns are then called `column 1`, `column 2`, … (1-based, like the places in
//!   messages) and [`Dialect::headerless`] is set. Time comes from a time column given by index
//!   in [`ReadOptions::time_column`], or from a sample rate, as for any file.
//! - **Date-time stamps** in the time column (`2026-12-13 18:00:00.125`,
//!   `2026-12-13T18:00:00.125Z`, `13.12.2026 18:00:00,125`, `12/13/2026 6:00:00 PM`,
//!   `18:00:00.125`) are read as seconds since the first stamp, to the nanosecond; the column is
//!   the time column by its name (`Time`, `Timestamp`, `Date/Time`, …) or by the options, and
//!   stamps by the shape of its first value. `/` dates need [`ReadOptions::date_order`] unless
//!   a day over 12 decides it; a time of day without a date may pass midnight. The time checks
//!   (increasing, gaps, jitter) are those of a numeric time column.
//!
//! SI inside: Pa (gauge), rad, m³/s, K, Hz (rev/s) for speeds, s.

mod body;
mod catman;
mod columns;
mod dialect;
mod error;
mod lvm;
mod names;
mod number;
mod shape;
mod stamp;
mod times;
mod timing;
mod units;

pub use dialect::{Dialect, LogFormat};
pub use error::{
    HeaderChoice, HeaderlessHint, LogError, LogErrorKind, MappingProblem, StampProblem,
};
pub use units::{PSI_PA, Quantity, US_GALLON_M3, Unit};

use serde::{Deserialize, Serialize};

/// What a column holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Channel {
    /// Pump (outlet) pressure P_s, Pa.
    Ps,
    /// Control-piston pressure P_cp, Pa.
    Pcp,
    /// Swashplate angle φ, rad.
    Phi,
    /// Load pressure P_L, Pa.
    LoadPressure,
    /// Case-drain (leakage) flow, m³/s.
    CaseDrainFlow,
    /// Oil temperature, K.
    Temperature,
    /// Shaft speed, Hz (rev/s).
    Speed,
}

impl Channel {
    /// Every channel, in the order they are resolved and stored.
    pub const ALL: [Channel; 7] = [
        Channel::Ps,
        Channel::Pcp,
        Channel::Phi,
        Channel::LoadPressure,
        Channel::CaseDrainFlow,
        Channel::Temperature,
        Channel::Speed,
    ];

    /// The serialised name: `ps`, `pcp`, `phi`, `load_pressure`, `case_drain_flow`,
    /// `temperature`, `speed`.
    pub fn name(self) -> &'static str {
        match self {
            Channel::Ps => "ps",
            Channel::Pcp => "pcp",
            Channel::Phi => "phi",
            Channel::LoadPressure => "load_pressure",
            Channel::CaseDrainFlow => "case_drain_flow",
            Channel::Temperature => "temperature",
            Channel::Speed => "speed",
        }
    }

    /// The SI unit its values are stored in.
    pub fn si_unit(self) -> &'static str {
        match self {
            Channel::Ps | Channel::Pcp | Channel::LoadPressure => "Pa",
            Channel::Phi => "rad",
            Channel::CaseDrainFlow => "m³/s",
            Channel::Temperature => "K",
            Channel::Speed => "Hz",
        }
    }

    /// What its values measure.
    pub fn quantity(self) -> Quantity {
        match self {
            Channel::Ps | Channel::Pcp | Channel::LoadPressure => Quantity::Pressure,
            Channel::Phi => Quantity::Angle,
            Channel::CaseDrainFlow => Quantity::Flow,
            Channel::Temperature => Quantity::Temperature,
            Channel::Speed => Quantity::Speed,
        }
    }

    /// For messages: "pump pressure Ps".
    pub fn description(self) -> &'static str {
        match self {
            Channel::Ps => "pump pressure Ps",
            Channel::Pcp => "control-piston pressure Pcp",
            Channel::Phi => "swash angle phi",
            Channel::LoadPressure => "load pressure PL",
            Channel::CaseDrainFlow => "case-drain flow",
            Channel::Temperature => "temperature",
            Channel::Speed => "shaft speed",
        }
    }

    /// A unit of its quantity, for examples in messages.
    pub(crate) fn example_unit(self) -> Unit {
        match self {
            Channel::Ps | Channel::Pcp | Channel::LoadPressure => Unit::Bar,
            Channel::Phi => Unit::Deg,
            Channel::CaseDrainFlow => Unit::LPerMin,
            Channel::Temperature => Unit::Celsius,
            Channel::Speed => Unit::Rpm,
        }
    }

    /// Headers the reader recognises, for messages.
    pub fn example_headers(self) -> &'static str {
        match self {
            Channel::Ps => "\"Ps [psi]\" or \"Pump pressure (bar)\"",
            Channel::Pcp => "\"Pcp [MPa]\" or \"Control piston pressure (bar)\"",
            Channel::Phi => "\"Swashplate angle [deg]\" or \"phi (rad)\"",
            Channel::LoadPressure => "\"Load pressure [bar]\" or \"PL [psi]\"",
            Channel::CaseDrainFlow => "\"Case drain flow [L/min]\" or \"Qcd_lpm\"",
            Channel::Temperature => "\"Temperature [°C]\" or \"oil_temp_C\"",
            Channel::Speed => "\"Speed [rpm]\" or \"n_rpm\"",
        }
    }
}

/// A linear scaling of raw values, e.g. a 0–5 V transducer for 0–5000 psi: the file's numbers
/// `raw_lo..raw_hi` (as written: volts in a V column, millivolts in an mV column) map to
/// `value_lo..value_hi` in the mapping's `unit`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LinearScale {
    pub raw_lo: f64,
    pub raw_hi: f64,
    pub value_lo: f64,
    pub value_hi: f64,
}

impl LinearScale {
    /// `raw` as a value in the engineering unit.
    pub fn apply(&self, raw: f64) -> f64 {
        self.value_lo
            + (raw - self.raw_lo) * (self.value_hi - self.value_lo) / (self.raw_hi - self.raw_lo)
    }

    /// `value = raw · gain + offset`; `None` when the scale is not a usable line.
    fn affine(&self) -> Option<(f64, f64)> {
        let all = [self.raw_lo, self.raw_hi, self.value_lo, self.value_hi];
        let gain = (self.value_hi - self.value_lo) / (self.raw_hi - self.raw_lo);
        let offset = self.value_lo - self.raw_lo * gain;
        (all.iter().all(|v| v.is_finite())
            && self.raw_hi != self.raw_lo
            && gain.is_finite()
            && offset.is_finite())
        .then_some((gain, offset))
    }
}

/// A column, by its header (exact, else case-insensitive) or 0-based index. Serialised as a
/// string or a number.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum ColumnRef {
    Name(String),
    /// 0-based.
    Index(usize),
}

/// The caller's word on one column: it overrides the header guess.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ColumnMapping {
    pub column: ColumnRef,
    pub channel: Channel,
    /// The unit of the values (after `scale`); `None` takes the header's.
    #[serde(default)]
    pub unit: Option<Unit>,
    /// For raw columns (V, mV, mA, counts), which need one; or a calibration of any column.
    #[serde(default)]
    pub scale: Option<LinearScale>,
}

/// The order of day and month in dates written with `/` (`03/04/2026`), which the reader does
/// not guess. Dates with `.` are always day.month.year, dates with `-` (and `YYYY/MM/DD`)
/// year-month-day.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DateOrder {
    /// Day/month/year: `13/12/2026`.
    Dmy,
    /// Month/day/year (US): `12/13/2026`.
    Mdy,
}

/// Where the time base comes from.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum TimeColumn {
    /// A column whose header says time (`t`, `Time [s]`, `time_ms`, `Timestamp`, `Date/Time`, …),
    /// if there is one.
    #[default]
    Auto,
    /// This column, in this unit (`None`: the header's, else seconds with a warning). A column
    /// whose first value is a date-time stamp is read as stamps, whatever the unit.
    Column {
        column: ColumnRef,
        #[serde(default)]
        unit: Option<Unit>,
    },
    /// No time column even if one is there (stamps with too few digits): the sample rate comes
    /// from the options or the preamble.
    Ignore,
}

/// Size limits, checked before and while reading.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Limits {
    /// Bytes of input (default 256 MiB).
    pub max_bytes: usize,
    /// Data rows (default 10 000 000).
    pub max_rows: usize,
    /// Header columns (default 64).
    pub max_columns: usize,
}

impl Default for Limits {
    fn default() -> Self {
        Self {
            max_bytes: 256 << 20,
            max_rows: 10_000_000,
            max_columns: 64,
        }
    }
}

/// How to read a log. The defaults read a step-test log: Ps, Pcp and φ required.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ReadOptions {
    /// Sample rate, Hz, when the file has no time column (overrides a preamble rate).
    pub sample_rate_hz: Option<f64>,
    /// Sample rate, Hz, when neither a time column, the preamble nor `sample_rate_hz` gives one
    /// (e.g. 1 Hz for a table of one row per pressure level); used with a warning.
    pub fallback_sample_rate_hz: Option<f64>,
    /// Where time comes from.
    pub time_column: TimeColumn,
    /// The order of day and month in `/` dates of a time column of date-time stamps (`None`:
    /// a day over 12 in the column must decide it).
    pub date_order: Option<DateOrder>,
    /// Overrides the header guess, per column. Mapping every required channel by index (with
    /// its unit) also reads a file without a header.
    pub mapping: Vec<ColumnMapping>,
    /// Channels that must be there (default Ps, Pcp, φ). Others are read when recognised.
    pub required: Vec<Channel>,
    /// Fewest samples accepted (default 16).
    pub min_samples: usize,
    /// Lowest sample rate accepted, Hz (e.g. what a filter needs).
    pub min_sample_rate_hz: Option<f64>,
    /// Why `min_sample_rate_hz` is needed, for the message (e.g. "the 90 % piston-frequency
    /// filter needs 2.2 kHz").
    pub min_sample_rate_reason: Option<String>,
    /// Which block of a file of several to read, 1-based (`None`: the only one; a file of
    /// several is then an error listing them). See [`LogBlock`].
    pub block: Option<usize>,
    pub limits: Limits,
}

impl Default for ReadOptions {
    fn default() -> Self {
        Self {
            sample_rate_hz: None,
            fallback_sample_rate_hz: None,
            time_column: TimeColumn::Auto,
            date_order: None,
            mapping: Vec::new(),
            required: vec![Channel::Ps, Channel::Pcp, Channel::Phi],
            min_samples: 16,
            min_sample_rate_hz: None,
            min_sample_rate_reason: None,
            block: None,
            limits: Limits::default(),
        }
    }
}

impl ReadOptions {
    /// For the steady-state leakage fit: Ps and case-drain flow required, at least 3 rows, and a
    /// table of one row per level (no time column, no rate) read at 1 row per second.
    pub fn for_leakage_fit() -> Self {
        Self {
            required: vec![Channel::Ps, Channel::CaseDrainFlow],
            min_samples: 3,
            fallback_sample_rate_hz: Some(1.0),
            ..Self::default()
        }
    }
}

/// What ended the block before a [`LogBlock`] and began it.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "kind", deny_unknown_fields)]
pub enum BlockStart {
    /// The first block: after the file's header.
    File,
    /// Lines that are not data rows (a repeated header, a units row, a summary or a note), the
    /// first at `line`; `header` is the line of a header among them, if there is one, and
    /// `same_columns` whether it names the first block's columns.
    Lines {
        line: usize,
        text: String,
        header: Option<usize>,
        same_columns: bool,
    },
    /// The time column went back to (or before) the start of the block before: a logger that
    /// restarted its clock.
    TimeRestart,
    /// The date changed across a pause in the time column (the next day's session).
    DateChange { from: String, to: String },
    /// A new segment of a LabVIEW file (its own `***End_of_Header***`).
    Segment,
}

/// One block of rows of a file that holds several (test sessions, cycles, LabVIEW segments).
/// Lines are 1-based, rows counted without blank lines.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LogBlock {
    /// 1-based, as the read option [`ReadOptions::block`] takes it.
    pub index: usize,
    pub first_line: usize,
    pub last_line: usize,
    pub rows: usize,
    /// The time column's first and last value, s (since the file's first stamp, for stamps);
    /// `None` without a time column.
    pub time_s: Option<(f64, f64)>,
    /// The first and last stamp as written, when the time column holds date-time stamps.
    #[serde(default)]
    pub stamps: Option<(String, String)>,
    pub start: BlockStart,
}

impl BlockStart {
    /// What began the block, in words (`the header repeated at line 1005`, `"# rig" at line
    /// 1001, then a header of other columns at line 1004`); `None` for the first block.
    pub fn describe(&self) -> Option<String> {
        Some(match self {
            BlockStart::File => return None,
            BlockStart::Lines {
                line,
                text,
                header: Some(h),
                same_columns,
            } => {
                let what = if *same_columns {
                    "the header repeated"
                } else {
                    "a header of other columns"
                };
                if h == line {
                    format!("{what} at line {h}")
                } else {
                    format!("{text:?} at line {line}, then {what} at line {h}")
                }
            }
            BlockStart::Lines { line, text, .. } => format!("{text:?} at line {line}"),
            BlockStart::TimeRestart => "the time starts again".into(),
            BlockStart::DateChange { from, to } => format!("the date changes from {from} to {to}"),
            BlockStart::Segment => "a new LabVIEW segment".into(),
        })
    }
}

impl LogBlock {
    /// Its lines: `lines 1006–2005`, or `line 7`.
    pub fn lines(&self) -> String {
        if self.first_line == self.last_line {
            format!("line {}", self.first_line)
        } else {
            format!("lines {}–{}", self.first_line, self.last_line)
        }
    }

    /// In a few words: `block 2: lines 1006–2005, 1000 rows`.
    pub fn short(&self) -> String {
        let rows = if self.rows == 1 { "row" } else { "rows" };
        format!(
            "block {}: {}, {} {rows}",
            self.index,
            self.lines(),
            self.rows
        )
    }

    /// For messages: `block 2: lines 1006–2005, 1000 rows, 0–9.99 s (after the header repeated
    /// at line 1005)`.
    pub fn describe(&self) -> String {
        let mut out = self.short();
        match (&self.stamps, self.time_s) {
            (Some((a, b)), _) => out += &format!(", {a} to {b}"),
            (None, Some((a, b))) => {
                out += &format!(", {}–{} s", error::num(&a), error::num(&b));
            }
            (None, None) => {}
        }
        if let Some(start) = self.start.describe() {
            out += &format!(" (after {start})");
        }
        out
    }
}

/// What a column's name says it holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ColumnGuess {
    Time,
    Channel(Channel),
}

/// One column of the file as the reader saw it, read or not: for a caller to map it by name.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FileColumn {
    /// 0-based.
    pub index: usize,
    /// The header as written (`column 3` in a file without a header).
    pub header: String,
    /// The unit written for it, in the header or the units row, as written.
    #[serde(default)]
    pub unit: Option<String>,
    /// What its name says (a time column, or a channel), when it says anything.
    #[serde(default)]
    pub guess: Option<ColumnGuess>,
}

/// One channel of a log.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LogChannel {
    pub channel: Channel,
    /// 0-based column in the file.
    pub column: usize,
    /// The header as written.
    pub header: String,
    /// The unit the file's numbers were read in (after `scale`, when there is one).
    pub unit: Unit,
    /// The scaling applied to the raw numbers, if any.
    #[serde(default)]
    pub scale: Option<LinearScale>,
    /// SI values: Pa, rad, m³/s, K, Hz (rev/s).
    pub values: Vec<f64>,
}

/// A log read: uniformly sampled SI channels of one length.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Log {
    /// The file name the caller gave (for messages).
    pub source: String,
    /// Hz.
    pub sample_rate_hz: f64,
    /// Time of the first sample, s (0 when there is no time column, or it holds date-time
    /// stamps).
    pub start_time_s: f64,
    /// The first sample's date-time stamp as written, when the time column holds stamps (the
    /// times are seconds since it), else the start the file states (catman `T0`).
    #[serde(default)]
    pub start_stamp: Option<String>,
    /// Uniformly sampled, all the same length, in [`Channel::ALL`] order.
    pub channels: Vec<LogChannel>,
    /// Preamble key/values in file order.
    pub metadata: Vec<(String, String)>,
    pub dialect: Dialect,
    /// What the reader did that the caller should know (resampling, dropped columns, …).
    pub warnings: Vec<String>,
    /// Every block of a file that holds several; the one read is `block`. Empty for a file of
    /// one block.
    #[serde(default)]
    pub blocks: Vec<LogBlock>,
    /// The 1-based block read, when the file holds several.
    #[serde(default)]
    pub block: Option<usize>,
    /// Why the header line (`dialect.header_line`) was taken for the header, and the lines
    /// before it were not; empty for a file without a header. See [`Log::header_reason`].
    #[serde(default)]
    pub header_why: String,
    /// Every column of the file (of the block read), with what its name says.
    #[serde(default)]
    pub columns: Vec<FileColumn>,
}

impl Log {
    /// Samples per channel.
    pub fn len(&self) -> usize {
        self.channels.first().map_or(0, |c| c.values.len())
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The span the samples cover, `len / sample_rate_hz`, s.
    pub fn duration_s(&self) -> f64 {
        self.len() as f64 / self.sample_rate_hz
    }

    /// The values of a channel, SI.
    pub fn get(&self, c: Channel) -> Option<&[f64]> {
        self.channel(c).map(|ch| ch.values.as_slice())
    }

    pub fn channel(&self, c: Channel) -> Option<&LogChannel> {
        self.channels.iter().find(|ch| ch.channel == c)
    }

    /// Which line was taken for the header and why, for a wrong guess to be corrected from
    /// what is shown: `line 9: the names line after the catman file header (…)`.
    pub fn header_reason(&self) -> Option<String> {
        (!self.dialect.headerless && !self.header_why.is_empty())
            .then(|| format!("line {}: {}", self.dialect.header_line, self.header_why))
    }

    /// A preamble value by its key, case-insensitively.
    pub fn metadata_value(&self, key_case_insensitive: &str) -> Option<&str> {
        let key = key_case_insensitive.trim();
        self.metadata
            .iter()
            .find(|(k, _)| k.eq_ignore_ascii_case(key) || k.to_lowercase() == key.to_lowercase())
            .map(|(_, v)| v.as_str())
    }
}

/// Read a DAQ export. `source` is the file name for messages; nothing is read from disk.
///
/// A file of several blocks of rows ([`LogBlock`]: sessions after a repeated header or a
/// summary, a clock that starts again, the next day's date, LabVIEW segments) is read one block
/// at a time, the one [`ReadOptions::block`] names; without it such a file is an error listing
/// the blocks ([`LogErrorKind::SeveralBlocks`]).
pub fn read_log(source: &str, bytes: &[u8], options: &ReadOptions) -> Result<Log, LogError> {
    let err = |kind| LogError::new(source, kind);
    let limits = &options.limits;
    if bytes.len() > limits.max_bytes {
        return Err(err(LogErrorKind::TooLarge {
            bytes: bytes.len(),
            max_bytes: limits.max_bytes,
        }));
    }
    let (text, bom) = dialect::strip_bom(bytes);
    if text.iter().all(u8::is_ascii_whitespace) {
        return Err(err(LogErrorKind::Empty));
    }
    dialect::check_text(text).map_err(err)?;
    if options.block == Some(0) {
        return Err(err(LogErrorKind::NoSuchBlock {
            block: 0,
            blocks: 1,
        }));
    }
    if lvm::is_lvm(text) {
        read_lvm(source, text, bom, options)
    } else if catman::is_catman(text) {
        read_catman(source, text, bom, options)
    } else {
        read_delimited(source, text, bom, options)
    }
}

/// [`read_log`] with every row read by the csv crate, as before the reader's short way for
/// plain rows: the tests and the fuzzer hold the two to the same answers.
#[doc(hidden)]
pub fn read_log_csv_only(
    source: &str,
    bytes: &[u8],
    options: &ReadOptions,
) -> Result<Log, LogError> {
    struct Restore;
    impl Drop for Restore {
        fn drop(&mut self) {
            body::SHORT_WAY.set(true);
        }
    }
    body::SHORT_WAY.set(false);
    let _restore = Restore;
    read_log(source, bytes, options)
}

/// An HBM catman ASCII export: its channel information gives the names, units and `dt`; its
/// `T0` is the start stamp when the file has no time column of stamps.
fn read_catman(
    source: &str,
    text: &[u8],
    bom: bool,
    options: &ReadOptions,
) -> Result<Log, LogError> {
    let file =
        catman::sniff(text, bom, options.limits.max_columns).map_err(|e| located(source, e))?;
    let target = options.block.map_or(0, |b| b - 1);
    let mut log = read_block(source, text, file.sniffed, options, target)
        .map_err(|f| f.into_error(source))?;
    if log.start_stamp.is_none() {
        log.start_stamp = file.t0;
    }
    Ok(log)
}

/// A LabVIEW file: its segments are its blocks.
fn read_lvm(source: &str, text: &[u8], bom: bool, options: &ReadOptions) -> Result<Log, LogError> {
    let file = lvm::sniff(text, bom, options.limits.max_columns).map_err(|e| located(source, e))?;
    let count = file.segments.len();
    let block = match options.block {
        None if count > 1 => {
            return Err(LogError::new(
                source,
                LogErrorKind::SeveralBlocks {
                    blocks: file.blocks(text),
                },
            ));
        }
        None => 1,
        Some(k) if k > count => {
            return Err(LogError::new(
                source,
                LogErrorKind::NoSuchBlock {
                    block: k,
                    blocks: count,
                },
            ));
        }
        Some(k) => k,
    };
    let mut log = if block == 1 {
        // The first segment alone: the later segments' headers are not data.
        let text = text.get(..file.data_end).unwrap_or(text);
        read_block(source, text, file.sniffed.clone(), options, 0)
            .map_err(|f| f.into_error(source))?
    } else {
        // The file header and the segment, read as a file of one segment.
        let (start, end) = file.segments[block - 1];
        let head = text.get(..file.header_end).unwrap_or(text);
        let tail = text.get(start..end).unwrap_or(&[]);
        let shift = dialect::line_at(text, start) - dialect::line_at(text, file.header_end);
        read_spliced(source, head, tail, shift, bom, options, |s, t, b, o| {
            let f = lvm::sniff(t, b, o.limits.max_columns).map_err(|e| located(s, e))?;
            let t = t.get(..f.data_end).unwrap_or(t);
            read_block(s, t, f.sniffed, o, 0).map_err(|f| f.into_error(s))
        })?
    };
    if count > 1 {
        log.blocks = file.blocks(text);
        log.block = Some(block);
    }
    Ok(log)
}

/// Delimited text: blocks found while the rows are read.
fn read_delimited(
    source: &str,
    text: &[u8],
    bom: bool,
    options: &ReadOptions,
) -> Result<Log, LogError> {
    let headerless = columns::headerless_hint(options);
    let sniffed = dialect::sniff(text, bom, options.limits.max_columns, headerless)
        .map_err(|e| located(source, e))?;
    let target = options.block.map_or(0, |b| b - 1);
    let header_at = dialect::offset_of_line(text, sniffed.dialect.header_line);
    let header_line = sniffed.dialect.header_line;
    match read_block(source, text, sniffed, options, target) {
        Err(Reread {
            own_header_at,
            blocks,
        }) => {
            // A block under a header of its own columns: the preamble and that block, read as
            // a file of one block.
            let head = text.get(..header_at).unwrap_or(&[]);
            let tail = text.get(own_header_at..).unwrap_or(&[]);
            let shift = dialect::line_at(text, own_header_at) - header_line;
            let mut inner = options.clone();
            inner.block = Some(1);
            let mut log = read_spliced(source, head, tail, shift, bom, &inner, |s, t, b, o| {
                read_delimited(s, t, b, o)
            })?;
            log.blocks = blocks;
            log.block = options.block;
            Ok(log)
        }
        Err(ReadFailure::Error(e)) => Err(e),
        Ok(log) => Ok(log),
    }
}

/// `head` and `tail` read as one text by `read`, with the lines of `tail` numbered as in the
/// file they came from (`shift` lines later) in the log and in errors.
fn read_spliced(
    source: &str,
    head: &[u8],
    tail: &[u8],
    shift: usize,
    bom: bool,
    options: &ReadOptions,
    read: impl FnOnce(&str, &[u8], bool, &ReadOptions) -> Result<Log, LogError>,
) -> Result<Log, LogError> {
    let mut joined = Vec::with_capacity(head.len() + tail.len());
    joined.extend_from_slice(head);
    joined.extend_from_slice(tail);
    let head_lines = dialect::line_at(&joined, head.len());
    let moved = |line: usize| {
        if line >= head_lines {
            line + shift
        } else {
            line
        }
    };
    match read(source, &joined, bom, options) {
        Ok(mut log) => {
            log.dialect.header_line = moved(log.dialect.header_line);
            log.dialect.units_line = log.dialect.units_line.map(moved);
            log.dialect.preamble_lines = log.dialect.header_line.saturating_sub(1);
            Ok(log)
        }
        Err(mut e) => {
            e.line = e.line.map(moved);
            Err(e)
        }
    }
}

fn located(source: &str, (kind, line): dialect::SniffError) -> LogError {
    let e = LogError::new(source, kind);
    match line {
        Some(l) => e.at_line(l),
        None => e,
    }
}

/// Why [`read_block`] did not give a log: an error, or a block to read under its own header.
enum ReadFailure {
    Error(LogError),
    Reread {
        own_header_at: usize,
        blocks: Vec<LogBlock>,
    },
}
use ReadFailure::Reread;

impl From<LogError> for ReadFailure {
    fn from(e: LogError) -> Self {
        Self::Error(e)
    }
}

impl ReadFailure {
    /// Where a block under its own header cannot be read again (a LabVIEW segment), the
    /// blocks are listed.
    fn into_error(self, source: &str) -> LogError {
        match self {
            Self::Error(e) => e,
            Reread { blocks, .. } => LogError::new(source, LogErrorKind::SeveralBlocks { blocks }),
        }
    }
}

/// The rows of `text` under what was sniffed: block `target` (0-based).
fn read_block(
    source: &str,
    text: &[u8],
    sniffed: dialect::Sniffed,
    options: &ReadOptions,
    target: usize,
) -> Result<Log, ReadFailure> {
    let err = |kind| LogError::new(source, kind);
    let limits = &options.limits;
    let mut warnings = Vec::new();
    let plan = columns::plan(source, &sniffed, options, &mut warnings)?;
    let mut body = body::read(source, text, &sniffed, &plan, limits, target)?;
    let blocks: Vec<LogBlock> = body
        .blocks
        .iter()
        .enumerate()
        .map(|(i, b)| b.block(i))
        .collect();
    if blocks.len() > 1 && options.block.is_none() {
        return Err(err(LogErrorKind::SeveralBlocks { blocks }).into());
    }
    // A file without rows has no blocks: it has too few samples, below.
    if target > 0 && target >= body.blocks.len() {
        return Err(err(LogErrorKind::NoSuchBlock {
            block: target + 1,
            blocks: blocks.len(),
        })
        .into());
    }
    if let Some(own_header_at) = body.blocks.get(target).and_then(|b| b.own_header_at) {
        return Err(Reread {
            own_header_at,
            blocks,
        });
    }
    if let Some((first, last, text)) = body.trailing.take() {
        warnings.push(if first == last {
            format!("line {first} after the data ({text:?}) is not a data row; not read")
        } else {
            format!(
                "lines {first}–{last} after the data (from {text:?}) are not data rows; not read"
            )
        });
    }
    if let Some(&first) = body.dropped_lines.first() {
        let n = body.dropped.len();
        warnings.push(if n == 1 {
            format!(
                "line {first}: the row repeats the previous row's time {:?} (an event mark?); \
                 the row is dropped",
                body.dropped_time
            )
        } else {
            let lines: Vec<String> = body.dropped_lines.iter().map(ToString::to_string).collect();
            format!(
                "lines {}{}: {n} rows repeat the previous row's time (event marks?); they are \
                 dropped",
                lines.join(", "),
                if n > lines.len() { ", …" } else { "" }
            )
        });
    }
    let start_stamp = body.first_stamp.take();
    let decimal_comma = body.mark == number::DecimalMark::Comma;
    let timed = timing::time_base(source, text, &sniffed, &plan, body, options, &mut warnings)?;

    let needed = options.min_samples.max(1);
    if timed.len < needed {
        return Err(err(LogErrorKind::TooFewSamples {
            got: timed.len,
            needed,
        })
        .into());
    }
    if let Some(needed_hz) = options.min_sample_rate_hz
        && timed.rate_hz < needed_hz
    {
        return Err(err(LogErrorKind::SampleRateTooLow {
            rate_hz: timed.rate_hz,
            needed_hz,
            reason: options
                .min_sample_rate_reason
                .clone()
                .unwrap_or_else(|| "set by the caller".into()),
        })
        .into());
    }

    let channels = plan
        .channels
        .iter()
        .zip(timed.values)
        .map(|(p, values)| LogChannel {
            channel: p.channel,
            column: p.column,
            header: p.header.clone(),
            unit: p.unit,
            scale: p.scale,
            values,
        })
        .collect();
    let columns = file_columns(&sniffed);
    let mut dialect = sniffed.dialect;
    dialect.decimal_comma = decimal_comma;
    let several = blocks.len() > 1;
    Ok(Log {
        source: source.to_owned(),
        sample_rate_hz: timed.rate_hz,
        start_time_s: timed.start_s,
        start_stamp,
        channels,
        metadata: sniffed
            .preamble
            .into_iter()
            .map(|(_, k, v)| (k, v))
            .collect(),
        dialect,
        warnings,
        block: several.then_some(target + 1),
        blocks: if several { blocks } else { Vec::new() },
        header_why: sniffed.header_why,
        columns,
    })
}

/// The file's columns with the units written for them and what their names say.
pub(crate) fn file_columns(sniffed: &dialect::Sniffed) -> Vec<FileColumn> {
    sniffed
        .headers
        .iter()
        .enumerate()
        .map(|(index, header)| {
            let info = names::read_header(header);
            let from_row = sniffed
                .units_row
                .as_ref()
                .and_then(|u| u.get(index))
                .map(|u| u.trim())
                .filter(|u| !u.is_empty())
                .map(str::to_owned);
            FileColumn {
                index,
                header: header.clone(),
                unit: from_row.or(info.unit_text),
                guess: if sniffed.dialect.headerless {
                    None
                } else {
                    info.guess.map(|g| match g {
                        names::Guess::Time => ColumnGuess::Time,
                        names::Guess::Channel(c) => ColumnGuess::Channel(c),
                    })
                },
            }
        })
        .collect()
}
