//! The data rows: one pass with the `csv` crate over a reused [`csv::ByteRecord`], parsing only
//! the planned columns straight from bytes into SI, and the time column into seconds (numbers,
//! or date-time stamps through a [`Clock`]), checked to increase as it is read.

use super::columns::{Plan, TimeKind};
use super::dialect::{Sniffed, line_at};
use super::error::{LogError, StampProblem};
use super::number::{DecimalMark, NumberError, parse_number, trim};
use super::stamp::{self, Clock, StampError};
use super::{Limits, LogErrorKind};

/// The planned columns, read.
#[derive(Debug)]
pub(crate) struct Body {
    /// Seconds, strictly increasing, when there is a time column (since the first stamp, for
    /// date-time stamps).
    pub time: Option<Vec<f64>>,
    /// SI values, in the plan's channel order.
    pub values: Vec<Vec<f64>>,
    /// Data rows read.
    pub rows: usize,
    /// The decimal mark as it ended up.
    pub mark: DecimalMark,
    /// The first date-time stamp as written, when the time column holds stamps.
    pub first_stamp: Option<String>,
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
    },
}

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

/// Read the rows after the header.
pub(crate) fn read(
    source: &str,
    text: &[u8],
    sniffed: &Sniffed,
    plan: &Plan,
    limits: &Limits,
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
            } => Clocked::Stamps {
                clock: clock.clone(),
                first: first.clone(),
                first_line: *first_line,
                previous: Vec::new(),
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
    let mut times: Vec<f64> = Vec::with_capacity(if timer.is_some() { estimate } else { 0 });
    let mut first_stamp = None;

    let ncols = plan.ncols;
    let mut mark = sniffed.mark;
    let mut rdr = reader(data, sniffed.dialect.delimiter);
    let mut rec = csv::ByteRecord::new();
    let mut rows = 0usize;
    let mut prev_t = f64::NEG_INFINITY;
    let place = |rec: &csv::ByteRecord| {
        let offset = rec
            .position()
            .map_or(0, |p| usize::try_from(p.byte()).unwrap_or(usize::MAX));
        line_at(text, start.saturating_add(offset))
    };
    loop {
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
        let len = rec.len();
        if rec.get(0).is_none_or(|f| trim(f).is_empty()) && is_blank(&rec) {
            continue;
        }
        if len != ncols {
            let extra_blank = len > ncols && rec.iter().skip(ncols).all(|f| trim(f).is_empty());
            if !extra_blank {
                return Err(LogError::new(
                    source,
                    LogErrorKind::RaggedRow {
                        expected: ncols,
                        found: len,
                    },
                )
                .at_line(place(&rec)));
            }
        }
        rows += 1;
        if rows > limits.max_rows {
            return Err(LogError::new(
                source,
                LogErrorKind::TooManyRows {
                    max_rows: limits.max_rows,
                },
            )
            .at_line(place(&rec)));
        }
        if let Some((column, header, clocked)) = &mut timer {
            let field = rec.get(*column).unwrap_or(&[]);
            let fail = |kind| {
                LogError::new(source, kind)
                    .at_line(place(&rec))
                    .at_column(*column, header)
            };
            let v = match clocked {
                Clocked::Numbers { gain } => {
                    let raw = parse_number(field, &mut mark).map_err(|_| {
                        fail(LogErrorKind::NotANumber {
                            found: text_of(field),
                            decimal_comma: mark == DecimalMark::Comma,
                        })
                    })?;
                    let v = raw * *gain;
                    if !v.is_finite() {
                        return Err(fail(LogErrorKind::NonFinite {
                            found: text_of(field),
                        }));
                    }
                    v
                }
                Clocked::Stamps {
                    clock,
                    first,
                    first_line,
                    ..
                } => clock
                    .seconds(field)
                    .map_err(|e| fail(stamp_error(e, field, clock, first, *first_line, true)))?,
            };
            let stamps = match clocked {
                Clocked::Stamps { previous, .. } => Some(previous),
                Clocked::Numbers { .. } => None,
            };
            if v <= prev_t {
                let this = stamps.as_ref().map(|_| text_of(field));
                return Err(fail(if v == prev_t {
                    LogErrorKind::DuplicateTime {
                        time: v,
                        stamp: this,
                    }
                } else {
                    LogErrorKind::TimeNotIncreasing {
                        previous: prev_t,
                        this: v,
                        stamps: stamps.zip(this).map(|(p, t)| Box::new((text_of(p), t))),
                    }
                }));
            }
            if let Some(previous) = stamps {
                if first_stamp.is_none() {
                    first_stamp = Some(text_of(field));
                }
                previous.clear();
                previous.extend_from_slice(trim(field));
            }
            prev_t = v;
            times.push(v);
        }
        for (s, col) in sel.iter().zip(cols.iter_mut()) {
            let field = rec.get(s.column).unwrap_or(&[]);
            let fail = |kind| {
                LogError::new(source, kind)
                    .at_line(place(&rec))
                    .at_column(s.column, &s.header)
            };
            let raw = match parse_number(field, &mut mark) {
                Ok(v) => v,
                Err(NumberError::Empty | NumberError::Invalid) => {
                    return Err(fail(LogErrorKind::NotANumber {
                        found: text_of(field),
                        decimal_comma: mark == DecimalMark::Comma,
                    }));
                }
            };
            let v = raw * s.gain + s.offset;
            if !v.is_finite() {
                return Err(fail(LogErrorKind::NonFinite {
                    found: text_of(field),
                }));
            }
            col.push(v);
        }
    }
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
    Ok(Body {
        time: timer.map(|_| times),
        values: cols,
        rows,
        mark,
        first_stamp,
    })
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
