//! Why a log was rejected, and where: every [`LogError`] names the source, the 1-based line and
//! column where there is one, the column's header, and what was expected.

use super::Channel;
use super::units::{Quantity, Unit};
use std::fmt;

/// A rejected log: where and what. Displays like
/// `pump165.csv:12:3 (column "Ps [psi]"): expected a number, found "abc"`.
#[derive(Debug, Clone, PartialEq)]
pub struct LogError {
    /// The file name the caller gave.
    pub source: String,
    /// 1-based line of the file (counting every line: preamble, header, blank lines).
    pub line: Option<usize>,
    /// 1-based column (field) number.
    pub column: Option<usize>,
    /// The column's header as written.
    pub column_name: Option<String>,
    /// What is wrong.
    pub kind: LogErrorKind,
}

impl LogError {
    pub(crate) fn new(source: &str, kind: LogErrorKind) -> Self {
        Self {
            source: source.to_owned(),
            line: None,
            column: None,
            column_name: None,
            kind,
        }
    }

    pub(crate) fn at_line(mut self, line: usize) -> Self {
        self.line = Some(line);
        self
    }

    /// `index` is 0-based; stored 1-based.
    pub(crate) fn at_column(mut self, index: usize, name: &str) -> Self {
        self.column = Some(index.saturating_add(1));
        self.column_name = Some(name.to_owned());
        self
    }
}

impl fmt::Display for LogError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.source)?;
        if let Some(line) = self.line {
            write!(f, ":{line}")?;
            if let Some(column) = self.column {
                write!(f, ":{column}")?;
            }
        }
        match (&self.column_name, self.column) {
            (Some(name), Some(column)) if self.line.is_none() => {
                write!(f, " (column {column} {name:?})")?
            }
            (Some(name), _) => write!(f, " (column {name:?})")?,
            (None, Some(column)) if self.line.is_none() => write!(f, " (column {column})")?,
            _ => {}
        }
        write!(f, ": {}", self.kind)
    }
}

/// The kind's message is part of this error's own message, so it is not also its `source()`
/// (error reporters print the chain, and would print it twice).
impl std::error::Error for LogError {}

/// What is wrong with a log. Each message says what was expected.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum LogErrorKind {
    /// No bytes, or only whitespace.
    #[error("the file is empty; expected a header line of column names and rows of numbers")]
    Empty,
    /// Binary data or a text encoding the reader does not read.
    #[error("not a text file ({reason}); expected a CSV or text export in UTF-8 or ASCII")]
    NotText { reason: String },
    /// A LabVIEW measurement file whose header blocks do not read.
    #[error("a LabVIEW measurement file (.lvm) whose header does not read: {reason}")]
    BadLvm { reason: String },
    /// An HBM catman ASCII export whose channel information does not read.
    #[error("an HBM catman ASCII export whose channel information does not read: {reason}")]
    BadCatman { reason: String },
    /// Over [`Limits::max_bytes`](super::Limits::max_bytes).
    #[error("the file has {bytes} bytes, more than the limit of {max_bytes}")]
    TooLarge { bytes: usize, max_bytes: usize },
    /// Over [`Limits::max_rows`](super::Limits::max_rows).
    #[error("more than {max_rows} data rows, the limit; expected a shorter log")]
    TooManyRows { max_rows: usize },
    /// Over [`Limits::max_columns`](super::Limits::max_columns).
    #[error(
        "the {} has {found} columns, more than the limit of {max_columns}",
        if *.headerless { "first row" } else { "header" }
    )]
    TooManyColumns {
        found: usize,
        max_columns: usize,
        /// In a file without a header: counted on the first row.
        headerless: bool,
    },
    /// No line of column names followed by rows of numbers, and the file was not read as rows of
    /// numbers only: `headerless` says why.
    #[error("{}", no_header(*.lines_scanned, .headerless))]
    NoHeader {
        lines_scanned: usize,
        headerless: HeaderlessHint,
    },
    /// A field of a column that is read is not a number.
    #[error("expected {}, found {}", expected_number(.decimal_comma), quoted(.found))]
    NotANumber { found: String, decimal_comma: bool },
    /// NaN or an infinity (also a number too large for f64, like `1e999`).
    #[error("expected a finite number, found {}", quoted(.found))]
    NonFinite { found: String },
    /// A row with fewer fields than the header (or extra fields that are not empty).
    #[error("expected {expected} fields like the header, found {found}")]
    RaggedRow { expected: usize, found: usize },
    /// A required channel has no column.
    #[error(
        "no column for {}: expected a header like {} or a mapping; the columns are {}{}",
        .channel.description(), .channel.example_headers(), list(&.header.columns), .header
    )]
    MissingChannel {
        channel: Channel,
        /// The header's columns, and why that line is the header.
        header: Box<HeaderChoice>,
    },
    /// Nothing in the header is a channel the reader knows.
    #[error(
        "no column recognised; expected headers like \"Ps [psi]\", \"Pcp [bar]\", \"Swash [deg]\" \
         or a mapping; the columns are {}{}",
        list(&.header.columns), .header
    )]
    NoChannels { header: Box<HeaderChoice> },
    /// Two columns look like the same required channel.
    #[error(
        "{} columns hold {}: {}; expected one (map the one to use)",
        .columns.len(), .channel.description(), .columns.join(" and ")
    )]
    AmbiguousChannel {
        channel: Channel,
        /// The columns, as `column 2 "Ps [psi]"`.
        columns: Vec<String>,
    },
    /// Two columns look like time.
    #[error(
        "{} time columns: {}; expected one (set time_column in the options)",
        .columns.len(), .columns.join(" and ")
    )]
    AmbiguousTime { columns: Vec<String> },
    /// A unit the reader does not know.
    #[error(
        "unknown unit {} for {}; expected one of {}",
        quoted(.unit), .quantity.with_article(), .quantity.units()
    )]
    UnknownUnit { unit: String, quantity: Quantity },
    /// A channel whose header carries no unit (the reader does not guess one), or a channel of a
    /// file without a header mapped without a unit.
    #[error("{}", missing_unit(*.channel, *.headerless))]
    MissingUnit { channel: Channel, headerless: bool },
    /// A unit of another quantity, e.g. °C for a pressure.
    #[error(
        "{unit} is {} unit, but {target} is {}; expected one of {}",
        .unit.quantity().with_article(), .expected.with_article(), .expected.units()
    )]
    UnitMismatch {
        unit: Unit,
        target: String,
        expected: Quantity,
    },
    /// Volts, mA or counts without a [`LinearScale`](super::LinearScale).
    #[error(
        "{unit} is a raw reading: {} needs a linear scale in the mapping \
         (e.g. 0–5 V for 0–5000 psi)",
        .channel.description()
    )]
    NeedsScaling { unit: Unit, channel: Channel },
    /// No time column and no sample rate anywhere.
    #[error(
        "no time column and no sample rate; expected a time column ({}), a preamble line like \
         \"Sample rate: 10000 Hz\", or a sample rate in the options",
        if *.headerless {
            "in a file without a header, by index: \"time_column\": {\"column\": {\"column\": 0, \"unit\": \"s\"}}"
        } else {
            "e.g. \"Time [s]\""
        }
    )]
    NoSampleRate {
        /// The file has no header, so a time column must be given by index.
        headerless: bool,
    },
    /// A sample rate that is not a positive, finite frequency.
    #[error(
        "sample rate {} is not usable; expected a positive frequency such as \"10 kHz\" \
         or an interval such as \"0.1 ms\"",
        quoted(.found)
    )]
    BadSampleRate { found: String },
    /// Below [`ReadOptions::min_sample_rate_hz`](super::ReadOptions::min_sample_rate_hz).
    #[error(
        "sample rate {} Hz is too low; expected at least {} Hz ({reason})",
        num(.rate_hz), num(.needed_hz)
    )]
    SampleRateTooLow {
        rate_hz: f64,
        needed_hz: f64,
        reason: String,
    },
    /// The file holds several blocks of rows (sessions, cycles, segments) and the read options
    /// do not say which to read.
    #[error("{}", several_blocks(.blocks))]
    SeveralBlocks { blocks: Vec<super::LogBlock> },
    /// The read options ask for a block the file does not have.
    #[error(
        "the read options ask for block {block}, but the file holds {} (blocks are numbered from 1)",
        match .blocks { 1 => "only one".to_owned(), n => format!("{n}") }
    )]
    NoSuchBlock { block: usize, blocks: usize },
    /// A time earlier than the row before; with date-time stamps, the two stamps as written
    /// (the times are then seconds since the first stamp).
    #[error("{}", time_goes_back(*.previous, *.this, .stamps.as_deref()))]
    TimeNotIncreasing {
        previous: f64,
        this: f64,
        /// The previous row's stamp and this one's.
        stamps: Option<Box<(String, String)>>,
    },
    /// The same time as the row before; with date-time stamps, the stamp as written.
    #[error(
        "{} repeats the previous row's; expected strictly increasing time (printed with too few \
         digits? set time_column to \"ignore\" and give the sample rate)",
        match .stamp { Some(s) => format!("stamp {}", quoted(s)), None => format!("time {} s", num(.time)) }
    )]
    DuplicateTime { time: f64, stamp: Option<String> },
    /// The time column's first value is neither a number nor a date-time stamp.
    #[error(
        "expected a time: a number, or a date-time stamp such as \"2026-12-13 18:00:00.125\", \
         \"13.12.2026 18:00:00,125\" or \"18:00:00.125\"; found {}",
        quoted(.found)
    )]
    NotATime { found: String },
    /// A date-time stamp of the time column that was not read: [`StampProblem`] says why.
    #[error("{0}")]
    BadStamp(Box<StampProblem>),
    /// A step in time of more than two sample intervals: dropped samples.
    #[error(
        "a gap of {} s before this row, {} sample intervals of {} s: samples were dropped; \
         expected uniform sampling (no step longer than 2 intervals)",
        num(.gap_s), num(&(.gap_s / .interval_s)), num(.interval_s)
    )]
    TimeGap { gap_s: f64, interval_s: f64 },
    /// Fewer rows than [`ReadOptions::min_samples`](super::ReadOptions::min_samples).
    #[error("{got} samples; expected at least {needed}")]
    TooFewSamples { got: usize, needed: usize },
    /// A mapping that does not fit the file.
    #[error("bad mapping: {0}")]
    BadMapping(Box<MappingProblem>),
}

/// Why a file without a header line was not read as rows of numbers, in
/// [`LogErrorKind::NoHeader`].
#[derive(Debug, Clone, PartialEq, Eq)]
#[non_exhaustive]
pub enum HeaderlessHint {
    /// The mapping names no column by index (the message says how to read such a file).
    NoIndexMapping,
    /// The mapping names columns by index, but not these required channels.
    Unmapped(Vec<Channel>),
    /// Every required channel is mapped by index, but there are no rows of numbers of one width
    /// either.
    NoRows,
}

/// Why a date-time stamp of the time column was not read, in [`LogErrorKind::BadStamp`].
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum StampProblem {
    /// A value of a column of date-time stamps that is not of the shape of the column's first.
    #[error(
        "expected a date-time stamp of the column's format {format} (like {} on line \
         {first_line}), found {}",
        quoted(.first), quoted(.found)
    )]
    Mismatch {
        found: String,
        /// As `DD.MM.YYYY hh:mm:ss[,fff]`.
        format: String,
        /// The column's first stamp and its line.
        first: String,
        first_line: usize,
    },
    /// A stamp of the column's format that is not a calendar date or a time of day.
    #[error(
        "{} is not a valid date-time ({reason}); expected a calendar date and a time of day \
         from 00:00:00 to 23:59:59",
        quoted(.found)
    )]
    Invalid { found: String, reason: String },
    /// Dates written `PP/QQ/YYYY` whose day/month order neither the options nor the values give.
    #[error(
        "the day/month order of {} is ambiguous ({readings}): {}; expected date_order \"dmy\" \
         or \"mdy\" in the options",
        quoted(.found),
        if *.at_change { "the date changes here before a day over 12 decided the order" }
        else { "no date in the column has a day over 12 to decide it" }
    )]
    AmbiguousDateOrder {
        found: String,
        /// Both readings: `3 April 2026 or March 4, 2026`.
        readings: String,
        /// At a change of date (else: the column's first stamp, after reading them all).
        at_change: bool,
    },
}

/// What is wrong with a [`ColumnMapping`](super::ColumnMapping) or the time column option.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum MappingProblem {
    /// No header equals the name.
    #[error("no column named {}; expected one of {}", quoted(.name), list(.available))]
    ColumnNotFound {
        name: String,
        available: Vec<String>,
    },
    /// Several headers equal the name.
    #[error("{} names more than one column; map it by index (0-based) instead", quoted(.name))]
    ColumnNameNotUnique { name: String },
    /// An index past the last column.
    #[error("column index {index} (0-based) is past the last column; the file has {columns}")]
    IndexOutOfRange { index: usize, columns: usize },
    /// Two mappings (or a mapping and the time column) for one column.
    #[error("{column} is mapped twice; expected one mapping per column")]
    SameColumnTwice { column: String },
    /// Two mappings for one channel.
    #[error("{} is mapped twice ({}); expected one", .channel.description(), .columns.join(" and "))]
    SameChannelTwice {
        channel: Channel,
        columns: Vec<String>,
    },
    /// A scale that does not define a line.
    #[error(
        "the linear scale {raw_lo}..{raw_hi} → {value_lo}..{value_hi} is not usable; expected \
         finite values and raw_lo ≠ raw_hi"
    )]
    BadScale {
        raw_lo: f64,
        raw_hi: f64,
        value_lo: f64,
        value_hi: f64,
    },
    /// A scale on a raw column without the unit of what it gives.
    #[error(
        "a linear scale needs the unit of the values it gives (e.g. \"psi\" for a 0–5 V = \
         0–5000 psi transducer); set unit in the mapping"
    )]
    ScaleNeedsUnit,
}

fn no_header(lines: usize, hint: &HeaderlessHint) -> String {
    let header = "a line of column names (e.g. \"Time [s],Ps [psi],Pcp [psi],Swash [deg]\") \
                  followed by rows of numbers";
    match hint {
        HeaderlessHint::NoIndexMapping => format!(
            "no header found in the first {lines} lines; expected {header}; a file without a \
             header is read when the mapping names every required column by 0-based index with \
             its unit, e.g. {{\"column\": 1, \"channel\": \"ps\", \"unit\": \"bar\"}}"
        ),
        HeaderlessHint::Unmapped(channels) => {
            let names: Vec<&str> = channels.iter().map(|c| c.description()).collect();
            format!(
                "no header found in the first {lines} lines; expected {header}, or a mapping by \
                 0-based index of every required column: {} {} not mapped by index",
                names.join(" and "),
                if names.len() == 1 { "is" } else { "are" }
            )
        }
        HeaderlessHint::NoRows => format!(
            "no header, and no rows of numbers for the mapping by index, in the first {lines} \
             lines; expected rows of numbers (or date-time stamps) of one width, after an \
             optional preamble of key/values"
        ),
    }
}

fn missing_unit(channel: Channel, headerless: bool) -> String {
    if headerless {
        format!(
            "no unit for {}: the file has no header, so give it in the mapping (e.g. \
             \"unit\": \"{}\")",
            channel.description(),
            channel.example_unit()
        )
    } else {
        format!(
            "no unit for {}: give one in the header (e.g. {}) or in the mapping",
            channel.description(),
            channel.example_headers()
        )
    }
}

/// Which line was taken as the header and why the lines before it were not, for the messages
/// of a header that names no channel needed. Displays as ` (line 4 was taken as the header:
/// …)`, or nothing when there is no reason to give.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct HeaderChoice {
    /// 1-based.
    pub line: usize,
    /// Its columns, as written.
    pub columns: Vec<String>,
    /// The same columns with the units written for them and what their names say: for a
    /// caller to offer them for a mapping by name.
    pub file_columns: Vec<super::FileColumn>,
    /// `the first line of names followed by rows of numbers as wide as it; before it, line 2
    /// "Serial: 7" has 1 field, and line 3 after it has 4 fields`.
    pub why: String,
}

impl fmt::Display for HeaderChoice {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.why.is_empty() {
            return Ok(());
        }
        write!(
            f,
            " (line {} was taken as the header: {})",
            self.line, self.why
        )
    }
}

fn several_blocks(blocks: &[super::LogBlock]) -> String {
    let mut out = format!(
        "the file holds {} blocks of data rows; expected one, or the read option \"block\" \
         (1 to {}) to say which to read:",
        blocks.len(),
        blocks.len()
    );
    for b in blocks.iter().take(20) {
        out.push_str("\n  ");
        out.push_str(&b.describe());
    }
    if blocks.len() > 20 {
        out.push_str(&format!("\n  and {} more", blocks.len() - 20));
    }
    out
}

fn time_goes_back(previous: f64, this: f64, stamps: Option<&(String, String)>) -> String {
    match stamps {
        Some((a, b)) => format!(
            "time goes back from {} to {} ({} s to {} s after the first stamp); expected \
             strictly increasing time",
            quoted(a),
            quoted(b),
            num(&previous),
            num(&this)
        ),
        None => format!(
            "time goes back from {} s to {} s; expected strictly increasing time",
            num(&previous),
            num(&this)
        ),
    }
}

fn expected_number(decimal_comma: &bool) -> &'static str {
    if *decimal_comma {
        "a number with a decimal comma (like the rest of the file)"
    } else {
        "a number with a decimal point"
    }
}

/// A field's text for a message: quoted, escaped, at most 40 characters.
pub(crate) fn quoted(text: &str) -> String {
    if text.is_empty() {
        return "an empty field".to_owned();
    }
    let mut short: String = text.chars().take(40).collect();
    if short.len() < text.len() {
        short.push('…');
    }
    format!("{short:?}")
}

/// Column names for a message: `"t", "Ps [psi]"` (at most 20, then how many more).
pub(crate) fn list(names: &[String]) -> String {
    if names.is_empty() {
        return "none".to_owned();
    }
    let mut out: Vec<String> = names.iter().take(20).map(|n| format!("{n:?}")).collect();
    if names.len() > 20 {
        out.push(format!("and {} more", names.len() - 20));
    }
    out.join(", ")
}

/// A number for a message, with at most 6 significant digits.
pub(crate) fn num(x: &f64) -> String {
    let x = *x;
    if !x.is_finite() || x == 0.0 {
        return format!("{x}");
    }
    let magnitude = x.abs().log10().floor();
    if !(-5.0..=9.0).contains(&magnitude) {
        let s = format!("{x:.5e}");
        return match s.split_once('e') {
            Some((m, e)) => format!("{}e{e}", m.trim_end_matches('0').trim_end_matches('.')),
            None => s,
        };
    }
    let decimals = (5.0 - magnitude).max(0.0) as usize;
    let s = format!("{x:.decimals$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_owned()
    } else {
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_for_messages() {
        assert_eq!(num(&0.005000000000000001), "0.005");
        assert_eq!(num(&10000.0), "10000");
        assert_eq!(num(&(1.0 / 3.0)), "0.333333");
        assert_eq!(num(&0.0001), "0.0001");
        assert_eq!(num(&1.5e-7), "1.5e-7");
        assert_eq!(num(&2.0e12), "2e12");
        assert_eq!(num(&f64::NAN), "NaN");
    }

    #[test]
    fn places() {
        let e = LogError::new(
            "a.csv",
            LogErrorKind::NotANumber {
                found: "abc".into(),
                decimal_comma: false,
            },
        )
        .at_line(12)
        .at_column(2, "Ps [psi]");
        assert_eq!(
            e.to_string(),
            "a.csv:12:3 (column \"Ps [psi]\"): expected a number with a decimal point, found \"abc\""
        );
        let e = LogError::new("a.csv", LogErrorKind::NoSampleRate { headerless: false });
        assert!(e.to_string().starts_with("a.csv: no time column"));
        let e = LogError::new("a.csv", LogErrorKind::Empty).at_column(0, "t");
        assert!(e.to_string().starts_with("a.csv (column 1 \"t\"): "));
        assert_eq!(quoted(&"x".repeat(50)).chars().count(), 43);
    }
}
#[cfg(test)]
mod size_probe {
    #[test]
    fn probe() {
        eprintln!(
            "kind {} err {}",
            std::mem::size_of::<super::LogErrorKind>(),
            std::mem::size_of::<super::LogError>()
        );
    }
}
