//! The data rows: one pass, parsing only the planned columns straight from bytes into SI, and
//! the time column into seconds (numbers, or date-time stamps through a [`Clock`]), checked to
//! increase as it is read. Plain rows (nearly all of them) are read the short way
//! ([`ShortWay`]): straight from their lines, by the shape of the row before
//! ([`super::shape`]) or else byte by byte, into batches of values; every other row by the `csv`
//! crate (over a reused [`csv::ByteRecord`]) and the full path, which say what is wrong.

use super::columns::{Plan, TimeKind};
use super::dialect::{Sniffed, decode, line_at};
use super::error::{LogError, StampProblem};
use super::number::{
    DecimalMark, NumberError, accept_mark, fast_field, looks_numeric, parse_number, trim,
};
use super::shape::{BATCH, BATCH_SLOTS, RowShape, Target};
use super::stamp::{self, Clock, StampError, looks_like_stamp};
use super::times::{NO_DIGITS, Times};
use super::units::Unit;
use super::{BlockStart, Limits, LogBlock, LogErrorKind};

/// The planned columns of the block read.
#[derive(Debug)]
pub(crate) struct Body {
    /// Seconds, strictly increasing, when there is a time column (since the first stamp, for
    /// date-time stamps).
    pub time: Option<Times>,
    /// SI values, in the plan's channel order.
    pub values: Vec<Vec<f64>>,
    /// Data rows read (of the block read).
    pub rows: usize,
    /// The decimal mark as it ended up.
    pub mark: DecimalMark,
    /// The first date-time stamp of the block read, as written, when the time column holds
    /// stamps.
    pub first_stamp: Option<String>,
    /// Every block of rows in the file, in order (at least one).
    pub blocks: Vec<Extent>,
    /// Non-blank lines after the header before the block read's first row.
    pub records_before: usize,
    /// Lines after the last data row that are not data (a summary, a footer): first and last
    /// line and the first one's text.
    pub trailing: Option<(usize, usize, String)>,
    /// Rows of the block read dropped because they repeat the previous row's time (event
    /// marks): their record indices (as `records_before` counts), ascending.
    pub dropped: Vec<usize>,
    /// The lines of the first few of them, and the first one's time as written, for the
    /// warning.
    pub dropped_lines: Vec<usize>,
    pub dropped_time: String,
}

/// Rows that repeat the previous row's time are dropped when they are at most one in this many
/// of the block's rows (an event mark beside a reading); more are stamps printed with too few
/// digits, refused as before.
pub(crate) const DUPLICATE_ONE_IN: usize = 20;

/// Where one block of rows lies.
#[derive(Debug, Clone)]
pub(crate) struct Extent {
    pub first_line: usize,
    /// Set when the file has several blocks (for the one block of a file, counting the file's
    /// lines to its end is not worth it: it is never shown).
    pub last_line: usize,
    pub rows: usize,
    /// Non-blank lines after the header before the block's first row (for [`line_of_row`]).
    pub records_before: usize,
    /// The time column's first and last value, s (NaN without one).
    pub first_t: f64,
    pub last_t: f64,
    pub stamps: Option<(String, String)>,
    pub start: BlockStart,
    /// Byte offset (into the text) of the header line before the block, when it names other
    /// columns than the file's header: the block is then read under its own header.
    pub own_header_at: Option<usize>,
    /// Byte offset of the block's last row (while it is read).
    last_offset: usize,
}

impl Extent {
    fn new(start: BlockStart, first_line: usize, records_before: usize) -> Self {
        Self {
            first_line,
            last_line: first_line,
            rows: 0,
            records_before,
            first_t: f64::NAN,
            last_t: f64::NAN,
            stamps: None,
            start,
            own_header_at: None,
            last_offset: 0,
        }
    }

    /// The public view, numbered from 1.
    pub(crate) fn block(&self, index: usize) -> LogBlock {
        LogBlock {
            index: index + 1,
            first_line: self.first_line,
            last_line: self.last_line,
            rows: self.rows,
            time_s: (!self.first_t.is_nan()).then_some((self.first_t, self.last_t)),
            stamps: self.stamps.clone(),
            start: self.start.clone(),
        }
    }
}

/// Lines between blocks that are not data rows.
struct Gap {
    first_line: usize,
    last_line: usize,
    text: String,
    lines: usize,
    header: Option<usize>,
    same_columns: bool,
    own_header_at: Option<usize>,
    /// A single line that is a data row but for a word in its first field ("Mean;1.2;3.4"):
    /// a summary line when others follow it or it ends the file, else a bad row, and this is
    /// its error.
    label_error: Option<LogError>,
    /// A row of numbers of another width than the header's (a testing machine's summary line
    /// `2;150.000;150.000;7728;…` before the next specimen's header): a line between blocks
    /// when a header or other words follow it, else a ragged row, and this is its error.
    ragged_error: Option<LogError>,
}

/// One channel column to parse.
struct Sel {
    column: usize,
    gain: f64,
    offset: f64,
    header: String,
}

/// How the time column is read.
enum Clocked {
    Numbers {
        gain: f64,
    },
    Stamps {
        clock: Box<Clock>,
        /// The column's first stamp and its line, for messages.
        first: String,
        first_line: usize,
        /// The previous row's stamp, for messages.
        previous: Vec<u8>,
        /// The column of dates that goes with a time-of-day column, if there is one.
        date_column: Option<usize>,
        /// The previous row's date as written (to see the date change).
        previous_date: Vec<u8>,
        /// The stamp read: the date and the time of day joined, for a date column.
        joined: Vec<u8>,
    },
}

impl Clocked {
    /// The error of time `this` at or before `previous`, with the two stamps as written for a
    /// column of stamps (`field` is this row's time field).
    fn going_back(&self, field: &[u8], previous: f64, this: f64) -> LogErrorKind {
        let stamps = match self {
            Clocked::Stamps {
                previous,
                date_column,
                joined,
                ..
            } => Some((
                text_of(previous),
                text_of(if date_column.is_some() { joined } else { field }),
            )),
            Clocked::Numbers { .. } => None,
        };
        if this == previous {
            LogErrorKind::DuplicateTime {
                time: this,
                stamp: stamps.map(|(_, t)| t),
            }
        } else {
            LogErrorKind::TimeNotIncreasing {
                previous,
                this,
                stamps: stamps.map(Box::new),
            }
        }
    }
}

thread_local! {
    /// Whether plain rows are read the short way ([`ShortWay`]); off only to check that the
    /// short way reads what the csv crate and the full path read ([`super::read_log_csv_only`]).
    pub(crate) static SHORT_WAY: std::cell::Cell<bool> = const { std::cell::Cell::new(true) };
}

/// A pause over which the date changes begins a new session when it is longer than this many
/// of the intervals before it (and a second).
const SESSION_PAUSE: f64 = 10.0;

fn reader(data: &[u8], delimiter: u8) -> csv::Reader<&[u8]> {
    csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .delimiter(delimiter)
        .from_reader(data)
}

fn is_blank(rec: &csv::ByteRecord) -> bool {
    rec.iter().all(|f| trim(f).is_empty())
}

fn text_of(field: &[u8]) -> String {
    String::from_utf8_lossy(trim(field)).into_owned()
}

/// A line's text for a message: its fields joined, at most 60 characters.
fn line_text(rec: &csv::ByteRecord) -> String {
    let fields: Vec<String> = rec.iter().map(text_of).collect();
    let mut joined = fields.join(" ").trim().to_owned();
    if joined.chars().count() > 60 {
        joined = joined.chars().take(60).collect::<String>() + "…";
    }
    joined
}

/// The field's first byte after spaces is a letter (the cheap test before [`is_word`], made on
/// every row).
fn starts_with_letter(field: &[u8]) -> bool {
    field
        .iter()
        .find(|b| !b.is_ascii_whitespace())
        .is_some_and(u8::is_ascii_alphabetic)
}

/// A field that is a word: it starts with a letter and is not `NaN`, `inf` or a stamp.
fn is_word(field: &[u8]) -> bool {
    let t = trim(field);
    if !t.first().is_some_and(u8::is_ascii_alphabetic) {
        return false;
    }
    let lower = t.to_ascii_lowercase();
    !matches!(lower.as_slice(), b"nan" | b"inf" | b"infinity") && !looks_like_stamp(t)
}

/// Mostly words: a header, a units row, a note; not a data row with a bad value.
fn is_wordy(rec: &csv::ByteRecord, comma_ok: bool) -> bool {
    let (mut nonempty, mut numbers) = (0usize, 0usize);
    for f in rec {
        let t = trim(f);
        if t.is_empty() {
            continue;
        }
        nonempty += 1;
        if looks_numeric(t, comma_ok) || looks_like_stamp(t) {
            numbers += 1;
        }
    }
    nonempty > 0 && numbers * 2 <= nonempty
}

/// Where a record that the csv crate places at `offset` begins: after an empty line its
/// position is that line's break, so the breaks are skipped.
fn record_start(text: &[u8], mut offset: usize) -> usize {
    while matches!(text.get(offset), Some(b'\n' | b'\r')) {
        offset += 1;
    }
    offset
}

/// Counts lines up to increasing byte offsets, as [`line_at`] does from the start.
struct LineCounter<'a> {
    text: &'a [u8],
    at: usize,
    line: usize,
    prev_cr: bool,
}

impl LineCounter<'_> {
    /// The line of the record the csv crate places at `offset`.
    fn record_line(&mut self, offset: usize) -> usize {
        self.line(record_start(self.text, offset))
    }

    /// The 1-based line of `offset`. Line breaks are counted a segment at a time (vectorised
    /// counts of `\n` and `\r`, less the `\r\n` pairs), so the whole file costs a few ms.
    fn line(&mut self, offset: usize) -> usize {
        let end = offset.min(self.text.len());
        if end < self.at {
            return line_at(self.text, end);
        }
        let seg = self.text.get(self.at..end).unwrap_or(&[]);
        if let Some(&last) = seg.last() {
            let lf = seg.iter().filter(|&&b| b == b'\n').count();
            let cr = seg.iter().filter(|&&b| b == b'\r').count();
            let mut pairs = 0;
            if cr > 0 {
                pairs = seg.windows(2).filter(|w| w == b"\r\n").count();
            }
            if self.prev_cr && seg.first() == Some(&b'\n') {
                pairs += 1;
            }
            self.line = self.line.saturating_add(lf + cr - pairs);
            self.prev_cr = last == b'\r';
        }
        self.at = end;
        self.line
    }
}

/// What a row is, when it is not plainly a data row.
enum NotData {
    /// A line between blocks (or after the last). `label` is the error it would be as a data
    /// row when it is one but for a word in its first field; `ragged` when it is a row of
    /// another width.
    Separator {
        label: Option<LogError>,
        ragged: Option<LogError>,
    },
    /// A bad data row: this error.
    Error(LogError),
}

/// A row that did not read as data: a line between blocks when it is mostly words, else the
/// row's `error`.
fn classify(rec: &csv::ByteRecord, comma_ok: bool, error: LogError) -> NotData {
    if is_wordy(rec, comma_ok) {
        NotData::Separator {
            label: None,
            ragged: None,
        }
    } else {
        NotData::Error(error)
    }
}

/// Mostly units: the units row under a repeated header.
fn is_units(rec: &csv::ByteRecord) -> bool {
    let (mut nonempty, mut units) = (0usize, 0usize);
    for f in rec {
        let t = trim(f);
        if t.is_empty() {
            continue;
        }
        nonempty += 1;
        if t == b"-" || Unit::parse(&decode(t)).is_some() {
            units += 1;
        }
    }
    units * 2 >= nonempty.max(1)
}

/// The date of a stamp (`2026-12-13` of `2026-12-13 18:00:00`), or nothing for a time of day.
fn date_part(stamp: &[u8]) -> &[u8] {
    match stamp.iter().position(|&b| b == b' ' || b == b'T') {
        Some(at) => stamp.get(..at).unwrap_or(&[]),
        None if stamp.contains(&b':') => &[],
        None => stamp,
    }
}

/// Read the rows after the header: the block `target` (0-based) into values, the others only
/// for where they lie.
pub(crate) fn read(
    source: &str,
    text: &[u8],
    sniffed: &Sniffed,
    plan: &Plan,
    limits: &Limits,
    target: usize,
) -> Result<Body, LogError> {
    let start = sniffed.data_start.min(text.len());
    let data = text.get(start..).unwrap_or(&[]);
    let sel: Vec<Sel> = plan
        .channels
        .iter()
        .map(|p| Sel {
            column: p.column,
            gain: p.gain,
            offset: p.offset,
            header: p.header.clone(),
        })
        .collect();
    let mut timer = plan.time.as_ref().map(|t| {
        let clocked = match &t.kind {
            TimeKind::Numbers { gain } => Clocked::Numbers { gain: *gain },
            TimeKind::Stamps {
                clock,
                first,
                first_line,
                date_column,
            } => Clocked::Stamps {
                clock: clock.clone(),
                first: first.clone(),
                first_line: *first_line,
                previous: Vec::new(),
                date_column: *date_column,
                previous_date: Vec::new(),
                joined: Vec::new(),
            },
        };
        (t.column, t.header.as_str(), clocked)
    });

    // Reserve for the rows the sniffed ones suggest, so the columns do not grow by doubling.
    let estimate = (data.len() as f64 / sniffed.row_bytes.max(1.0) * 1.02) as usize + 16;
    let estimate = estimate
        .min(limits.max_rows.saturating_add(1))
        .min(data.len() / 2 + 16);
    let mut cols: Vec<Vec<f64>> = sel.iter().map(|_| Vec::with_capacity(estimate)).collect();
    let mut first_stamp = None;

    let ncols = plan.ncols;
    let comma_ok = sniffed.dialect.delimiter != b',';
    // A word in the first field of a row marks a summary or a label line, unless the data rows
    // have words there too.
    let label_guard = sniffed.first_row.as_ref().is_some_and(|(_, f)| {
        f.first()
            .is_some_and(|f0| looks_numeric(trim(f0), comma_ok) || looks_like_stamp(f0))
    });
    let same_header = |rec: &csv::ByteRecord| {
        let mut fields: Vec<String> = rec.iter().map(decode).collect();
        while fields.last().is_some_and(String::is_empty) {
            fields.pop();
        }
        fields == sniffed.headers
    };
    let mut mark = sniffed.mark;
    let delimiter = sniffed.dialect.delimiter;
    // The short way ([`ShortWay`]) reads a row's line itself: which of its columns it parses.
    let time_column = timer.as_ref().map(|(c, _, _)| *c);
    let mut need = vec![false; ncols];
    let short_time = match &timer {
        Some((column, _, Clocked::Numbers { gain })) => Some((*column, *gain)),
        _ => None,
    };
    let short_way = sel
        .iter()
        .map(|s| s.column)
        .chain(time_column)
        .all(|c| need.get_mut(c).map(|n| *n = true).is_some())
        && !matches!(timer, Some((_, _, Clocked::Stamps { .. })))
        && sel.len() + usize::from(short_time.is_some()) <= BATCH_SLOTS
        && SHORT_WAY.get();
    // Where each parsed column's value goes in a batch row: the channels', then the time's.
    let mut targets: Vec<Option<Target>> = vec![None; ncols];
    let mut single = true;
    let time_target = short_time.map(|(column, gain)| {
        (
            column,
            Target {
                slot: sel.len(),
                gain,
                offset: -0.0,
                time: true,
            },
        )
    });
    for (column, target) in sel
        .iter()
        .enumerate()
        .map(|(slot, s)| {
            (
                s.column,
                Target {
                    slot,
                    gain: s.gain,
                    offset: s.offset,
                    time: false,
                },
            )
        })
        .chain(time_target)
    {
        match targets.get_mut(column) {
            Some(t @ None) => *t = Some(target),
            // A column read twice (as two channels, or as a channel and the time) is read
            // without shapes.
            _ => single = false,
        }
    }
    let way = ShortWay {
        data,
        delim: sniffed.dialect.delimiter,
        label_guard,
        need: &need,
        time: short_time,
        sel: &sel,
        targets: &targets,
        shapes: single,
    };
    let mut scratch = Scratch {
        raw: vec![0.0; ncols],
        shape: RowShape::default(),
        retry: 0,
        batch: Batch {
            values: [0.0; BATCH * BATCH_SLOTS],
            time_digits: [0; BATCH],
            time_decimals: [NO_DIGITS; BATCH],
            rows: 0,
            channels: sel.len(),
        },
    };
    // The time column, with a bracket for its median step from a sample of the file's rows.
    let bracket = match short_time {
        Some((column, gain)) if short_way => way.step_bracket(&mut scratch.raw, mark, column, gain),
        _ => None,
    };
    let mut times = Times::new(short_time.map_or(1.0, |(_, gain)| gain), bracket, estimate);
    // The csv crate reads every row the short way does not take. `pos` is where in `data` the
    // next record begins; the csv reader began at `rdr_base` and is `synced` when its next
    // record is at `pos` (after rows read the short way it is started again there).
    let mut rdr = reader(data, delimiter);
    let mut rdr_base = 0usize;
    let mut synced = true;
    let mut pos = 0usize;
    let mut rec = csv::ByteRecord::new();
    let mut rows = 0usize;
    let mut records = 0usize;
    let mut prev_t = f64::NEG_INFINITY;
    let mut prev_step = f64::NAN;
    let mut counter = LineCounter {
        text,
        at: 0,
        line: 1,
        prev_cr: false,
    };
    // After an empty line the csv crate's position is that line's break: the record begins
    // after the breaks.
    // (A record's byte lies inside `data`, so the sum stays inside `text`: no overflow.)
    let place = |offset: usize| line_at(text, record_start(text, offset));
    let too_many_rows = |offset: usize| {
        LogError::new(
            source,
            LogErrorKind::TooManyRows {
                max_rows: limits.max_rows,
            },
        )
        .at_line(place(offset))
    };
    let mut done: Vec<Extent> = Vec::new();
    let mut current: Option<Extent> = None;
    let mut gap: Option<Gap> = None;
    // A block begun by the clock starting again is one when a second row follows; until then
    // this is the error of time going back.
    let mut restart_error: Option<LogError> = None;
    // Stamps carry dates, whose changes begin sessions: only a numeric clock (or none) takes
    // the plain row's short way.
    let plain_clock = !matches!(timer, Some((_, _, Clocked::Stamps { .. })));
    // Whether the next row may take the short way: inside the block being read, no gap or
    // unconfirmed restart pending. Set by the full path, which alone changes those.
    let mut in_plain_block = false;
    let mut dropped: Vec<usize> = Vec::new();
    let mut dropped_lines: Vec<usize> = Vec::new();
    let mut dup_error: Option<LogError> = None;
    let mut dup_time = String::new();
    loop {
        // Nearly every row is a plain one inside the block being read: as wide as the header,
        // no word first, its time after the last, no quotes. Such rows are read here straight
        // from their lines, as many as come one after another, without the csv crate and
        // without the bookkeeping of blocks, gaps and restarts; the first row that is not goes
        // to the csv crate and the full path below, which parse it again and say what is wrong.
        if in_plain_block
            && short_way
            && let Some(block) = current.as_mut()
        {
            // The row over the limit is read, then refused.
            let limit = limits.max_rows.saturating_sub(rows).saturating_add(1);
            let run = way.rows(
                &mut pos,
                &mut scratch,
                &mut cols,
                &mut times,
                &mut mark,
                prev_t,
                limit,
            );
            if run.rows > 0 {
                synced = false;
                records += run.rows;
                rows += run.rows;
                let offset = start + run.last_line;
                if rows > limits.max_rows {
                    return Err(too_many_rows(offset));
                }
                block.rows += run.rows;
                block.last_offset = offset;
                if timer.is_some() {
                    prev_step = run.last_t - run.before_t;
                    block.last_t = run.last_t;
                    prev_t = run.last_t;
                }
            }
        }
        if !synced {
            // The csv crate drops a UTF-8 BOM at the start of what it reads. One at the start
            // of a line inside the file is a bad field, as it is to a reader of the whole file,
            // so the reader starts at the line break before it.
            let from = if pos > 0
                && data
                    .get(pos..)
                    .is_some_and(|d| d.starts_with(b"\xEF\xBB\xBF"))
            {
                pos - 1
            } else {
                pos
            };
            rdr = reader(data.get(from..).unwrap_or(&[]), delimiter);
            rdr_base = from;
            synced = true;
        }
        match rdr.read_byte_record(&mut rec) {
            Ok(true) => {}
            Ok(false) => break,
            Err(e) => {
                return Err(LogError::new(
                    source,
                    LogErrorKind::NotText {
                        reason: format!("unreadable CSV: {e}"),
                    },
                ));
            }
        }
        pos = rdr_base.saturating_add(rdr.position().byte() as usize);
        if rec.get(0).is_none_or(|f| trim(f).is_empty()) && is_blank(&rec) {
            continue;
        }
        records += 1;
        // Where the record is, for the block's lines: made exact (past the breaks of empty
        // lines) only where a line is counted.
        // (A record's byte lies inside `data`, so the sum stays inside `text`: no overflow.)
        let offset = start + rdr_base + rec.position().map_or(0, |p| p.byte() as usize);

        // A plain row the short way did not take (quoted fields): the same without the line.
        if in_plain_block
            && rec.len() == ncols
            && !(label_guard && rec.get(0).is_some_and(starts_with_letter))
            && let Some(block) = current.as_mut()
            && let Some(t) = plain_row(&rec, &timer, &sel, &mut cols, &mut mark, prev_t)
        {
            rows += 1;
            if rows > limits.max_rows {
                return Err(too_many_rows(offset));
            }
            block.rows += 1;
            block.last_offset = offset;
            if timer.is_some() {
                prev_step = t - prev_t;
                block.last_t = t;
                prev_t = t;
                times.push(t);
            }
            continue;
        }
        in_plain_block = false;

        // Whether the row is data, a line between blocks, or a bad row.
        let mut not_data: Option<NotData> = None;
        let len = rec.len();
        if label_guard
            && rec.get(0).is_some_and(starts_with_letter)
            && rec.get(0).is_some_and(is_word)
        {
            not_data = Some(NotData::Separator {
                ragged: None,
                label: (!is_wordy(&rec, comma_ok)).then(|| {
                    LogError::new(
                        source,
                        LogErrorKind::NotANumber {
                            found: text_of(rec.get(0).unwrap_or(&[])),
                            decimal_comma: mark == DecimalMark::Comma,
                        },
                    )
                    .at_line(place(offset))
                    .at_column(0, sniffed.headers.first().map_or("", String::as_str))
                }),
            });
        } else if len != ncols {
            let extra_blank = len > ncols && rec.iter().skip(ncols).all(|f| trim(f).is_empty());
            if !extra_blank {
                let error = LogError::new(
                    source,
                    LogErrorKind::RaggedRow {
                        expected: ncols,
                        found: len,
                    },
                )
                .at_line(place(offset));
                not_data = Some(match classify(&rec, comma_ok, error) {
                    // A row of numbers of another width: a summary line between blocks if a
                    // header follows, else this error.
                    NotData::Error(e) if current.is_some() => NotData::Separator {
                        label: None,
                        ragged: Some(e),
                    },
                    other => other,
                });
            }
        }

        // The time, and whether the row begins a block.
        let mut restart: Option<BlockStart> = None;
        let mut unconfirmed: Option<LogError> = None;
        let mut repeated = false;
        let mut t_value = f64::NAN;
        if not_data.is_none()
            && let Some((column, header, clocked)) = &mut timer
        {
            let field = rec.get(*column).unwrap_or(&[]);
            let fail = |kind| {
                LogError::new(source, kind)
                    .at_line(place(offset))
                    .at_column(*column, header)
            };
            let parsed = match clocked {
                Clocked::Numbers { gain } => match parse_number(field, &mut mark) {
                    Err(_) => Err(fail(LogErrorKind::NotANumber {
                        found: text_of(field),
                        decimal_comma: mark == DecimalMark::Comma,
                    })),
                    Ok(raw) if !(raw * *gain).is_finite() => Err(fail(LogErrorKind::NonFinite {
                        found: text_of(field),
                    })),
                    Ok(raw) => Ok(raw * *gain),
                },
                Clocked::Stamps {
                    clock,
                    first,
                    first_line,
                    date_column,
                    joined,
                    ..
                } => {
                    if let Some(d) = date_column {
                        joined.clear();
                        joined.extend_from_slice(trim(rec.get(*d).unwrap_or(&[])));
                        joined.push(b' ');
                        joined.extend_from_slice(trim(field));
                    }
                    let stamp: &[u8] = if date_column.is_some() { joined } else { field };
                    clock
                        .seconds(stamp)
                        .map_err(|e| fail(stamp_error(e, stamp, clock, first, *first_line, true)))
                }
            };
            match parsed {
                Err(e) => not_data = Some(classify(&rec, comma_ok, e)),
                Ok(v) => {
                    t_value = v;
                    let (block_rows, block_first) = current
                        .as_ref()
                        .map_or((0, f64::NAN), |c| (c.rows, c.first_t));
                    let date_changed = match clocked {
                        Clocked::Stamps {
                            date_column,
                            previous_date,
                            joined,
                            ..
                        } => {
                            let date = match date_column {
                                Some(_) => date_part(joined),
                                None => date_part(trim(field)),
                            };
                            let changed = (!previous_date.is_empty() && previous_date != date)
                                .then(|| (text_of(previous_date), text_of(date)));
                            if changed.is_some() || previous_date.is_empty() {
                                previous_date.clear();
                                previous_date.extend_from_slice(date);
                            }
                            changed
                        }
                        Clocked::Numbers { .. } => None,
                    };
                    let step = v - prev_t;
                    if gap.is_some() || block_rows == 0 {
                        // The first row of a block: its own clock.
                    } else if v <= prev_t && block_rows >= 2 && v <= block_first {
                        restart = Some(BlockStart::TimeRestart);
                        // Only a restart when the new block goes on; else time went back.
                        unconfirmed = Some(fail(clocked.going_back(field, prev_t, v)));
                    } else if let Some((from, to)) = date_changed
                        && block_rows >= 2
                        && step > 1.0
                        && step > SESSION_PAUSE * prev_step
                    {
                        restart = Some(BlockStart::DateChange { from, to });
                    } else if v == prev_t {
                        // An event mark beside a reading, or stamps with too few digits:
                        // which, the count of them in the block says (after the pass).
                        repeated = true;
                    } else if v <= prev_t {
                        return Err(fail(clocked.going_back(field, prev_t, v)));
                    }
                }
            }
        }

        // The channels, for a row of the block read.
        let begins = current.is_some() && (gap.is_some() || restart.is_some());
        let row_block = done.len() + usize::from(begins);
        if repeated {
            if row_block == target {
                if dup_error.is_none()
                    && let Some((column, header, clocked)) = &timer
                {
                    let field = rec.get(*column).unwrap_or(&[]);
                    dup_error = Some(
                        LogError::new(source, clocked.going_back(field, prev_t, t_value))
                            .at_line(place(offset))
                            .at_column(*column, header),
                    );
                    dup_time = text_of(field);
                }
                dropped.push(records - 1);
                if dropped_lines.len() < 5 {
                    dropped_lines.push(counter.record_line(offset));
                }
            }
            continue;
        }
        let mut failed_at = None;
        if not_data.is_none() && row_block == target {
            for (k, (s, col)) in sel.iter().zip(cols.iter_mut()).enumerate() {
                let field = rec.get(s.column).unwrap_or(&[]);
                let fail = |kind| {
                    LogError::new(source, kind)
                        .at_line(place(offset))
                        .at_column(s.column, &s.header)
                };
                let v = match parse_number(field, &mut mark) {
                    Ok(raw) => raw * s.gain + s.offset,
                    Err(NumberError::Empty | NumberError::Invalid) => {
                        let e = fail(LogErrorKind::NotANumber {
                            found: text_of(field),
                            decimal_comma: mark == DecimalMark::Comma,
                        });
                        not_data = Some(classify(&rec, comma_ok, e));
                        failed_at = Some(k);
                        break;
                    }
                };
                if !v.is_finite() {
                    return Err(fail(LogErrorKind::NonFinite {
                        found: text_of(field),
                    }));
                }
                col.push(v);
            }
            // The columns before the one that failed took this row's values: not a row after all.
            if let Some(k) = failed_at {
                for c in cols.iter_mut().take(k) {
                    c.pop();
                }
            }
        }

        match not_data {
            Some(NotData::Error(e)) => return Err(e),
            Some(NotData::Separator { label, ragged }) => {
                if gap.is_none()
                    && let Some(c) = current.as_mut()
                {
                    c.last_line = counter.record_line(c.last_offset);
                }
                let line = counter.record_line(offset);
                match gap.as_mut() {
                    Some(g) => {
                        g.lines += 1;
                        g.last_line = line;
                        g.label_error = None;
                        if ragged.is_none() && is_wordy(&rec, comma_ok) {
                            g.ragged_error = None;
                        }
                    }
                    None => {
                        gap = Some(Gap {
                            first_line: line,
                            last_line: line,
                            text: line_text(&rec),
                            lines: 1,
                            header: None,
                            same_columns: true,
                            own_header_at: None,
                            label_error: label,
                            ragged_error: ragged,
                        });
                    }
                }
                if let Some(g) = gap.as_mut()
                    && g.header.is_none()
                {
                    if same_header(&rec) {
                        g.header = Some(line);
                    } else if rec.iter().filter(|f| !trim(f).is_empty()).count() * 2 > ncols
                        && is_wordy(&rec, comma_ok)
                        && !is_units(&rec)
                    {
                        g.header = Some(line);
                        g.same_columns = false;
                        g.own_header_at = Some(record_start(text, offset));
                    }
                }
                continue;
            }
            None => {}
        }

        // A data row.
        rows += 1;
        if rows > limits.max_rows {
            return Err(too_many_rows(offset));
        }
        let line_of_last =
            |c: &Extent, counter: &mut LineCounter| counter.record_line(c.last_offset);
        if let Some(g) = gap.take() {
            if let Some(e) = g.label_error.filter(|_| current.is_some()) {
                return Err(e);
            }
            if let Some(e) = g.ragged_error {
                return Err(e);
            }
            if let Some(e) = restart_error.take() {
                return Err(e);
            }
            if let Some(c) = current.take() {
                done.push(c);
            }
            let mut next = Extent::new(
                BlockStart::Lines {
                    line: g.first_line,
                    text: g.text,
                    header: g.header,
                    same_columns: g.same_columns,
                },
                counter.record_line(offset),
                records - 1,
            );
            next.own_header_at = g.own_header_at;
            current = Some(next);
            prev_step = f64::NAN;
        } else if let Some(why) = restart {
            if let Some(e) = restart_error.take() {
                return Err(e);
            }
            restart_error = unconfirmed;
            if let Some(mut c) = current.take() {
                c.last_line = line_of_last(&c, &mut counter);
                done.push(c);
            }
            current = Some(Extent::new(why, counter.record_line(offset), records - 1));
            prev_step = f64::NAN;
        } else if current.is_none() {
            current = Some(Extent::new(
                BlockStart::File,
                counter.record_line(offset),
                records - 1,
            ));
        } else {
            prev_step = t_value - prev_t;
        }
        let in_target = done.len() == target;
        let Some(block) = current.as_mut() else {
            continue;
        };
        block.rows += 1;
        if block.rows >= 2 {
            restart_error = None;
        }
        block.last_offset = offset;
        if let Some((column, _, clocked)) = &mut timer {
            if block.rows == 1 {
                block.first_t = t_value;
            }
            block.last_t = t_value;
            if let Clocked::Stamps {
                previous,
                date_column,
                joined,
                ..
            } = clocked
            {
                let field = rec.get(*column).unwrap_or(&[]);
                let stamp = match date_column {
                    Some(_) => text_of(joined),
                    None => text_of(field),
                };
                if in_target && first_stamp.is_none() {
                    first_stamp = Some(stamp.clone());
                }
                match block.stamps.as_mut() {
                    None => block.stamps = Some((stamp.clone(), stamp)),
                    Some((_, last)) => *last = stamp,
                }
                previous.clear();
                previous.extend_from_slice(if date_column.is_some() {
                    joined
                } else {
                    trim(field)
                });
            }
            prev_t = t_value;
            if in_target {
                times.push(t_value);
            }
        }
        in_plain_block = plain_clock && gap.is_none() && restart_error.is_none() && in_target;
    }
    if let Some(e) = restart_error {
        return Err(e);
    }
    // The last block's last line is only shown when there are several (it costs a count of
    // the file's line breaks).
    if let Some(c) = current.as_mut()
        && (!done.is_empty() || gap.is_some())
    {
        c.last_line = counter.record_line(c.last_offset);
    }
    if let Some(e) = gap.as_mut().and_then(|g| g.ragged_error.take()) {
        return Err(e);
    }
    let trailing = gap.map(|g| (g.first_line, g.last_line, g.text));
    done.extend(current);
    if let Some((
        column,
        header,
        Clocked::Stamps {
            clock,
            first,
            first_line,
            ..
        },
    )) = &timer
        && let Err(e) = clock.finish()
    {
        return Err(LogError::new(
            source,
            stamp_error(e, first.as_bytes(), clock, first, *first_line, false),
        )
        .at_line(*first_line)
        .at_column(*column, header));
    }
    let (rows, records_before) = done
        .get(target)
        .map_or((0, 0), |b| (b.rows, b.records_before));
    if let Some(e) = dup_error
        && dropped.len().saturating_mul(DUPLICATE_ONE_IN) > rows + dropped.len()
    {
        return Err(e);
    }
    Ok(Body {
        dropped,
        dropped_lines,
        dropped_time: dup_time,
        records_before,
        time: timer.map(|_| times),
        values: cols,
        rows,
        mark,
        first_stamp,
        blocks: done,
        trailing,
    })
}

/// The length of the field at the start of `b` (up to the delimiter, a line break or the end);
/// `None` at a quote, which only the csv crate reads.
#[inline]
fn field_len(b: &[u8], delim: u8) -> Option<usize> {
    for (i, &c) in b.iter().enumerate() {
        if c == delim || c == b'\n' || c == b'\r' {
            return Some(i);
        }
        if c == b'"' {
            return None;
        }
    }
    Some(b.len())
}

/// Values of rows read the short way, column by column, before they join the columns: a copy
/// of 64 rows per column costs less than a push to each column per row.
struct Batch {
    /// Column `j`'s values at `j * BATCH..`: the channels', then the time's.
    values: [f64; BATCH * BATCH_SLOTS],
    /// The digits and decimals of each row's time, where a shape read it ([`NO_DIGITS`]).
    time_digits: [i64; BATCH],
    time_decimals: [u8; BATCH],
    rows: usize,
    channels: usize,
}

impl Batch {
    #[inline(always)]
    fn set(&mut self, column: usize, value: f64) {
        if let Some(v) = self.values.get_mut(column * BATCH + self.rows) {
            *v = value;
        }
    }

    fn flush(&mut self, cols: &mut [Vec<f64>], times: &mut Times, timed: bool) {
        let rows = self.rows;
        let column = |j: usize| self.values.get(j * BATCH..j * BATCH + rows).unwrap_or(&[]);
        for (j, col) in cols.iter_mut().enumerate().take(self.channels) {
            col.extend_from_slice(column(j));
        }
        if timed {
            times.extend(
                column(self.channels),
                self.time_digits.get(..rows).unwrap_or(&[]),
                self.time_decimals.get(..rows).unwrap_or(&[]),
            );
        }
        self.rows = 0;
    }
}

/// The short way's scratch: the parsed fields of a row by column, the shape of the rows, the
/// rows to go before the shape of a row that did not have it is taken, and the batch.
struct Scratch {
    raw: Vec<f64>,
    shape: RowShape,
    retry: usize,
    batch: Batch,
}

/// Rows read the short way one after another.
struct Run {
    rows: usize,
    /// Where the last one's line begins in the data.
    last_line: usize,
    /// Its time and the time before it (as the run began, for a run of one row).
    last_t: f64,
    before_t: f64,
}

/// How the short way reads plain rows: straight from their lines, as the csv crate would split
/// them. A plain row has no quote, exactly `need.len()` fields, every needed field a number (in
/// the file's decimal mark), the time a number after the last, every channel finite.
struct ShortWay<'a> {
    data: &'a [u8],
    delim: u8,
    label_guard: bool,
    need: &'a [bool],
    /// The time column and its gain to seconds, when there is one (of numbers).
    time: Option<(usize, f64)>,
    sel: &'a [Sel],
    /// Per column, where its value goes in a batch row (parsed columns).
    targets: &'a [Option<Target>],
    /// Whether rows are read by their shape too.
    shapes: bool,
}

impl ShortWay<'_> {
    /// The plain rows from `*pos` on (each after any empty lines before it), as many as come
    /// one after another, at most `limit`: their channels' values pushed to `cols`, their times
    /// to `times`, `*pos` moved past them and `mark` settled by them. Stops at the first row
    /// that is not plain, leaving it and the mark as they were.
    #[allow(clippy::too_many_arguments)]
    fn rows(
        &self,
        pos: &mut usize,
        scratch: &mut Scratch,
        cols: &mut [Vec<f64>],
        times: &mut Times,
        mark: &mut DecimalMark,
        prev_t: f64,
        limit: usize,
    ) -> Run {
        let mut run = Run {
            rows: 0,
            last_line: 0,
            last_t: prev_t,
            before_t: prev_t,
        };
        let Scratch {
            raw,
            shape,
            retry,
            batch,
        } = scratch;
        let timed = self.time.is_some();
        let time_slot = timed.then_some(batch.channels);
        let (mut prev_t, mut before_t) = (prev_t, prev_t);
        while run.rows < limit {
            // Rows of the last row's shape.
            if shape.is_set() {
                let read = shape.read_rows(
                    self.data,
                    pos,
                    &mut batch.values,
                    &mut batch.time_digits,
                    &mut batch.time_decimals,
                    &mut batch.rows,
                    time_slot,
                    &mut prev_t,
                    &mut before_t,
                    limit - run.rows,
                );
                if read > 0 {
                    shape.hits += read;
                    run.rows += read;
                    run.last_line = *pos - shape.len() + shape.lead();
                    if batch.rows == BATCH {
                        batch.flush(cols, times, timed);
                    }
                    continue;
                }
            }
            // A row byte by byte.
            let mut m = *mark;
            let Some((line, next)) = self.fields(*pos, raw, &mut m) else {
                break;
            };
            let t = match self.time {
                Some((column, gain)) => {
                    let Some(&raw_t) = raw.get(column) else { break };
                    let t = raw_t * gain;
                    // Also false for NaN; an infinite time is refused on the full path.
                    if !(t > prev_t && t.is_finite()) {
                        break;
                    }
                    t
                }
                None => f64::NAN,
            };
            let mut finite = true;
            for (j, s) in self.sel.iter().enumerate() {
                let v = raw
                    .get(s.column)
                    .map_or(f64::NAN, |raw| raw * s.gain + s.offset);
                finite &= v.is_finite();
                batch.set(j, v);
            }
            if !finite {
                break;
            }
            if timed {
                batch.set(batch.channels, t);
                if let Some(d) = batch.time_decimals.get_mut(batch.rows) {
                    *d = NO_DIGITS;
                }
            }
            batch.rows += 1;
            if batch.rows == BATCH {
                batch.flush(cols, times, timed);
            }
            *mark = m;
            if self.shapes && (shape.hits >= 2 || *retry == 0) {
                // Rows of ever other shapes try a shape again only now and then.
                shape.take(self.data, *pos, next, self.need, self.targets, self.delim);
                *retry = 16;
            } else {
                *retry = retry.saturating_sub(1);
            }
            run.rows += 1;
            run.last_line = line;
            before_t = prev_t;
            prev_t = t;
            *pos = next;
        }
        batch.flush(cols, times, timed);
        run.last_t = prev_t;
        run.before_t = before_t;
        run
    }

    /// A bracket for the median step of the time column (`column`, `gain`): two steps, as
    /// bits, around the middle of the steps of pairs of rows read from lines spread over the
    /// data. `None` for data too short to be worth it or too few steps read.
    fn step_bracket(
        &self,
        raw: &mut [f64],
        mark: DecimalMark,
        column: usize,
        gain: f64,
    ) -> Option<(u64, u64)> {
        const SAMPLE: usize = 1024;
        const WINDOW: usize = 64;
        let len = self.data.len();
        if len < 1 << 16 {
            return None;
        }
        let mut sample = Vec::with_capacity(SAMPLE);
        let mut time_at = |pos: usize, m: &mut DecimalMark| {
            let (_, next) = self.fields(pos, raw, m)?;
            Some((*raw.get(column)? * gain, next))
        };
        for k in 0..SAMPLE {
            let at = k * (len / SAMPLE);
            let Some(line) = self
                .data
                .get(at..)
                .and_then(|d| d.iter().position(|&b| b == b'\n'))
            else {
                continue;
            };
            let mut m = mark;
            let Some((t1, next)) = time_at(at + line + 1, &mut m) else {
                continue;
            };
            let Some((t2, _)) = time_at(next, &mut m) else {
                continue;
            };
            let step = t2 - t1;
            if step > 0.0 && step.is_finite() {
                sample.push(step.to_bits());
            }
        }
        if sample.len() < SAMPLE / 2 {
            return None;
        }
        sample.sort_unstable();
        let (mid, window) = (sample.len() / 2, sample.len() * WINDOW / SAMPLE);
        Some((*sample.get(mid - window)?, *sample.get(mid + window)?))
    }

    /// The fields of the plain row whose reading begins at `pos`, byte by byte: each needed
    /// field's number into `raw` at its column, the mark settled in `mark`. Returns where the
    /// line begins and where the next record may begin; `None` when the row is not plain.
    #[inline]
    fn fields(
        &self,
        pos: usize,
        raw: &mut [f64],
        mark: &mut DecimalMark,
    ) -> Option<(usize, usize)> {
        let (data, delim) = (self.data, self.delim);
        let mut p = pos;
        while let Some(b'\n' | b'\r') = data.get(p) {
            p += 1;
        }
        if p >= data.len() {
            return None;
        }
        let line_start = p;
        let last = self.need.len().checked_sub(1)?;
        for (c, &needed) in self.need.iter().enumerate() {
            let rest = data.get(p..)?;
            let len = if needed {
                let (v, len) = match fast_field(rest, delim) {
                    Some((v, seen, len)) => {
                        if let Some(seen) = seen {
                            accept_mark(seen, mark).ok()?;
                        }
                        (v, len)
                    }
                    None => {
                        let len = field_len(rest, delim)?;
                        (parse_number(rest.get(..len)?, mark).ok()?, len)
                    }
                };
                *raw.get_mut(c)? = v;
                len
            } else {
                let len = field_len(rest, delim)?;
                if c == 0 && self.label_guard && starts_with_letter(rest.get(..len)?) {
                    return None;
                }
                len
            };
            p += len;
            match data.get(p) {
                Some(&b) if b == delim && c < last => p += 1,
                None if c == last => {}
                Some(b'\n' | b'\r') if c == last => p += 1,
                _ => return None,
            }
        }
        Some((line_start, p))
    }
}

/// A plain row's time (NaN without a time column) when it is a number after `prev_t` and every
/// planned channel parses to a finite value, each pushed to its column; `None`, with the columns
/// as they were, when the row needs the full path.
#[inline]
fn plain_row(
    rec: &csv::ByteRecord,
    timer: &Option<(usize, &str, Clocked)>,
    sel: &[Sel],
    cols: &mut [Vec<f64>],
    mark: &mut DecimalMark,
    prev_t: f64,
) -> Option<f64> {
    let t = match timer {
        Some((column, _, Clocked::Numbers { gain })) => {
            let t = parse_number(rec.get(*column)?, mark).ok()? * gain;
            // Also false for NaN; an infinite time is refused on the full path.
            if !(t > prev_t && t.is_finite()) {
                return None;
            }
            t
        }
        Some((_, _, Clocked::Stamps { .. })) => return None,
        None => f64::NAN,
    };
    for (k, (s, col)) in sel.iter().zip(cols.iter_mut()).enumerate() {
        let v = rec
            .get(s.column)
            .and_then(|field| parse_number(field, mark).ok())
            .map(|raw| raw * s.gain + s.offset)
            .filter(|v| v.is_finite());
        match v {
            Some(v) => col.push(v),
            None => {
                for c in cols.iter_mut().take(k) {
                    c.pop();
                }
                return None;
            }
        }
    }
    Some(t)
}

/// The error for a stamp `field` the clock did not read.
fn stamp_error(
    e: StampError,
    field: &[u8],
    clock: &Clock,
    first: &str,
    first_line: usize,
    at_change: bool,
) -> LogErrorKind {
    LogErrorKind::BadStamp(Box::new(match e {
        StampError::Mismatch => StampProblem::Mismatch {
            found: text_of(field),
            format: clock.describe(),
            first: first.to_owned(),
            first_line,
        },
        StampError::Invalid(reason) => StampProblem::Invalid {
            found: text_of(field),
            reason,
        },
        StampError::Ambiguous => StampProblem::AmbiguousDateOrder {
            found: text_of(field),
            readings: stamp::readings(field).unwrap_or_default(),
            at_change,
        },
    }))
}

/// The 1-based file line of data row `row` (0-based, blank rows not counted), for messages
/// about rows found after the pass (gaps in time). Reads the rows again: only on errors.
pub(crate) fn line_of_row(text: &[u8], sniffed: &Sniffed, row: usize) -> Option<usize> {
    let start = sniffed.data_start.min(text.len());
    let mut rdr = reader(text.get(start..)?, sniffed.dialect.delimiter);
    let mut rec = csv::ByteRecord::new();
    let mut n = 0usize;
    while rdr.read_byte_record(&mut rec).ok()? {
        if is_blank(&rec) {
            continue;
        }
        if n == row {
            let offset = usize::try_from(rec.position()?.byte()).ok()?;
            return Some(line_at(text, start.saturating_add(offset)));
        }
        n += 1;
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_line_counter_counts_as_line_at_does() {
        let text = b"a\nb\r\nc\rd\r\r\n\ne\r";
        for step in 1..4 {
            let mut counter = LineCounter {
                text,
                at: 0,
                line: 1,
                prev_cr: false,
            };
            // Increasing offsets that cut between a \r and its \n too.
            for offset in (0..=text.len()).step_by(step) {
                assert_eq!(
                    counter.line(offset),
                    line_at(text, offset),
                    "step {step}, offset {offset}"
                );
            }
        }
    }
}
