//! The data rows: one pass with the `csv` crate over a reused [`csv::ByteRecord`], parsing only
//! the planned columns straight from bytes into SI.

use super::columns::Plan;
use super::dialect::{Sniffed, line_at};
use super::error::LogError;
use super::number::{DecimalMark, NumberError, parse_number, trim};
use super::{Limits, LogErrorKind};

/// The planned columns, read.
#[derive(Debug)]
pub(crate) struct Body {
    /// Seconds, strictly increasing, when there is a time column.
    pub time: Option<Vec<f64>>,
    /// SI values, in the plan's channel order.
    pub values: Vec<Vec<f64>>,
    /// Data rows read.
    pub rows: usize,
    /// The decimal mark as it ended up.
    pub mark: DecimalMark,
}

/// One column to parse: into `slot` (0 is time when there is a time column).
struct Sel {
    column: usize,
    gain: f64,
    offset: f64,
    header: String,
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
    let mut sel: Vec<Sel> = Vec::new();
    if let Some(t) = &plan.time {
        sel.push(Sel {
            column: t.column,
            gain: t.gain,
            offset: 0.0,
            header: t.header.clone(),
        });
    }
    for p in &plan.channels {
        sel.push(Sel {
            column: p.column,
            gain: p.gain,
            offset: p.offset,
            header: p.header.clone(),
        });
    }
    let has_time = plan.time.is_some();

    // Reserve for the rows the sniffed ones suggest, so the columns do not grow by doubling.
    let estimate = (data.len() as f64 / sniffed.row_bytes.max(1.0) * 1.02) as usize + 16;
    let estimate = estimate
        .min(limits.max_rows.saturating_add(1))
        .min(data.len() / 2 + 16);
    let mut cols: Vec<Vec<f64>> = sel.iter().map(|_| Vec::with_capacity(estimate)).collect();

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
        for (slot, (s, col)) in sel.iter().zip(cols.iter_mut()).enumerate() {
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
                        found: String::from_utf8_lossy(trim(field)).into_owned(),
                        decimal_comma: mark == DecimalMark::Comma,
                    }));
                }
            };
            let v = raw * s.gain + s.offset;
            if !v.is_finite() {
                return Err(fail(LogErrorKind::NonFinite {
                    found: String::from_utf8_lossy(trim(field)).into_owned(),
                }));
            }
            if has_time && slot == 0 {
                if v == prev_t {
                    return Err(fail(LogErrorKind::DuplicateTime { time: v }));
                }
                if v < prev_t {
                    return Err(fail(LogErrorKind::TimeNotIncreasing {
                        previous: prev_t,
                        this: v,
                    }));
                }
                prev_t = v;
            }
            col.push(v);
        }
    }
    let time = if has_time && !cols.is_empty() {
        Some(cols.remove(0))
    } else {
        None
    };
    Ok(Body {
        time,
        values: cols,
        rows,
        mark,
    })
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
