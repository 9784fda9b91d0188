//! Date-time stamps in a time column — `2026-12-13 18:00:00.125`, `2026-12-13T18:00:00.125Z`,
//! `13.12.2026 18:00:00,125`, `12/13/2026 6:00:00.125 PM`, `18:00:00.125` — read as seconds
//! since the first stamp, to the nanosecond the stamp gives.
//!
//! The column's format is the shape of its first value ([`detect`]): the date style, the
//! separator between date and time (a space or `T`), AM/PM and the zone. Every other value must
//! have the same shape, and the same fraction mark once one was seen (the fraction itself may be
//! missing or of any length up to 9 digits); a value of another shape is rejected, naming the
//! column's format and its first value.
//!
//! - Dates: `YYYY-MM-DD` and `YYYY/MM/DD` are year, month, day; `DD.MM.YYYY` is day, month,
//!   year; `PP/QQ/YYYY` is month/day/year or day/month/year: [`DateOrder`] in the options says
//!   which, else the values decide (a part over 12 is the day). Until the values decide it the
//!   log must stay on one date, and an order the column never decides is rejected — unless both
//!   parts are equal, so that both readings are the same day.
//! - Times of day: `h:mm:ss`, an optional fraction after `.` or `,` (up to 9 digits), then `AM`
//!   or `PM` (hours 1–12), or a zone `Z`, `±hh:mm`, `±hhmm` or `±hh`, which is applied (stamps
//!   are compared in UTC). Without a zone, stamps are the logger's local time as written.
//! - Without a date, a time of day more than 12 hours earlier than the one before is the next
//!   day: a log through midnight (`23:59:59.9` → `00:00:00.0`).
//!
//! The calendar (month lengths, leap years, day numbers) is chrono's. Whether the seconds
//! increase is checked by the caller, as for a numeric time column.

use super::DateOrder;
use super::number::trim;
use chrono::{Datelike, Month, NaiveDate};

const NS_PER_S: i64 = 1_000_000_000;
const NS_PER_DAY: i64 = 86_400 * NS_PER_S;

/// How a stamp's date is written.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum DateStyle {
    /// A time of day only.
    None,
    /// `YYYY-MM-DD`.
    YearDash,
    /// `YYYY/MM/DD`.
    YearSlash,
    /// `DD.MM.YYYY`.
    DayDot,
    /// `PP/QQ/YYYY`: month/day or day/month.
    Slash,
}

/// The zone a stamp carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Zone {
    None,
    /// `Z`.
    Utc,
    /// `+01:00`, `-0500`, `+02`.
    Offset,
}

/// The two numbers and the year of a date, in the order written.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct RawDate {
    first: u8,
    second: u8,
    year: u16,
}

/// A time of day as written.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct RawTime {
    hour: u8,
    minute: u8,
    second: u8,
    nanos: u32,
    /// `Some(pm)` with AM/PM.
    pm: Option<bool>,
}

/// What [`scan`] read from one field.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Scan {
    style: DateStyle,
    date: Option<RawDate>,
    /// `b' '` or `b'T'` between date and time; 0 without a date.
    sep: u8,
    /// `None` for a date alone.
    time: Option<RawTime>,
    /// `b'.'` or `b','`, when there is a fraction.
    fraction_mark: Option<u8>,
    zone: Zone,
    /// East of UTC; for [`Zone::Offset`], as written (hours, minutes).
    offset: (bool, u8, u8),
}

/// A column's stamp format, from its first value.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct StampFormat {
    style: DateStyle,
    sep: u8,
    ampm: bool,
    zone: Zone,
    fraction_mark: Option<u8>,
}

impl StampFormat {
    fn accepts(&self, s: &Scan) -> bool {
        s.time.is_some()
            && s.style == self.style
            && s.sep == self.sep
            && s.time.is_some_and(|t| t.pm.is_some()) == self.ampm
            && s.zone == self.zone
            && match (self.fraction_mark, s.fraction_mark) {
                (Some(a), Some(b)) => a == b,
                _ => true,
            }
    }

    /// Whether the stamps carry a date (else they are times of day).
    pub(crate) fn has_date(&self) -> bool {
        self.style != DateStyle::None
    }

    /// For messages: `YYYY-MM-DD hh:mm:ss[.fff]`, `DD.MM.YYYY hh:mm:ss[,fff]`, `hh:mm:ss[.fff]`.
    pub(crate) fn describe(&self, order: Option<DateOrder>) -> String {
        let date = match (self.style, order) {
            (DateStyle::None, _) => "",
            (DateStyle::YearDash, _) => "YYYY-MM-DD",
            (DateStyle::YearSlash, _) => "YYYY/MM/DD",
            (DateStyle::DayDot, _) => "DD.MM.YYYY",
            (DateStyle::Slash, Some(DateOrder::Dmy)) => "DD/MM/YYYY",
            (DateStyle::Slash, Some(DateOrder::Mdy)) => "MM/DD/YYYY",
            (DateStyle::Slash, None) => "MM/DD/YYYY or DD/MM/YYYY",
        };
        let mut out = date.to_owned();
        if self.sep != 0 {
            out.push(char::from(self.sep));
        }
        out.push_str(if self.ampm { "h:mm:ss" } else { "hh:mm:ss" });
        out.push_str(match self.fraction_mark {
            Some(b',') => "[,fff]",
            _ => "[.fff]",
        });
        if self.ampm {
            out.push_str(" AM/PM");
        }
        out.push_str(match self.zone {
            Zone::None => "",
            Zone::Utc => "Z",
            Zone::Offset => "±hh:mm",
        });
        out
    }
}

/// The format of a time column whose first value is `field`, if that is a date-time stamp (a
/// time of day, with or without a date).
pub(crate) fn detect(field: &[u8]) -> Option<StampFormat> {
    let s = scan(trim(field))?;
    s.time?;
    Some(StampFormat {
        style: s.style,
        sep: s.sep,
        ampm: s.time.is_some_and(|t| t.pm.is_some()),
        zone: s.zone,
        fraction_mark: s.fraction_mark,
    })
}

/// Whether `field` is a date alone (`2026-12-13`, `13.12.2026`, `12/13/2026`).
pub(crate) fn is_date(field: &[u8]) -> bool {
    scan(trim(field)).is_some_and(|s| s.time.is_none() && s.date.is_some())
}

/// Whether `field` is written like a date, a time of day or both (for telling data rows from
/// headers: such a field is not a word).
pub(crate) fn looks_like_stamp(field: &[u8]) -> bool {
    scan(trim(field)).is_some()
}

/// A byte cursor.
struct Cursor<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl Cursor<'_> {
    fn peek(&self) -> Option<u8> {
        self.bytes.get(self.at).copied()
    }

    fn peek_at(&self, ahead: usize) -> Option<u8> {
        self.bytes.get(self.at + ahead).copied()
    }

    fn eat(&mut self, c: u8) -> bool {
        let hit = self.peek() == Some(c);
        self.at += usize::from(hit);
        hit
    }

    /// `min..=max` ASCII digits: their value and how many there were.
    fn digits(&mut self, min: usize, max: usize) -> Option<(u32, usize)> {
        let mut value = 0u32;
        let mut n = 0;
        while n < max
            && let Some(d) = self.peek().filter(u8::is_ascii_digit)
        {
            value = value * 10 + u32::from(d - b'0');
            self.at += 1;
            n += 1;
        }
        (n >= min).then_some((value, n))
    }

    fn done(&self) -> bool {
        self.at >= self.bytes.len()
    }
}

/// Read a date, a time of day, or a date and a time, from a trimmed field; `None` when it is
/// written like neither.
fn scan(f: &[u8]) -> Option<Scan> {
    let mut c = Cursor { bytes: f, at: 0 };
    let (lead, width) = c.digits(1, 4)?;
    let mut out = Scan {
        style: DateStyle::None,
        date: None,
        sep: 0,
        time: None,
        fraction_mark: None,
        zone: Zone::None,
        offset: (true, 0, 0),
    };
    let small = |v: u32| u8::try_from(v).ok();
    match (width, c.peek()) {
        (4, Some(mark @ (b'-' | b'/'))) => {
            c.at += 1;
            let (month, _) = c.digits(1, 2)?;
            if !c.eat(mark) {
                return None;
            }
            let (day, _) = c.digits(1, 2)?;
            out.style = if mark == b'-' {
                DateStyle::YearDash
            } else {
                DateStyle::YearSlash
            };
            out.date = Some(RawDate {
                first: small(month)?,
                second: small(day)?,
                year: u16::try_from(lead).ok()?,
            });
        }
        (1 | 2, Some(mark @ (b'.' | b'/'))) => {
            c.at += 1;
            let (second, _) = c.digits(1, 2)?;
            if !c.eat(mark) {
                return None;
            }
            let (year, _) = c.digits(4, 4)?;
            out.style = if mark == b'.' {
                DateStyle::DayDot
            } else {
                DateStyle::Slash
            };
            out.date = Some(RawDate {
                first: small(lead)?,
                second: small(second)?,
                year: u16::try_from(year).ok()?,
            });
        }
        (1 | 2, Some(b':')) => c.at = 0,
        _ => return None,
    }
    if out.date.is_some() {
        if c.done() {
            return Some(out);
        }
        match c.peek() {
            Some(sep @ (b' ' | b'T')) => {
                out.sep = sep;
                c.at += 1;
            }
            _ => return None,
        }
    }
    let (hour, _) = c.digits(1, 2)?;
    if !c.eat(b':') {
        return None;
    }
    let (minute, _) = c.digits(2, 2)?;
    if !c.eat(b':') {
        return None;
    }
    let (second, _) = c.digits(2, 2)?;
    let mut nanos = 0u32;
    if let Some(mark @ (b'.' | b',')) = c.peek()
        && c.peek_at(1).is_some_and(|d| d.is_ascii_digit())
    {
        c.at += 1;
        let (value, n) = c.digits(1, 9)?;
        if c.peek().is_some_and(|d| d.is_ascii_digit()) {
            return None;
        }
        nanos = value * 10u32.pow(9 - n as u32);
        out.fraction_mark = Some(mark);
    }
    let mut pm = None;
    if c.peek() == Some(b' ') {
        let word = [c.peek_at(1), c.peek_at(2)];
        pm = match word.map(|b| b.map(|b| b.to_ascii_uppercase())) {
            [Some(b'A'), Some(b'M')] => Some(false),
            [Some(b'P'), Some(b'M')] => Some(true),
            _ => return None,
        };
        c.at += 3;
    }
    out.time = Some(RawTime {
        hour: small(hour)?,
        minute: small(minute)?,
        second: small(second)?,
        nanos,
        pm,
    });
    match c.peek() {
        Some(b'Z') if pm.is_none() => {
            c.at += 1;
            out.zone = Zone::Utc;
        }
        Some(sign @ (b'+' | b'-')) if pm.is_none() => {
            c.at += 1;
            let (hours, _) = c.digits(2, 2)?;
            let colon = c.eat(b':');
            let minutes = match c.digits(2, 2) {
                Some((m, _)) => m,
                None if colon => return None,
                None => 0,
            };
            out.zone = Zone::Offset;
            out.offset = (sign == b'+', small(hours)?, small(minutes)?);
        }
        _ => {}
    }
    c.done().then_some(out)
}

/// Why a stamp was not read.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) enum StampError {
    /// Not of the column's format.
    Mismatch,
    /// Of the format, but not a real date or time of day.
    Invalid(String),
    /// A `/` date whose order is not known, at a change of date.
    Ambiguous,
}

/// Reads a column of stamps, row by row, as seconds since its first stamp.
#[derive(Debug, Clone)]
pub(crate) struct Clock {
    format: StampFormat,
    /// For `/` dates: from the options, or once the values decide it.
    order: Option<DateOrder>,
    started: bool,
    /// The first stamp in UTC, ns into its day.
    base_ns: i64,
    /// The first date's day number, once known.
    day0: Option<i64>,
    /// The date of the last row, as written, and its days since the first date.
    current: Option<(RawDate, i64)>,
    /// Without dates: midnights passed, and the last time of day (UTC, ns).
    midnights: i64,
    last_ns: i64,
}

impl Clock {
    pub(crate) fn new(format: StampFormat, order: Option<DateOrder>) -> Self {
        Self {
            format,
            order,
            started: false,
            base_ns: 0,
            day0: None,
            current: None,
            midnights: 0,
            last_ns: 0,
        }
    }

    /// The column's format, for messages.
    pub(crate) fn describe(&self) -> String {
        self.format.describe(self.order)
    }

    /// The stamp in `field` as seconds since the column's first stamp.
    pub(crate) fn seconds(&mut self, field: &[u8]) -> Result<f64, StampError> {
        let s = scan(trim(field))
            .filter(|s| self.format.accepts(s))
            .ok_or(StampError::Mismatch)?;
        if self.format.fraction_mark.is_none() {
            self.format.fraction_mark = s.fraction_mark;
        }
        let Some(t) = s.time else {
            return Err(StampError::Mismatch);
        };
        let utc = time_of_day_ns(t)? - offset_ns(s.offset, s.zone)?;
        let days = match s.date {
            None => {
                if self.started && utc < self.last_ns - NS_PER_DAY / 2 {
                    self.midnights += 1;
                }
                self.midnights
            }
            Some(raw) => self.days(s.style, raw)?,
        };
        self.last_ns = utc;
        if !self.started {
            self.started = true;
            self.base_ns = utc;
        }
        // Days as a whole multiple of 86400 s (exact), plus at most a few days of nanoseconds
        // (exact in f64): one rounding.
        Ok(days as f64 * 86_400.0 + (utc - self.base_ns) as f64 / NS_PER_S as f64)
    }

    /// Days from the first date to `raw`.
    fn days(&mut self, style: DateStyle, raw: RawDate) -> Result<i64, StampError> {
        if let Some((date, days)) = self.current
            && date == raw
        {
            return Ok(days);
        }
        let day_first = match style {
            DateStyle::YearDash | DateStyle::YearSlash => false,
            DateStyle::DayDot => true,
            DateStyle::Slash => match self.order {
                Some(o) => o == DateOrder::Dmy,
                None => match decide(raw) {
                    Decided::Order(o) => {
                        self.order = Some(o);
                        if let Some((first, _)) = self.current {
                            self.day0 = Some(day_number(first, o == DateOrder::Dmy)?);
                        }
                        o == DateOrder::Dmy
                    }
                    Decided::Open if raw.first == 0 || raw.second == 0 => {
                        return Err(StampError::Invalid("day or month 0".into()));
                    }
                    Decided::Open if self.current.is_none() => {
                        // Both readings are dates; the rows that follow must share it.
                        self.current = Some((raw, 0));
                        return Ok(0);
                    }
                    Decided::Open => return Err(StampError::Ambiguous),
                    Decided::Neither => {
                        return Err(StampError::Invalid(format!(
                            "neither {} nor {} is a month",
                            raw.first, raw.second
                        )));
                    }
                },
            },
            DateStyle::None => return Ok(self.midnights),
        };
        let n = day_number(raw, day_first)?;
        let day0 = *self.day0.get_or_insert(n);
        let days = n - day0;
        self.current = Some((raw, days));
        Ok(days)
    }

    /// After the last row: a `/` column whose order the values never decided, with a first
    /// date that reads differently either way, is ambiguous.
    pub(crate) fn finish(&self) -> Result<(), StampError> {
        match self.current {
            Some((raw, _))
                if self.format.style == DateStyle::Slash
                    && self.order.is_none()
                    && raw.first != raw.second =>
            {
                Err(StampError::Ambiguous)
            }
            _ => Ok(()),
        }
    }
}

enum Decided {
    Order(DateOrder),
    /// Both parts could be the month.
    Open,
    /// Neither can.
    Neither,
}

fn decide(raw: RawDate) -> Decided {
    match (raw.first > 12, raw.second > 12) {
        (true, false) => Decided::Order(DateOrder::Dmy),
        (false, true) => Decided::Order(DateOrder::Mdy),
        (true, true) => Decided::Neither,
        (false, false) => Decided::Open,
    }
}

/// The date's day number (days since 1 January of year 1), or why it is not a date. The day is
/// the first of the two parts or the second (after the month, or after year and month).
fn day_number(raw: RawDate, day_first: bool) -> Result<i64, StampError> {
    let (day, month) = if day_first {
        (raw.first, raw.second)
    } else {
        (raw.second, raw.first)
    };
    let year = i32::from(raw.year);
    match NaiveDate::from_ymd_opt(year, u32::from(month), u32::from(day)) {
        Some(d) => Ok(i64::from(d.num_days_from_ce())),
        None => Err(StampError::Invalid(match Month::try_from(month) {
            Ok(m) => format!("no day {day} in {} {year}", m.name()),
            Err(_) => format!("month {month}"),
        })),
    }
}

fn time_of_day_ns(t: RawTime) -> Result<i64, StampError> {
    let hour = match t.pm {
        None if t.hour <= 23 => t.hour,
        Some(pm) if (1..=12).contains(&t.hour) => t.hour % 12 + if pm { 12 } else { 0 },
        None => return Err(StampError::Invalid(format!("hour {}", t.hour))),
        Some(_) => {
            return Err(StampError::Invalid(format!(
                "hour {} with AM/PM (expected 1–12)",
                t.hour
            )));
        }
    };
    if t.minute > 59 {
        return Err(StampError::Invalid(format!("minute {}", t.minute)));
    }
    if t.second > 59 {
        return Err(StampError::Invalid(format!("second {}", t.second)));
    }
    let s = (i64::from(hour) * 60 + i64::from(t.minute)) * 60 + i64::from(t.second);
    Ok(s * NS_PER_S + i64::from(t.nanos))
}

fn offset_ns((east, hours, minutes): (bool, u8, u8), zone: Zone) -> Result<i64, StampError> {
    if zone != Zone::Offset {
        return Ok(0);
    }
    if hours > 23 || minutes > 59 {
        return Err(StampError::Invalid(format!(
            "zone offset {hours:02}:{minutes:02}"
        )));
    }
    let ns = (i64::from(hours) * 60 + i64::from(minutes)) * 60 * NS_PER_S;
    Ok(if east { ns } else { -ns })
}

/// The two readings of an ambiguous `/` date, for messages: `3 April 2026 or March 4, 2026`.
pub(crate) fn readings(field: &[u8]) -> Option<String> {
    let raw = scan(trim(field))?.date?;
    let name = |m: u8| Month::try_from(m).ok().map(|m| m.name());
    Some(format!(
        "{} {} {} or {} {}, {}",
        raw.first,
        name(raw.second)?,
        raw.year,
        name(raw.first)?,
        raw.second,
        raw.year
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Seconds of each stamp since the first, under `order`.
    fn run(stamps: &[&str], order: Option<DateOrder>) -> Result<Vec<f64>, (usize, StampError)> {
        let format = detect(stamps[0].as_bytes()).expect("a stamp");
        let mut clock = Clock::new(format, order);
        let out = stamps
            .iter()
            .enumerate()
            .map(|(i, s)| clock.seconds(s.as_bytes()).map_err(|e| (i, e)))
            .collect::<Result<Vec<f64>, _>>()?;
        clock.finish().map_err(|e| (0, e))?;
        Ok(out)
    }

    fn us(v: &[f64]) -> Vec<i64> {
        v.iter().map(|s| (s * 1e6).round() as i64).collect()
    }

    #[test]
    fn the_shapes_dac_loggers_write() {
        let cases: &[(&[&str], &[i64])] = &[
            (
                &["2026-12-13 18:00:00.125", "2026-12-13 18:00:00.1253"],
                &[0, 300],
            ),
            (
                &["2026-12-13T18:00:00.125Z", "2026-12-13T18:00:01.000001Z"],
                &[0, 875_001],
            ),
            (
                &["13.12.2026 18:00:00,125", "13.12.2026 18:00:00,126"],
                &[0, 1000],
            ),
            (&["18:00:00.125", "18:00:00.126500"], &[0, 1500]),
            (
                &["2026/12/13 18:00:00", "2026/12/13 18:00:01.5"],
                &[0, 1_500_000],
            ),
            (
                &["12/13/2026 11:59:59.5 AM", "12/13/2026 12:00:00.25 PM"],
                &[0, 750_000],
            ),
            (
                &["12/13/2026 11:59:59.5 PM", "12/14/2026 12:00:00.25 AM"],
                &[0, 750_000],
            ),
            // Zones are applied: the same instant twice, then a second later.
            (
                &[
                    "2026-12-13T18:00:00+01:00",
                    "2026-12-13T17:00:01+0000",
                    "2026-12-13T12:00:02-05",
                ],
                &[0, 1_000_000, 2_000_000],
            ),
        ];
        for (stamps, want) in cases {
            let got = run(stamps, None).unwrap_or_else(|e| panic!("{stamps:?}: {e:?}"));
            assert_eq!(us(&got), *want, "{stamps:?}");
        }
    }

    #[test]
    fn nanoseconds_and_far_apart_dates_stay_exact() {
        let got = run(
            &[
                "2026-12-13 18:00:00.000000001",
                "2026-12-13 18:00:00.999999999",
            ],
            None,
        )
        .unwrap();
        assert_eq!(got[1], 0.999999998);
        // Across a leap day and a year: 2028-02-28 → 2028-03-01 is 2 days.
        let got = run(&["2028-02-28 00:00:00", "2028-03-01 00:00:00.5"], None).unwrap();
        assert_eq!(got[1], 2.0 * 86_400.0 + 0.5);
        let got = run(&["31.12.2026 23:59:59,75", "01.01.2027 00:00:00,25"], None).unwrap();
        assert_eq!(got[1], 0.5);
    }

    #[test]
    fn midnight_without_a_date_is_the_next_day() {
        let got = run(&["23:59:59.9", "00:00:00.0", "00:00:00.1"], None).unwrap();
        assert_eq!(us(&got), [0, 100_000, 200_000]);
        // Going back less than 12 hours is going back (the caller rejects it).
        let got = run(&["12:00:00", "11:59:59"], None).unwrap();
        assert_eq!(got[1], -1.0);
    }

    #[test]
    fn slash_dates_need_an_order() {
        // A day over 12 decides it, also after rows of a date that does not.
        let got = run(&["12/12/2026 23:59:59.5", "13/12/2026 00:00:00.5"], None).unwrap();
        assert_eq!(got[1], 1.0);
        let got = run(&["12/12/2026 23:59:59.5", "12/13/2026 00:00:00.5"], None).unwrap();
        assert_eq!(got[1], 1.0);
        // Equal parts read the same either way.
        assert!(run(&["05/05/2026 10:00:00", "05/05/2026 10:00:01"], None).is_ok());
        // Never decided: rejected at the end, or where the date changes.
        assert_eq!(
            run(&["03/04/2026 10:00:00", "03/04/2026 10:00:01"], None),
            Err((0, StampError::Ambiguous))
        );
        assert_eq!(
            run(&["03/04/2026 23:59:59", "03/05/2026 00:00:00"], None),
            Err((1, StampError::Ambiguous))
        );
        assert_eq!(
            run(&["03/04/2026 23:59:59", "00/05/2026 00:00:00"], None),
            Err((1, StampError::Invalid("day or month 0".into())))
        );
        // The options decide it.
        let got = run(
            &["03/04/2026 23:59:59", "04/04/2026 00:00:00"],
            Some(DateOrder::Dmy),
        )
        .unwrap();
        assert_eq!(got[1], 1.0);
        let got = run(
            &["03/04/2026 23:59:59", "03/05/2026 00:00:00"],
            Some(DateOrder::Mdy),
        )
        .unwrap();
        assert_eq!(got[1], 1.0);
        assert_eq!(
            readings(b"03/04/2026 10:00:00").as_deref(),
            Some("3 April 2026 or March 4, 2026")
        );
    }

    #[test]
    fn other_shapes_and_impossible_values_are_errors() {
        let mismatch = [
            ("2026-12-13 18:00:00.125", "13.12.2026 18:00:00,250"),
            ("2026-12-13 18:00:00.125", "2026-12-13T18:00:00.250"),
            ("2026-12-13 18:00:00.125", "2026-12-13 18:00:00.250Z"),
            ("2026-12-13 18:00:00.125", "2026-12-13 18:00:00,250"),
            ("18:00:00.125", "2026-12-13 18:00:00.250"),
            ("18:00:00.125", "0.25"),
            ("18:00:00.125", ""),
        ];
        for (first, then) in mismatch {
            assert_eq!(
                run(&[first, then], None),
                Err((1, StampError::Mismatch)),
                "{then}"
            );
        }
        for (stamp, reason) in [
            ("2026-02-29 10:00:00", "no day 29 in February 2026"),
            ("2026-13-01 10:00:00", "month 13"),
            ("2026-12-13 24:00:00", "hour 24"),
            ("2026-12-13 10:60:00", "minute 60"),
            ("2026-12-13 10:00:60", "second 60"),
            ("13/14/2026 10:00:00", "neither 13 nor 14 is a month"),
            ("00/05/2026 10:00:00", "day or month 0"),
            ("12/13/2026 0:00:00 AM", "hour 0 with AM/PM (expected 1–12)"),
            ("2026-12-13T10:00:00+24:00", "zone offset 24:00"),
        ] {
            assert_eq!(
                run(&[stamp], None),
                Err((0, StampError::Invalid(reason.into()))),
                "{stamp}"
            );
        }
        assert_eq!(
            run(&["2028-02-29 10:00:00"], None).map(|v| v.len()),
            Ok(1),
            "a leap day"
        );
    }

    #[test]
    fn what_is_written_like_a_stamp() {
        for yes in [
            "2026-11-03",
            "13.12.2026",
            "10:22:01",
            "1:02:03 pm",
            "2026-12-13T18:00:00.125Z",
            " 18:00:00,5 ",
        ] {
            assert!(looks_like_stamp(yes.as_bytes()), "{yes}");
        }
        for no in [
            "1.5",
            "12",
            "1e3",
            "Time",
            "12/13",
            "18:00",
            "2026-12-13 18:00:00.1234567890",
            "2026-12-13  18:00:00",
            "18:00:00 XM",
            "13.12.26 18:00:00",
        ] {
            assert!(!looks_like_stamp(no.as_bytes()), "{no}");
        }
        assert!(
            detect(b"2026-11-03").is_none(),
            "a date alone is not a time"
        );
        assert_eq!(
            detect(b"13.12.2026 18:00:00,125").map(|f| f.describe(None)),
            Some("DD.MM.YYYY hh:mm:ss[,fff]".into())
        );
        assert_eq!(
            detect(b"12/13/2026 6:00:00 PM").map(|f| f.describe(Some(DateOrder::Mdy))),
            Some("MM/DD/YYYY h:mm:ss[.fff] AM/PM".into())
        );
    }
}
