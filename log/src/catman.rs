//! HBM catman ASCII exports (catmanEasy, catmanAP): recognised by their block of per-channel
//! information, read by it rather than sniffed.
//!
//! A catman ASCII export with channel information is a file header, a row of channel names, a
//! row of units, and then, before the data, a block of per-channel `key = value` cells, one
//! column per channel (the lines are shown here with two spaces for a tab):
//!
//! ```text
//! HBM catman ASCII export
//! File  C:\catman\data\step_3.bin
//! Time  1 - default sample rate  Pump pressure  Control piston pressure  Swashplate angle
//! s  bar  bar  °
//! T0 = 15.12.2026 09:30:00  T0 = 15.12.2026 09:30:00  …
//! dt = 0,4 ms  dt = 0,4 ms  dt = 0,4 ms  dt = 0,4 ms
//! Sensor = -  Sensor = P15RVA1/500B  …
//! Filter = -  Filter = Bessel 1 kHz  …
//! Comment =  Comment = pump outlet  …
//! …
//! 0,0000  210,0312  88,1456  14,9921
//! ```
//!
//! The names and units rows are the two lines above the block, `dt` (with its unit: s, ms, µs)
//! is the sample interval, `T0` the start, when it is written; the other cells (sensor, filter,
//! comment, range, …) are kept in the metadata. The block is never taken for a header: the
//! generic sniffer would take its lines of words for one. Errors are `BadCatman`, with the line.

use super::LogErrorKind;
use super::dialect::{
    Dialect, Line, LogFormat, SNIFF_BYTES, SniffError, Sniffed, decode, key_value, lines,
    preamble_rate, split_fields,
};
use super::number::{DecimalMark, parse_number, trim};
use super::units::{Quantity, Unit};

/// Lines looked at for the information block (real exports have about 30 before the data).
const MAX_HEADER_LINES: usize = 400;

/// What [`sniff`] found: the reader's view of the file, and the start `T0` as written.
#[derive(Debug, Clone)]
pub(crate) struct CatmanFile {
    pub sniffed: Sniffed,
    pub t0: Option<String>,
}

fn bad(reason: impl Into<String>, line: usize) -> SniffError {
    (
        LogErrorKind::BadCatman {
            reason: reason.into(),
        },
        Some(line),
    )
}

/// The cell `key = value` as its key and value, if it is one (the key starts with a letter).
fn info_cell(cell: &str) -> Option<(&str, &str)> {
    let (key, value) = cell.split_once('=')?;
    let key = key.trim();
    key.chars()
        .next()
        .is_some_and(char::is_alphabetic)
        .then_some((key, value.trim()))
}

/// A line of the information block: every non-empty cell is `key = value`.
fn is_info_line(cells: &[String]) -> bool {
    cells.iter().any(|c| !c.is_empty())
        && cells
            .iter()
            .filter(|c| !c.is_empty())
            .all(|c| info_cell(c).is_some())
}

/// The cells of a line under `delimiter`, trimmed, without the trailing empty ones.
fn cells(text: &[u8], line: &Line, delimiter: u8, cap: usize) -> Vec<String> {
    let (f, _) = split_fields(
        text.get(line.start..line.end).unwrap_or(&[]),
        delimiter,
        cap,
    );
    let mut out: Vec<String> = f.iter().map(|x| decode(x)).collect();
    while out.last().is_some_and(String::is_empty) {
        out.pop();
    }
    out
}

/// The key of a block line (all its cells have the same one; the first is taken).
fn row_key(cells: &[String]) -> Option<&str> {
    cells.iter().find_map(|c| info_cell(c).map(|(k, _)| k))
}

/// The delimiter of a block line: a tab, else `;`, whichever splits it into more cells.
fn block_delimiter(line: &[u8]) -> u8 {
    let count = |d: u8| line.iter().filter(|&&b| b == d).count();
    if count(b';') > count(b'\t') {
        b';'
    } else {
        b'\t'
    }
}

/// The signature on the first line of a catman data file as catman writes it
/// (`HBM_CATMAN_DATAFILE_40`).
const SIGNATURE: &[u8] = b"HBM_CATMAN_DATAFILE";

/// A line of the data file's header: `CHANNELS: 14`, `SEPARATOR: 9`, `MAXLINES: 1808`.
fn header_key(line: &[u8]) -> Option<(String, String)> {
    let line = decode(trim(line));
    let (key, value) = line.split_once(':')?;
    (!key.is_empty()
        && key
            .bytes()
            .all(|b| b.is_ascii_uppercase() || b == b'_' || b.is_ascii_digit()))
    .then(|| (key.to_owned(), value.trim().to_owned()))
}

/// A data row: every cell (at least one) a number.
fn is_data_row(cells: &[String]) -> bool {
    !cells.is_empty()
        && cells
            .iter()
            .all(|c| super::number::looks_numeric(c.as_bytes(), true))
}

/// The header of a catman data file as catman writes it: the signature, the export's date and
/// time, `CHANNELS`, `SEPARATOR` (the delimiter's ASCII code) and `MAXLINES`, each on a line.
#[derive(Debug, Clone)]
struct DataFileHeader {
    /// Index of the last header line.
    last: usize,
    /// Its lines as key/values, with their 1-based lines.
    preamble: Vec<(usize, String, String)>,
    delimiter: Option<u8>,
    channels: Option<usize>,
}

fn datafile_header(text: &[u8], ls: &[Line]) -> Option<DataFileHeader> {
    let raw = |l: &Line| text.get(l.start..l.end).unwrap_or(&[]);
    let first = ls.iter().position(|l| !trim(raw(l)).is_empty())?;
    let signature = trim(raw(&ls[first]));
    if !signature.starts_with(SIGNATURE) {
        return None;
    }
    let mut head = DataFileHeader {
        last: first,
        preamble: vec![(first + 1, "format".into(), decode(signature))],
        delimiter: None,
        channels: None,
    };
    // The date and time lines, then the `KEY: value` lines; the names line follows.
    let mut undated = ["date", "time"].into_iter();
    for (k, l) in ls.iter().enumerate().skip(first + 1).take(12) {
        let line = trim(raw(l));
        if line.is_empty() {
            continue;
        }
        // The export's time (`18:33`) reads like a key and a value: a line that begins with a
        // digit, before the keys, is the date or the time.
        let undated_line = !line.contains(&b'\t') && head.channels.is_none() && line.len() < 40;
        if undated_line
            && line.first().is_some_and(u8::is_ascii_digit)
            && let Some(what) = undated.next()
        {
            head.preamble.push((k + 1, what.into(), decode(line)));
            head.last = k;
        } else if let Some((key, value)) = header_key(line) {
            match key.as_str() {
                "SEPARATOR" => {
                    head.delimiter = value
                        .parse::<u8>()
                        .ok()
                        .filter(|d| matches!(d, b'\t' | b';' | b','));
                }
                "CHANNELS" => head.channels = value.parse().ok(),
                _ => {}
            }
            head.preamble.push((k + 1, key, value));
            head.last = k;
        } else if undated_line {
            // The export's date and time (`18.12.2019`, `18:33`), before the keys.
            if let Some(what) = undated.next() {
                head.preamble.push((k + 1, what.into(), decode(line)));
                head.last = k;
            }
        } else {
            break;
        }
    }
    Some(head)
}

/// The information block of a catman data file as catman writes it (`HBM_CATMAN_DATAFILE_40`
/// first): the names line is the first after the file header, the units row the next, and the
/// block every line after it until the first row of numbers, whatever the lines hold (a
/// date per channel, `CH 0`, `Serial No. …`, `Cable length correction Not available`, lines of
/// only tabs).
fn find_datafile_block(
    text: &[u8],
    ls: &[Line],
    cap: usize,
) -> Option<(usize, usize, u8, DataFileHeader)> {
    let head = datafile_header(text, ls)?;
    let raw = |l: &Line| text.get(l.start..l.end).unwrap_or(&[]);
    let names_at = (head.last + 1..ls.len()).find(|&k| !trim(raw(&ls[k])).is_empty())?;
    let delimiter = head
        .delimiter
        .unwrap_or_else(|| block_delimiter(raw(&ls[names_at])));
    let width = cells(text, &ls[names_at], delimiter, cap).len();
    let start = names_at + 2;
    let data_at = (start..ls.len()).find(|&k| {
        let c = cells(text, &ls[k], delimiter, cap);
        is_data_row(&c) && c.len() >= width
    })?;
    let end = (start..data_at)
        .rev()
        .find(|&k| !trim(raw(&ls[k])).is_empty())?;
    let has = |name: &str| {
        (start..=end).any(|k| {
            cells(text, &ls[k], delimiter, cap)
                .iter()
                .any(|c| info_cell(c).is_some_and(|(key, _)| key.eq_ignore_ascii_case(name)))
        })
    };
    (has("dt") || has("T0")).then_some((start, end, delimiter, head))
}

/// Where the information block is: its first and last line (indices), and the delimiter.
/// It must hold a `T0` row and a `dt` row and have the names and units rows above it.
fn find_block(text: &[u8], ls: &[Line], cap: usize) -> Option<(usize, usize, u8)> {
    if let Some((start, end, delimiter, _)) = find_datafile_block(text, ls, cap) {
        return Some((start, end, delimiter));
    }
    let mut i = 0;
    while i < ls.len() {
        let raw = text.get(ls[i].start..ls[i].end).unwrap_or(&[]);
        let delimiter = block_delimiter(raw);
        let first = cells(text, &ls[i], delimiter, cap);
        if !is_info_line(&first) {
            i += 1;
            continue;
        }
        let mut end = i;
        while ls
            .get(end + 1)
            .is_some_and(|l| is_info_line(&cells(text, l, delimiter, cap)))
        {
            end += 1;
        }
        let has = |name: &str| {
            (i..=end).any(|k| {
                row_key(&cells(text, &ls[k], delimiter, cap))
                    .is_some_and(|key| key.eq_ignore_ascii_case(name))
            })
        };
        if i >= 2 && has("T0") && has("dt") {
            return Some((i, end, delimiter));
        }
        i = end + 1;
    }
    None
}

/// The file is a catman ASCII export: it has the per-channel block of `T0 = …` and `dt = …`
/// under a names row and a units row.
pub(crate) fn is_catman(text: &[u8]) -> bool {
    let window = text.get(..SNIFF_BYTES).unwrap_or(text);
    let ls = lines(window, window.len() == text.len(), MAX_HEADER_LINES);
    find_block(window, &ls, 256).is_some()
}

/// A `dt` value in seconds: `0,4 ms`, `500 ms`, `0.0004 s`, `250 µs`, `2ms`.
fn interval_s(value: &str) -> Result<f64, String> {
    let v = value.trim();
    let split = v
        .find(|c: char| c.is_alphabetic() && c != 'e' && c != 'E' || c == 'µ' || c == 'μ')
        .unwrap_or(v.len());
    let (number, unit) = v.split_at(split);
    let number = number.trim();
    let mut mark = DecimalMark::Unknown;
    let n = parse_number(number.as_bytes(), &mut mark)
        .map_err(|_| format!("dt {value:?}: expected a number and a unit (0,4 ms)"))?;
    let unit = match unit.trim() {
        "" => Unit::Seconds,
        u => Unit::parse(u)
            .filter(|u| u.quantity() == Quantity::Time)
            .ok_or_else(|| format!("dt {value:?}: unit {u:?} is not s, ms or µs"))?,
    };
    let s = unit.to_si(n);
    if s.is_finite() && s > 0.0 {
        Ok(s)
    } else {
        Err(format!("dt {value:?}: the interval must be above zero"))
    }
}

/// The channels' intervals, which must agree (within 1e-9 relative: one rate for the rows).
fn common_interval(values: &[&str], line: usize) -> Result<f64, SniffError> {
    let mut dts = Vec::with_capacity(values.len());
    for v in values {
        dts.push(interval_s(v).map_err(|r| bad(r, line))?);
    }
    let first = *dts
        .first()
        .ok_or_else(|| bad("the dt row is empty", line))?;
    if dts.iter().any(|d| (d - first).abs() > first * 1e-9) {
        return Err(bad(
            format!(
                "the channels have different dt ({}); only equally sampled channels can be read together",
                values.join(", ")
            ),
            line,
        ));
    }
    Ok(first)
}

/// Read a catman export's names, units and information block.
pub(crate) fn sniff(text: &[u8], bom: bool, max_columns: usize) -> Result<CatmanFile, SniffError> {
    let cap = max_columns.saturating_add(1);
    let window = text.get(..SNIFF_BYTES).unwrap_or(text);
    let complete = window.len() == text.len();
    let ls = lines(window, complete, super::dialect::SNIFF_LINES);
    let datafile = find_datafile_block(window, &ls, cap);
    let Some((start, end, delimiter)) = datafile
        .as_ref()
        .map(|&(s, e, d, _)| (s, e, d))
        .or_else(|| find_block(window, &ls, cap))
    else {
        return Err(bad("no block of T0 = … and dt = … rows", 1));
    };
    let datafile = datafile.map(|(_, _, _, head)| head);
    let names_at = start - 2;
    let units_at = start - 1;
    let headers = cells(text, &ls[names_at], delimiter, cap);
    let units = cells(text, &ls[units_at], delimiter, cap);
    if headers.len() > max_columns {
        return Err((
            LogErrorKind::TooManyColumns {
                found: headers.len(),
                max_columns,
                headerless: false,
            },
            Some(names_at + 1),
        ));
    }
    if headers.iter().any(String::is_empty) || headers.is_empty() {
        return Err(bad(
            "the names row above the channel information has an empty name",
            names_at + 1,
        ));
    }
    if units.len() > headers.len() || units.iter().any(|u| info_cell(u).is_some()) {
        return Err(bad(
            format!(
                "expected a row of units for the {} channels above the channel information, found {:?}",
                headers.len(),
                units.join(" ")
            ),
            units_at + 1,
        ));
    }

    // The block: one cell per channel, each `key = value`; `dt` and `T0` are read.
    let mut preamble: Vec<(usize, String, String)> = match &datafile {
        Some(head) => head.preamble.clone(),
        None => ls
            .iter()
            .take(names_at)
            .enumerate()
            .filter_map(|(i, l)| {
                let (k, v) = key_value(text.get(l.start..l.end)?)?;
                // A rate in the file header would be taken before `dt`: `dt` says it per channel.
                preamble_rate(&k, &v).is_none().then_some((i + 1, k, v))
            })
            .collect(),
    };
    if let Some(n) = datafile.as_ref().and_then(|h| h.channels)
        && n != headers.len()
    {
        return Err(bad(
            format!(
                "the file header says CHANNELS: {n}, the names line has {} names",
                headers.len()
            ),
            names_at + 1,
        ));
    }
    let mut interval = None;
    let mut t0 = None;
    for (k, l) in ls.iter().enumerate().take(end + 1).skip(start) {
        let row = cells(text, l, delimiter, cap);
        if row.len() > headers.len() {
            return Err(bad(
                format!(
                    "{} cells in a row of channel information, {} channel names",
                    row.len(),
                    headers.len()
                ),
                k + 1,
            ));
        }
        let pairs: Vec<(&str, &str)> = row.iter().filter_map(|c| info_cell(c)).collect();
        let Some(&(key, _)) = pairs.first() else {
            continue;
        };
        let values: Vec<&str> = pairs.iter().map(|(_, v)| *v).collect();
        if key.eq_ignore_ascii_case("dt") {
            if pairs.len() != headers.len() {
                return Err(bad(
                    format!(
                        "the dt row has {} intervals for {} channels",
                        pairs.len(),
                        headers.len()
                    ),
                    k + 1,
                ));
            }
            let s = common_interval(&values, k + 1)?;
            interval = Some((k + 1, s));
            continue;
        }
        if key.eq_ignore_ascii_case("T0") {
            t0 = values
                .iter()
                .find(|v| !v.is_empty())
                .map(|v| (*v).to_owned());
        }
        let mut distinct: Vec<&str> = Vec::new();
        for v in values {
            if !distinct.contains(&v) {
                distinct.push(v);
            }
        }
        preamble.push((k + 1, key.to_owned(), distinct.join("; ")));
    }
    let (dt_line, dt_s) = interval.ok_or_else(|| bad("no dt row", start + 1))?;
    // The interval as the preamble rate the time base reads (`dt`, seconds).
    preamble.push((dt_line, "dt".into(), format!("{dt_s:e} s")));

    // The data: the first non-blank line after the block.
    let first_data = (end + 1..ls.len())
        .find(|&k| !trim(text.get(ls[k].start..ls[k].end).unwrap_or(&[])).is_empty());
    let data_start = ls.get(end).map_or(text.len(), |l| l.next);
    let rows: Vec<Line> = first_data
        .map(|k| ls.iter().skip(k).take(200).copied().collect())
        .unwrap_or_default();
    let mark = super::dialect::data_mark(text, &rows, delimiter, cap);
    let first_row = first_data.and_then(|k| {
        let l = ls.get(k)?;
        let line = text.get(l.start..l.end)?;
        Some((k + 1, split_fields(line, delimiter, cap).0))
    });
    let row_bytes = if rows.is_empty() {
        16.0
    } else {
        rows.iter().map(|l| l.next - l.start).sum::<usize>() as f64 / rows.len() as f64
    };
    let mut units_row = units;
    units_row.resize(headers.len(), String::new());
    Ok(CatmanFile {
        sniffed: Sniffed {
            dialect: Dialect {
                delimiter,
                decimal_comma: mark == DecimalMark::Comma,
                preamble_lines: names_at,
                header_line: names_at + 1,
                units_line: Some(units_at + 1),
                bom,
                headerless: false,
                format: LogFormat::CatmanAscii,
            },
            headers,
            units_row: Some(units_row),
            data_start,
            first_row,
            mark,
            preamble,
            row_bytes,
            header_why: match &datafile {
                Some(head) => format!(
                    "the names line after the catman file header ({}), above the units row \
                     and {} lines of channel information (T0, dt, …)",
                    head.preamble
                        .iter()
                        .filter(|(_, k, _)| k == "format" || k == "CHANNELS")
                        .map(|(_, k, v)| if k == "format" {
                            v.clone()
                        } else {
                            format!("{k}: {v}")
                        })
                        .collect::<Vec<_>>()
                        .join(", "),
                    end + 1 - start
                ),
                None => "the channel names above the units row and the channel information \
                         (T0, dt)"
                    .into(),
            },
        },
        t0,
    })
}

#[cfg(test)]
mod tests {
    use super::super::{Channel, LogErrorKind, LogFormat, ReadOptions, read_log};
    use super::{info_cell, interval_s, is_catman};

    /// A catman export of 20 rows at dt = `dt`, the cells of each block row given per column.
    fn export(dt: [&str; 4], extra: &str) -> String {
        let mut out = String::from(
            "HBM catman ASCII export\nFile\tC:\\catman\\step.bin\n\
             Time  1 - default sample rate\tPump pressure\tControl piston pressure\tSwashplate angle\n\
             s\tbar\tbar\t°\n\
             T0 = 15.12.2026 09:30:00\tT0 = 15.12.2026 09:30:00\tT0 = 15.12.2026 09:30:00\tT0 = 15.12.2026 09:30:00\n",
        );
        out += &dt.map(|d| format!("dt = {d}")).join("\t");
        out += "\nSensor = -\tSensor = P15RVA1/500B\tSensor = P15RVA1/500B\tSensor = WA/10mm\n";
        out += extra;
        for i in 0..20 {
            let t = f64::from(i) * 0.0004;
            out += &format!(
                "{}\t{}\t{}\t{}\n",
                format!("{t:.4}").replace('.', ","),
                format!("{:.4}", 210.0 + f64::from(i)).replace('.', ","),
                format!("{:.4}", 88.0 - f64::from(i)).replace('.', ","),
                format!("{:.4}", 15.0).replace('.', ","),
            );
        }
        out
    }

    fn options() -> ReadOptions {
        ReadOptions {
            min_samples: 4,
            ..ReadOptions::default()
        }
    }

    #[test]
    fn cells_and_intervals() {
        assert_eq!(info_cell("dt = 0,4 ms"), Some(("dt", "0,4 ms")));
        assert_eq!(info_cell("Comment ="), Some(("Comment", "")));
        assert_eq!(info_cell("= 3"), None);
        assert_eq!(info_cell("210,5"), None);
        for (text, s) in [
            ("0,4 ms", 4e-4),
            ("500 ms", 0.5),
            ("0.0004 s", 4e-4),
            ("250 µs", 2.5e-4),
            ("2ms", 2e-3),
            ("1e-3", 1e-3),
        ] {
            let got = interval_s(text).unwrap();
            assert!((got - s).abs() < s * 1e-12, "{text}: {got}");
        }
        for bad in ["fast", "0 ms", "-1 s", "5 bar", "ms"] {
            assert!(interval_s(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn the_block_is_read_not_taken_for_the_header() {
        let text = export(
            ["0,4 ms"; 4],
            "Comment =\tComment = outlet\tComment =\tComment =\n",
        );
        assert!(is_catman(text.as_bytes()));
        let log = read_log("step.txt", text.as_bytes(), &options()).unwrap();
        assert_eq!(log.dialect.format, LogFormat::CatmanAscii);
        assert_eq!(log.dialect.format.name(), "catman-ascii");
        assert_eq!(
            (log.dialect.header_line, log.dialect.units_line),
            (3, Some(4))
        );
        assert!(log.dialect.decimal_comma);
        assert!(
            (log.sample_rate_hz - 2500.0).abs() < 1e-6,
            "{}",
            log.sample_rate_hz
        );
        assert_eq!(log.len(), 20);
        let ps = log.channel(Channel::Ps).unwrap();
        assert_eq!(ps.header, "Pump pressure");
        assert!((ps.values[3] - 213e5).abs() < 1e-6, "{}", ps.values[3]);
        let phi = log.channel(Channel::Phi).unwrap();
        assert!((phi.values[0] - 15f64.to_radians()).abs() < 1e-12);
        assert_eq!(log.start_stamp.as_deref(), Some("15.12.2026 09:30:00"));
        assert_eq!(
            log.metadata_value("Sensor"),
            Some("-; P15RVA1/500B; WA/10mm")
        );
        assert_eq!(log.metadata_value("Comment"), Some("; outlet"));
    }

    #[test]
    fn without_a_time_column_dt_is_the_interval() {
        let mut text = export(["0,4 ms"; 4], "");
        // Drop the time column from every line after the file header.
        text = text
            .lines()
            .enumerate()
            .map(|(i, l)| {
                if i < 2 {
                    l.to_owned()
                } else {
                    l.split_once('\t').map_or(l, |(_, rest)| rest).to_owned()
                }
            })
            .collect::<Vec<_>>()
            .join("\n");
        text = text.replace(
            "dt = 0,4 ms\tdt = 0,4 ms\tdt = 0,4 ms",
            "dt = 500 ms\tdt = 500 ms\tdt = 500 ms",
        );
        let log = read_log("slow.txt", text.as_bytes(), &options()).unwrap();
        assert!(
            (log.sample_rate_hz - 2.0).abs() < 1e-12,
            "{}",
            log.sample_rate_hz
        );
        assert_eq!(log.start_time_s, 0.0);
    }

    #[test]
    fn disagreeing_intervals_are_refused_at_their_line() {
        let text = export(["0,4 ms", "0,4 ms", "1 ms", "0,4 ms"], "");
        let e = read_log("mixed.txt", text.as_bytes(), &options()).unwrap_err();
        assert!(matches!(e.kind, LogErrorKind::BadCatman { .. }), "{e}");
        assert_eq!(e.line, Some(6));
        assert!(e.to_string().contains("1 ms"), "{e}");
    }

    #[test]
    fn an_unreadable_interval_says_so() {
        let text = export(["0,4 ms", "0,4 ms", "0,4 ms", "0,4 kg"], "");
        let e = read_log("unit.txt", text.as_bytes(), &options()).unwrap_err();
        assert!(matches!(e.kind, LogErrorKind::BadCatman { .. }), "{e}");
        assert_eq!(e.line, Some(6));
        assert!(e.to_string().contains("kg"), "{e}");
    }

    #[test]
    fn a_short_dt_row_is_refused() {
        let text = export(["0,4 ms"; 4], "").replace("\tdt = 0,4 ms\n", "\n");
        let e = read_log("short.txt", text.as_bytes(), &options()).unwrap_err();
        assert!(matches!(e.kind, LogErrorKind::BadCatman { .. }), "{e}");
        assert_eq!(e.line, Some(6));
    }

    #[test]
    fn a_csv_with_a_dt_line_is_not_catman() {
        let csv = "dt = 0.001\nTime [s],Ps [bar],Pcp [bar],phi [deg]\n0,1,2,3\n";
        assert!(!is_catman(csv.as_bytes()));
        let csv = "T0 = 0\ndt = 0.001\nTime [s],Ps [bar],Pcp [bar],phi [deg]\n0,1,2,3\n";
        assert!(
            !is_catman(csv.as_bytes()),
            "no names and units rows above the block"
        );
    }
}
