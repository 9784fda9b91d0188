//! Which column is which channel, in which unit: the caller's mappings first, then the header
//! guesses. Required channels must resolve cleanly; a recognised optional channel that does not
//! (no unit, two candidates) is left out with a warning. In a file without a header only the
//! mapping counts. The time column holds numbers or date-time stamps, by its first value.

use super::dialect::{LogFormat, Sniffed, decode};
use super::error::{HeaderChoice, MappingProblem};
use super::names::{Guess, read_header};
use super::number::{looks_numeric, trim};
use super::stamp::{self, Clock};
use super::units::{Quantity, Unit};
use super::{
    Channel, ColumnMapping, ColumnRef, HeaderlessHint, LinearScale, LogError, LogErrorKind,
    ReadOptions, TimeColumn,
};

/// The time column to read.
#[derive(Debug, Clone)]
pub(crate) struct PlannedTime {
    pub column: usize,
    pub header: String,
    pub kind: TimeKind,
}

/// What a time column holds.
#[derive(Debug, Clone)]
pub(crate) enum TimeKind {
    /// Numbers: seconds per unit of them.
    Numbers { gain: f64 },
    /// Date-time stamps of the first row's format; its stamp and line for messages.
    Stamps {
        clock: Box<Clock>,
        first: String,
        first_line: usize,
        /// A column of dates that goes with a time-of-day column: each row's stamp is its date
        /// and its time of day joined.
        date_column: Option<usize>,
    },
}

/// Whether a file without a header can be read under `options`: `None` when the mapping names
/// every required channel (and at least one column) by index; else why not, for the message.
pub(crate) fn headerless_hint(options: &ReadOptions) -> Option<HeaderlessHint> {
    let by_index = |m: &ColumnMapping| matches!(m.column, ColumnRef::Index(_));
    if !options.mapping.iter().any(by_index) {
        return Some(HeaderlessHint::NoIndexMapping);
    }
    let unmapped: Vec<Channel> = Channel::ALL
        .into_iter()
        .filter(|c| {
            options.required.contains(c)
                && !options
                    .mapping
                    .iter()
                    .any(|m| m.channel == *c && by_index(m))
        })
        .collect();
    (!unmapped.is_empty()).then_some(HeaderlessHint::Unmapped(unmapped))
}

/// A channel to read: `si = raw · gain + offset`.
#[derive(Debug, Clone)]
pub(crate) struct Planned {
    pub channel: Channel,
    pub column: usize,
    pub header: String,
    pub unit: Unit,
    pub scale: Option<LinearScale>,
    pub gain: f64,
    pub offset: f64,
}

/// What to read from the data rows.
#[derive(Debug, Clone)]
pub(crate) struct Plan {
    pub time: Option<PlannedTime>,
    /// In [`Channel::ALL`] order.
    pub channels: Vec<Planned>,
    /// Header width.
    pub ncols: usize,
}

struct Column {
    header: String,
    guess: Option<Guess>,
    unit_text: Option<String>,
}

/// Resolve the columns of `sniffed` under `options`.
pub(crate) fn plan(
    source: &str,
    sniffed: &Sniffed,
    options: &ReadOptions,
    warnings: &mut Vec<String>,
) -> Result<Plan, LogError> {
    let header_line = sniffed.dialect.header_line;
    let headerless = sniffed.dialect.headerless;
    let headers = &sniffed.headers;
    let cols: Vec<Column> = headers
        .iter()
        .enumerate()
        .map(|(i, h)| {
            if headerless {
                return Column {
                    header: h.clone(),
                    guess: None,
                    unit_text: None,
                };
            }
            let info = read_header(h);
            let from_row = sniffed
                .units_row
                .as_ref()
                .and_then(|r| r.get(i))
                .filter(|u| !u.is_empty() && u.as_str() != "-")
                .cloned();
            // An LVM file states each channel's unit (`Y_Unit_Label`), a catman export in its
            // units row; their names are free text, where a bracket is part of the name
            // (`Excitation (Trigger)`), not a unit.
            let stated = matches!(
                sniffed.dialect.format,
                LogFormat::LabviewLvm | LogFormat::CatmanAscii
            );
            let unit_text = if stated {
                from_row.or(info.unit_text)
            } else {
                info.unit_text.or(from_row)
            };
            // An LVM file's X column is its time when it is written in seconds (lvm.rs); the
            // further X columns of `X_Columns Multi` repeat it.
            let guess = if sniffed.dialect.format != LogFormat::LabviewLvm {
                info.guess
            } else if h == "X_Value" {
                (unit_text.as_deref() == Some("s")).then_some(Guess::Time)
            } else if h.starts_with("X_Value ") {
                None
            } else {
                info.guess
            };
            Column {
                header: h.clone(),
                guess,
                unit_text,
            }
        })
        .collect();
    let at = |kind: LogErrorKind| LogError::new(source, kind).at_line(header_line);
    let at_col = |kind: LogErrorKind, i: usize| {
        at(kind).at_column(i, cols.get(i).map_or("", |c| c.header.as_str()))
    };
    let bad = |p: MappingProblem| LogError::new(source, LogErrorKind::BadMapping(Box::new(p)));
    let describe = |i: usize| {
        format!(
            "column {} {:?}",
            i + 1,
            cols.get(i).map_or("", |c| c.header.as_str())
        )
    };

    // The caller's mappings.
    let mut mapped: Vec<(usize, &ColumnMapping)> = Vec::new();
    for m in &options.mapping {
        let i = resolve(&m.column, headers).map_err(bad)?;
        if mapped.iter().any(|(j, _)| *j == i) {
            return Err(bad(MappingProblem::SameColumnTwice {
                column: describe(i),
            }));
        }
        if let Some((j, _)) = mapped.iter().find(|(_, o)| o.channel == m.channel) {
            return Err(bad(MappingProblem::SameChannelTwice {
                channel: m.channel,
                columns: vec![describe(*j), describe(i)],
            }));
        }
        if let Some(s) = &m.scale
            && s.affine().is_none()
        {
            return Err(bad(MappingProblem::BadScale {
                raw_lo: s.raw_lo,
                raw_hi: s.raw_hi,
                value_lo: s.value_lo,
                value_hi: s.value_hi,
            }));
        }
        mapped.push((i, m));
    }
    let is_mapped = |i: usize| mapped.iter().any(|(j, _)| *j == i);

    // Time.
    let time_at = match &options.time_column {
        TimeColumn::Ignore => None,
        TimeColumn::Column { column, unit } => {
            let i = resolve(column, headers).map_err(bad)?;
            if is_mapped(i) {
                return Err(bad(MappingProblem::SameColumnTwice {
                    column: describe(i),
                }));
            }
            Some((i, *unit))
        }
        TimeColumn::Auto => {
            let found: Vec<usize> = (0..cols.len())
                .filter(|&i| !is_mapped(i) && cols[i].guess == Some(Guess::Time))
                .collect();
            match found.as_slice() {
                [] => None,
                [i] => Some((*i, None)),
                many => {
                    return Err(at(LogErrorKind::AmbiguousTime {
                        columns: many.iter().map(|&i| describe(i)).collect(),
                    }));
                }
            }
        }
    };
    let time = match time_at {
        None => None,
        Some((i, unit)) => Some(planned_time(
            source, i, unit, &cols, sniffed, options, warnings,
        )?),
    };
    let time_col = time.as_ref().map(|t| t.column);

    // Channels.
    let mut channels = Vec::new();
    for channel in Channel::ALL {
        let required = options.required.contains(&channel);
        if let Some((i, m)) = mapped.iter().find(|(_, m)| m.channel == channel) {
            let resolved = channel_unit(
                channel,
                m.unit,
                cols[*i].unit_text.as_deref(),
                m.scale,
                headerless,
            )
            .map_err(|k| at_col(k, *i))?;
            for g in guessed(&cols, channel, &is_mapped, time_col) {
                warnings.push(format!(
                    "{} also looks like {}; the mapping's {} is used",
                    describe(g),
                    channel.description(),
                    describe(*i)
                ));
            }
            channels.push(planned(channel, *i, &cols, resolved, m.scale));
            continue;
        }
        let found = guessed(&cols, channel, &is_mapped, time_col);
        let i = match found.as_slice() {
            [] if required => {
                return Err(at(LogErrorKind::MissingChannel {
                    channel,
                    header: header_choice(sniffed),
                }));
            }
            [] => continue,
            [i] => *i,
            many if required => {
                return Err(at(LogErrorKind::AmbiguousChannel {
                    channel,
                    columns: many.iter().map(|&i| describe(i)).collect(),
                }));
            }
            many => {
                let names: Vec<String> = many.iter().map(|&i| describe(i)).collect();
                warnings.push(format!(
                    "{} all look like {}; none is read (map the one to use)",
                    names.join(" and "),
                    channel.description()
                ));
                continue;
            }
        };
        match channel_unit(channel, None, cols[i].unit_text.as_deref(), None, false) {
            Ok(resolved) => channels.push(planned(channel, i, &cols, resolved, None)),
            Err(kind) if required => return Err(at_col(kind, i)),
            Err(kind) => warnings.push(format!("{}: {kind}; not read", describe(i))),
        }
    }
    if channels.is_empty() {
        return Err(at(LogErrorKind::NoChannels {
            header: header_choice(sniffed),
        }));
    }
    Ok(Plan {
        time,
        channels,
        ncols: headers.len(),
    })
}

fn header_choice(sniffed: &Sniffed) -> Box<HeaderChoice> {
    Box::new(HeaderChoice {
        line: sniffed.dialect.header_line,
        columns: sniffed.headers.clone(),
        file_columns: super::file_columns(sniffed),
        why: sniffed.header_why.clone(),
    })
}

fn planned(
    channel: Channel,
    i: usize,
    cols: &[Column],
    (unit, gain, offset): (Unit, f64, f64),
    scale: Option<LinearScale>,
) -> Planned {
    Planned {
        channel,
        column: i,
        header: cols.get(i).map_or_else(String::new, |c| c.header.clone()),
        unit,
        scale,
        gain,
        offset,
    }
}

/// Unmapped columns, other than the time column, whose header names `channel`.
fn guessed(
    cols: &[Column],
    channel: Channel,
    is_mapped: &dyn Fn(usize) -> bool,
    time_col: Option<usize>,
) -> Vec<usize> {
    (0..cols.len())
        .filter(|&i| {
            !is_mapped(i) && Some(i) != time_col && cols[i].guess == Some(Guess::Channel(channel))
        })
        .collect()
}

/// The column a [`ColumnRef`] names.
fn resolve(column: &ColumnRef, headers: &[String]) -> Result<usize, MappingProblem> {
    match column {
        ColumnRef::Index(i) if *i < headers.len() => Ok(*i),
        ColumnRef::Index(i) => Err(MappingProblem::IndexOutOfRange {
            index: *i,
            columns: headers.len(),
        }),
        ColumnRef::Name(name) => {
            let wanted = name.trim();
            let exact: Vec<usize> = (0..headers.len())
                .filter(|&i| headers[i] == wanted)
                .collect();
            let hits = if exact.is_empty() {
                let lower = wanted.to_lowercase();
                (0..headers.len())
                    .filter(|&i| headers[i].to_lowercase() == lower)
                    .collect()
            } else {
                exact
            };
            match hits.as_slice() {
                [i] => Ok(*i),
                [] => Err(MappingProblem::ColumnNotFound {
                    name: name.clone(),
                    available: headers.to_vec(),
                }),
                _ => Err(MappingProblem::ColumnNameNotUnique { name: name.clone() }),
            }
        }
    }
}

/// The column of dates for time-of-day column `i`: the one column whose first value is a date
/// alone, preferring one whose header says date (`Date`, `Datum`).
fn date_column(i: usize, cols: &[Column], first_row: &[Vec<u8>]) -> Option<usize> {
    let dates: Vec<usize> = (0..cols.len())
        .filter(|&j| j != i && first_row.get(j).is_some_and(|f| stamp::is_date(f)))
        .collect();
    let named = |j: &&usize| {
        let h = cols[**j].header.to_lowercase();
        let h = h.trim();
        h.starts_with("date") || h.starts_with("datum") || h.starts_with("fecha")
    };
    match dates.as_slice() {
        [d] => Some(*d),
        many => many.iter().find(named).copied(),
    }
}

/// Time column `i`: date-time stamps when its first value is one (whatever the unit), else
/// numbers in `unit`, the header's, or seconds (with a warning).
fn planned_time(
    source: &str,
    i: usize,
    unit: Option<Unit>,
    cols: &[Column],
    sniffed: &Sniffed,
    options: &ReadOptions,
    warnings: &mut Vec<String>,
) -> Result<PlannedTime, LogError> {
    let header = cols.get(i).map_or_else(String::new, |c| c.header.clone());
    if let Some((line, fields)) = &sniffed.first_row {
        let field = fields.get(i).map_or(&[][..], Vec::as_slice);
        if let Some(format) = stamp::detect(field) {
            // A time of day beside a column of dates (`Date;Time;…`): one time base of both.
            let date_column = (!format.has_date())
                .then(|| date_column(i, cols, fields))
                .flatten();
            let (format, first) = match date_column {
                Some(d) => {
                    let mut joined = trim(fields.get(d).map_or(&[][..], Vec::as_slice)).to_vec();
                    joined.push(b' ');
                    joined.extend_from_slice(trim(field));
                    match stamp::detect(&joined) {
                        Some(f) => (f, decode(&joined)),
                        None => (format, decode(field)),
                    }
                }
                None => (format, decode(field)),
            };
            if let Some(d) = date_column {
                warnings.push(format!(
                    "the dates of column {} {:?} and the times of day of column {} {:?} are read \
                     as one time base",
                    d + 1,
                    cols.get(d).map_or("", |c| c.header.as_str()),
                    i + 1,
                    header
                ));
            }
            return Ok(PlannedTime {
                column: i,
                header,
                kind: TimeKind::Stamps {
                    clock: Box::new(Clock::new(format, options.date_order)),
                    first,
                    first_line: *line,
                    date_column,
                },
            });
        }
        let t = trim(field);
        if !t.is_empty() && !looks_numeric(t, sniffed.dialect.delimiter != b',') {
            return Err(LogError::new(
                source,
                LogErrorKind::NotATime {
                    found: decode(field),
                },
            )
            .at_line(*line)
            .at_column(i, &header));
        }
    }
    let gain = time_unit(unit, cols.get(i), &header, warnings).map_err(|k| {
        LogError::new(source, k)
            .at_line(sniffed.dialect.header_line)
            .at_column(i, &header)
    })?;
    Ok(PlannedTime {
        column: i,
        header,
        kind: TimeKind::Numbers { gain },
    })
}

/// A numeric time column's seconds per unit: the option's unit, the header's, else seconds
/// (with a warning).
fn time_unit(
    unit: Option<Unit>,
    col: Option<&Column>,
    header: &str,
    warnings: &mut Vec<String>,
) -> Result<f64, LogErrorKind> {
    let unit = match (unit, col.and_then(|c| c.unit_text.as_deref())) {
        (Some(u), _) => u,
        (None, Some(text)) => Unit::parse(text).ok_or_else(|| LogErrorKind::UnknownUnit {
            unit: text.to_owned(),
            quantity: Quantity::Time,
        })?,
        (None, None) => {
            warnings.push(format!(
                "time column {:?} has no unit; read as seconds",
                header
            ));
            Unit::Seconds
        }
    };
    if unit.quantity() != Quantity::Time {
        return Err(LogErrorKind::UnitMismatch {
            unit,
            target: "the time column".into(),
            expected: Quantity::Time,
        });
    }
    Ok(unit.to_si(1.0))
}

/// A channel's unit and `si = raw · gain + offset`.
fn channel_unit(
    channel: Channel,
    unit: Option<Unit>,
    unit_text: Option<&str>,
    scale: Option<LinearScale>,
    headerless: bool,
) -> Result<(Unit, f64, f64), LogErrorKind> {
    let quantity = channel.quantity();
    let unit = match (unit, unit_text) {
        (Some(u), _) => u,
        (None, Some(text)) => Unit::parse(text).ok_or_else(|| LogErrorKind::UnknownUnit {
            unit: text.to_owned(),
            quantity,
        })?,
        (None, None) => {
            return Err(LogErrorKind::MissingUnit {
                channel,
                headerless,
            });
        }
    };
    if unit.is_raw() {
        return Err(match scale {
            None => LogErrorKind::NeedsScaling { unit, channel },
            Some(_) => LogErrorKind::BadMapping(Box::new(MappingProblem::ScaleNeedsUnit)),
        });
    }
    if unit.quantity() != quantity {
        return Err(LogErrorKind::UnitMismatch {
            unit,
            target: channel.description().into(),
            expected: quantity,
        });
    }
    let (a, b) = unit.affine();
    let (k, c) = scale.and_then(|s| s.affine()).unwrap_or((1.0, 0.0));
    Ok((unit, a * k, a * c + b))
}
