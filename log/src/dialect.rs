//! Sniffing a DAQ export: byte-order mark, line breaks, the delimiter, the decimal mark, the
//! metadata preamble and the header line (with an optional units row under it) — or, for a file
//! without a header that the caller mapped by index, the first row of numbers.
//!
//! Only the first [`SNIFF_BYTES`] (at most [`SNIFF_LINES`] lines) are looked at; the data rows
//! after them are read by [`super::body`].

use super::names::read_header;
use super::number::{DecimalMark, looks_numeric, parse_number, trim};
use super::stamp::looks_like_stamp;
use super::units::Unit;
use super::{HeaderlessHint, LogErrorKind};
use serde::{Deserialize, Serialize};

/// How much of the file the sniffer reads, bytes.
pub(crate) const SNIFF_BYTES: usize = 1 << 20;
/// How many lines of it, at most.
pub(crate) const SNIFF_LINES: usize = 2000;
/// Delimiters tried, in order of preference when they explain the file equally well.
const DELIMITERS: [u8; 3] = [b',', b';', b'\t'];
/// Data rows after the header that must look like data.
const CONFIRM_ROWS: usize = 5;

/// How a file was written, as sniffed.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Dialect {
    /// Field delimiter: `b','`, `b';'` or `b'\t'`.
    pub delimiter: u8,
    /// Numbers are written with a decimal comma (`3,5`); only with `;` or tab delimiters.
    pub decimal_comma: bool,
    /// Lines before the header (metadata, comments, blank lines).
    pub preamble_lines: usize,
    /// The header's line, 1-based; in a file without a header, the first data row's.
    pub header_line: usize,
    /// A line of units under the header (`s;bar;bar;deg`), 1-based, if there is one.
    #[serde(default)]
    pub units_line: Option<usize>,
    /// The file started with a UTF-8 byte-order mark.
    #[serde(default)]
    pub bom: bool,
    /// The file has no header line: rows of numbers (after the preamble), read by the caller's
    /// mapping by index; the columns are called `column 1`, `column 2`, …
    #[serde(default)]
    pub headerless: bool,
    /// The export format, recognised by the file's content.
    #[serde(default)]
    pub format: LogFormat,
}

/// Export formats the reader recognises by their content (not by the file name).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum LogFormat {
    /// Delimited text (CSV, TSV, `;` with decimal commas): a header, optionally a units row and
    /// a preamble of key/value lines, sniffed.
    #[default]
    Delimited,
    /// LabVIEW Measurement File (`.lvm`): its own header blocks give the separator, the decimal
    /// mark, the units and the sample interval.
    LabviewLvm,
    /// HBM catman ASCII export (catmanEasy, catmanAP): names and units rows, then a block of
    /// per-channel `T0 = …`, `dt = …` information that gives the start and the interval.
    CatmanAscii,
}

impl LogFormat {
    /// The name `inspect` prints: `delimited`, `labview-lvm`, `catman-ascii`.
    pub fn name(self) -> &'static str {
        match self {
            Self::Delimited => "delimited",
            Self::LabviewLvm => "labview-lvm",
            Self::CatmanAscii => "catman-ascii",
        }
    }
}

/// One line of the sniffed window: `text` without its terminator, `next` where the next begins.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Line {
    pub start: usize,
    pub end: usize,
    pub next: usize,
}

/// What the sniffer found.
#[derive(Debug, Clone)]
pub(crate) struct Sniffed {
    pub dialect: Dialect,
    /// Header fields as text (quotes removed), trailing empty fields dropped; `column 1`,
    /// `column 2`, … in a file without a header.
    pub headers: Vec<String>,
    /// The units row's fields, if any, as text.
    pub units_row: Option<Vec<String>>,
    /// Byte offset (into the text after the BOM) of the first line after the header/units row.
    pub data_start: usize,
    /// The first data row: its 1-based line and its fields (quotes removed), if there is one.
    pub first_row: Option<(usize, Vec<Vec<u8>>)>,
    /// The decimal mark the sniffed data rows use (may be unknown: integers only).
    pub mark: DecimalMark,
    /// The preamble's key/value lines, with their 1-based line numbers.
    pub preamble: Vec<(usize, String, String)>,
    /// Mean length of the sniffed data rows in bytes (for reserving memory).
    pub row_bytes: f64,
    /// Why the header is the header and the non-blank lines before it were not (at most
    /// [`PASSED_OVER`] of them, the last), for the message when it names no channel needed.
    pub header_why: String,
}

/// Lines before the header explained in messages, at most.
const PASSED_OVER: usize = 6;

/// A sniffing failure, with the 1-based line it concerns.
pub(crate) type SniffError = (LogErrorKind, Option<usize>);

/// The text after a UTF-8 byte-order mark, and whether there was one.
pub(crate) fn strip_bom(bytes: &[u8]) -> (&[u8], bool) {
    match bytes.strip_prefix(b"\xEF\xBB\xBF") {
        Some(rest) => (rest, true),
        None => (bytes, false),
    }
}

/// Reject what is plainly not a text export: UTF-16, NUL bytes.
pub(crate) fn check_text(text: &[u8]) -> Result<(), LogErrorKind> {
    if text.starts_with(b"\xFF\xFE") || text.starts_with(b"\xFE\xFF") {
        return Err(LogErrorKind::NotText {
            reason: "UTF-16 byte-order mark; save the export as UTF-8".into(),
        });
    }
    let window = text.get(..SNIFF_BYTES).unwrap_or(text);
    // `contains` looks a word at a time; the place only for the message.
    if window.contains(&0)
        && let Some(at) = window.iter().position(|&b| b == 0)
    {
        return Err(LogErrorKind::NotText {
            reason: format!("a NUL byte at byte {at}"),
        });
    }
    Ok(())
}

/// Split `window` into lines at `\n`, `\r\n` or a lone `\r`. A last line cut off by the window
/// end (`complete == false`) is dropped.
pub(crate) fn lines(window: &[u8], complete: bool, max_lines: usize) -> Vec<Line> {
    let mut out = Vec::new();
    let mut start = 0;
    let mut i = 0;
    while i < window.len() && out.len() < max_lines {
        match window.get(i) {
            Some(b'\n') => {
                out.push(Line {
                    start,
                    end: i,
                    next: i + 1,
                });
                i += 1;
                start = i;
            }
            Some(b'\r') => {
                let next = if window.get(i + 1) == Some(&b'\n') {
                    i + 2
                } else {
                    i + 1
                };
                out.push(Line {
                    start,
                    end: i,
                    next,
                });
                i = next;
                start = i;
            }
            _ => i += 1,
        }
    }
    if complete && start < window.len() && out.len() < max_lines {
        out.push(Line {
            start,
            end: window.len(),
            next: window.len(),
        });
    }
    out
}

/// The 1-based line of byte `offset`, counting line breaks as [`lines`] does.
pub(crate) fn line_at(text: &[u8], offset: usize) -> usize {
    let head = text.get(..offset).unwrap_or(text);
    let mut n: usize = 1;
    let mut prev_cr = false;
    for &b in head {
        match b {
            b'\n' if prev_cr => {}
            b'\n' | b'\r' => n = n.saturating_add(1),
            _ => {}
        }
        prev_cr = b == b'\r';
    }
    n
}

/// The byte offset where 1-based `line` begins, counting line breaks as [`lines`] does (the
/// text's end when it has fewer lines).
pub(crate) fn offset_of_line(text: &[u8], line: usize) -> usize {
    let mut n: usize = 1;
    let mut i = 0;
    while n < line {
        match text.get(i) {
            None => return text.len(),
            Some(b'\r') if text.get(i + 1) == Some(&b'\n') => {
                i += 2;
                n += 1;
            }
            Some(b'\n' | b'\r') => {
                i += 1;
                n += 1;
            }
            Some(_) => i += 1,
        }
    }
    i
}

/// The fields of one line (quotes removed, `""` inside quotes is one quote), at most `cap`;
/// and how many fields the line has in all.
pub(crate) fn split_fields(line: &[u8], delim: u8, cap: usize) -> (Vec<Vec<u8>>, usize) {
    if line.contains(&b'"') {
        return split_quoted(line, delim, cap);
    }
    // No quotes: the pieces between delimiters, as [`split_quoted`] copies them.
    let mut fields = Vec::new();
    let mut count = 0usize;
    for piece in line.split(|&b| b == delim) {
        count += 1;
        if fields.len() < cap {
            fields.push(piece.to_vec());
        }
    }
    (fields, count)
}

/// [`split_fields`] a byte at a time, quotes and all.
fn split_quoted(line: &[u8], delim: u8, cap: usize) -> (Vec<Vec<u8>>, usize) {
    let mut fields = Vec::new();
    let mut count = 0usize;
    let mut field = Vec::new();
    let mut in_quotes = false;
    let mut at_start = true;
    let mut i = 0;
    while let Some(&b) = line.get(i) {
        if in_quotes {
            if b == b'"' {
                if line.get(i + 1) == Some(&b'"') {
                    field.push(b'"');
                    i += 1;
                } else {
                    in_quotes = false;
                }
            } else {
                field.push(b);
            }
        } else if b == delim {
            count += 1;
            if fields.len() < cap {
                fields.push(std::mem::take(&mut field));
            } else {
                field.clear();
            }
            at_start = true;
            i += 1;
            continue;
        } else if b == b'"' && at_start && trim(&field).is_empty() {
            field.clear();
            in_quotes = true;
        } else {
            field.push(b);
        }
        at_start = false;
        i += 1;
    }
    count += 1;
    if fields.len() < cap {
        fields.push(field);
    }
    (fields, count)
}

/// Header text: UTF-8, or Latin-1 (Windows DAQ software writes `°` as the byte 0xB0).
pub(crate) fn decode(field: &[u8]) -> String {
    decoded(field).into_owned()
}

/// [`decode`], borrowed when the field is UTF-8.
fn decoded(field: &[u8]) -> std::borrow::Cow<'_, str> {
    let t = trim(field);
    match std::str::from_utf8(t) {
        Ok(s) => std::borrow::Cow::Borrowed(s),
        Err(_) => std::borrow::Cow::Owned(t.iter().map(|&b| char::from(b)).collect()),
    }
}

/// A line's shape under one delimiter.
#[derive(Debug, Clone, Copy, Default)]
struct Shape {
    /// Fields without the trailing empty ones.
    fields: usize,
    /// All fields.
    raw_fields: usize,
    nonempty: usize,
    numeric: usize,
    /// Dates and times of day (`2026-11-03`, `18:00:00.125`): not words.
    stamps: usize,
    units: usize,
    /// Short unit-shaped words the reader does not know (`kN`, `mV/V`, `[Nm]`).
    unit_like: usize,
}

impl Shape {
    fn of(line: &[u8], delim: u8, cap: usize) -> Shape {
        let (fields, raw_fields) = split_fields(line, delim, cap);
        let comma_ok = delim != b',';
        let mut s = Shape {
            raw_fields,
            ..Shape::default()
        };
        for (i, f) in fields.iter().enumerate() {
            let t = trim(f);
            if t.is_empty() {
                continue;
            }
            s.fields = i + 1;
            s.nonempty += 1;
            if looks_numeric(t, comma_ok) {
                s.numeric += 1;
            } else if looks_like_stamp(t) {
                s.stamps += 1;
            } else if is_unit_cell(t) {
                s.units += 1;
            } else if is_unit_shaped(t) {
                s.unit_like += 1;
            }
        }
        if raw_fields > fields.len() {
            // Past the cap: the count is all that matters (the header is too wide anyway).
            s.fields = raw_fields;
        }
        s
    }

    fn is_blank(&self) -> bool {
        self.nonempty == 0
    }

    /// Mostly words.
    fn is_header(&self) -> bool {
        self.nonempty > 0 && (self.numeric + self.stamps) * 2 < self.nonempty
    }

    /// More numbers (and stamps) than words, in as many fields as `header` has.
    fn is_data_for(&self, header: &Shape) -> bool {
        (self.numeric + self.stamps) * 2 > self.nonempty
            && self.fields <= header.fields
            && header.fields <= self.raw_fields
    }

    /// Only numbers and stamps: a row of a file without a header.
    fn is_numbers(&self) -> bool {
        self.nonempty > 0 && self.numeric + self.stamps == self.nonempty
    }

    /// As many fields as `row` has (trailing empty ones aside).
    fn is_as_wide_as(&self, row: &Shape) -> bool {
        self.fields <= row.fields && row.fields <= self.raw_fields
    }

    /// Only units (and `-`) in at most as many fields as `header` has.
    fn is_units_for(&self, header: &Shape) -> bool {
        self.units >= 1
            && self.numeric == 0
            && self.stamps == 0
            && self.fields <= header.fields
            && (self.units * 2 >= self.nonempty
                || (self.units + self.unit_like) * 2 > self.nonempty)
    }
}

/// A unit the reader may not know, by its shape: at most 8 characters, optionally in brackets,
/// letters in runs of at most 5 (`kN`, `mV/V`, `N·m`, `m/s^2`, `[Volts]`), no spaces. Counted
/// towards a units row only beside at least one known unit, so a second line of names is not
/// taken for one; an unknown unit is an error only for a column that is read (columns.rs).
fn is_unit_shaped(t: &[u8]) -> bool {
    let s = decoded(t);
    let s = s
        .trim()
        .trim_start_matches(['[', '('])
        .trim_end_matches([']', ')']);
    if s.is_empty() || s.chars().count() > 8 {
        return false;
    }
    let mut run = 0;
    for c in s.chars() {
        if c.is_alphabetic() {
            run += 1;
            if run > 5 {
                return false;
            }
        } else if c.is_ascii_digit() || "/^·*-%°µ'".contains(c) {
            run = 0;
        } else {
            return false;
        }
    }
    s.chars().any(|c| c.is_alphabetic() || c == '%')
}

fn is_unit_cell(t: &[u8]) -> bool {
    let s = decoded(t);
    s == "-" || Unit::parse(&s).is_some()
}

/// The shapes of the lines under one delimiter, each found when first asked for.
struct Shapes<'a> {
    text: &'a [u8],
    lines: &'a [Line],
    delim: u8,
    cap: usize,
    known: Vec<Option<Shape>>,
}

impl<'a> Shapes<'a> {
    fn new(text: &'a [u8], lines: &'a [Line], delim: u8, cap: usize) -> Self {
        Self {
            text,
            lines,
            delim,
            cap,
            known: vec![None; lines.len()],
        }
    }

    /// The shape of line `i` (of the lines); a blank shape past them.
    fn get(&mut self, i: usize) -> Shape {
        let (text, delim, cap) = (self.text, self.delim, self.cap);
        let Some(l) = self.lines.get(i) else {
            return Shape::default();
        };
        match self.known.get_mut(i) {
            Some(Some(s)) => *s,
            Some(slot) => *slot.insert(Shape::of(
                text.get(l.start..l.end).unwrap_or(&[]),
                delim,
                cap,
            )),
            None => Shape::default(),
        }
    }

    /// The first line from `from` on that is not blank.
    fn next_nonblank(&mut self, from: usize) -> Option<usize> {
        (from..self.lines.len()).find(|&j| !self.get(j).is_blank())
    }
}

/// A header candidate under one delimiter.
#[derive(Debug, Clone, Copy)]
struct Found {
    delimiter: u8,
    header: usize,
    units: Option<usize>,
    /// The first data line (index into the lines), or `lines.len()` when there is none.
    data: usize,
    fields: usize,
    /// No header: `header` is the first data line.
    headerless: bool,
}

/// Find the header under `delim`: the first line that is mostly words and is followed (after an
/// optional units row and blank lines) by data rows of its width: [`CONFIRM_ROWS`] of them, or
/// fewer that end the file or end in a line that is not another header (a short key/value table
/// in a preamble ends in the real header).
fn find_header(text: &[u8], lines: &[Line], delim: u8, cap: usize) -> Option<Found> {
    // The lines' shapes as they are looked at (a header near the top leaves the rest alone).
    let mut shapes = Shapes::new(text, lines, delim, cap);
    for i in 0..lines.len() {
        let h = shapes.get(i);
        if !h.is_header() {
            continue;
        }
        let h = &h;
        let Some(mut j) = shapes.next_nonblank(i + 1) else {
            continue;
        };
        let mut units = None;
        if shapes.get(j).is_units_for(h) {
            units = Some(j);
            match shapes.next_nonblank(j + 1) {
                Some(k) => j = k,
                None => continue,
            }
        }
        let mut confirmed = 0;
        let mut k = Some(j);
        while let Some(r) = k {
            if confirmed == CONFIRM_ROWS || !shapes.get(r).is_data_for(h) {
                break;
            }
            confirmed += 1;
            k = shapes.next_nonblank(r + 1);
        }
        let enough = confirmed == CONFIRM_ROWS || k.is_none_or(|r| !shapes.get(r).is_header());
        if confirmed >= 1 && enough {
            return Some(Found {
                delimiter: delim,
                header: i,
                units,
                data: j,
                fields: h.fields,
                headerless: false,
            });
        }
    }
    None
}

/// The first data row of a file without a header under `delim`: the first line of only numbers
/// and stamps, if the next non-blank line (when there is one) is another of its width. The
/// lines before it are the preamble. A first such line that the next does not match (a lone
/// number in the preamble) is not skipped: rows of numbers are not guessed out of the middle of
/// a file. (A later row of another width is the body's ragged row, as in a file with a header.)
fn find_rows(text: &[u8], lines: &[Line], delim: u8, cap: usize) -> Option<Found> {
    let shapes: Vec<Shape> = lines
        .iter()
        .map(|l| Shape::of(text.get(l.start..l.end).unwrap_or(&[]), delim, cap))
        .collect();
    let first = shapes.iter().position(Shape::is_numbers)?;
    let row = shapes[first];
    if let Some(next) = shapes.iter().skip(first + 1).find(|s| !s.is_blank())
        && !(next.is_numbers() && next.is_as_wide_as(&row))
    {
        return None;
    }
    Some(Found {
        delimiter: delim,
        header: first,
        units: None,
        data: first,
        fields: row.fields,
        headerless: true,
    })
}

/// Sniff the dialect, preamble and header of `text` (after the BOM). A file without a header is
/// read as rows of numbers when `headerless` is `None` (the caller mapped every required column
/// by index); else it is rejected with that hint.
pub(crate) fn sniff(
    text: &[u8],
    bom: bool,
    max_columns: usize,
    headerless: Option<HeaderlessHint>,
) -> Result<Sniffed, SniffError> {
    let complete = text.len() <= SNIFF_BYTES;
    let window = text.get(..SNIFF_BYTES).unwrap_or(text);
    let lines = lines(window, complete, SNIFF_LINES);
    let cap = max_columns.saturating_add(1);

    // Excel's `sep=;` first line fixes the delimiter.
    let forced = lines.first().and_then(|l| {
        let first = trim(text.get(l.start..l.end)?);
        match first.strip_prefix(b"sep=")? {
            [d] if DELIMITERS.contains(d) => Some(*d),
            _ => None,
        }
    });
    let candidates: Vec<u8> = forced.map_or_else(|| DELIMITERS.to_vec(), |d| vec![d]);
    let mut best: Option<Found> = None;
    for &d in &candidates {
        if let Some(f) = find_header(text, &lines, d, cap) {
            let better = match best {
                None => true,
                Some(b) => f.fields > b.fields || (f.fields == b.fields && f.header < b.header),
            };
            if better {
                best = Some(f);
            }
        }
    }
    let found = match best.or_else(|| header_only(text, &lines, complete, &candidates, cap)) {
        Some(f) => f,
        None => {
            let no_header = |hint| {
                (
                    LogErrorKind::NoHeader {
                        lines_scanned: lines.len(),
                        headerless: hint,
                    },
                    None,
                )
            };
            if let Some(hint) = headerless {
                return Err(no_header(hint));
            }
            let mut rows: Option<Found> = None;
            for &d in &candidates {
                if let Some(f) = find_rows(text, &lines, d, cap)
                    && rows.is_none_or(|b| {
                        f.fields > b.fields || (f.fields == b.fields && f.header < b.header)
                    })
                {
                    rows = Some(f);
                }
            }
            rows.ok_or_else(|| no_header(HeaderlessHint::NoRows))?
        }
    };

    let header_line = lines.get(found.header).copied().unwrap_or(Line {
        start: 0,
        end: 0,
        next: 0,
    });
    let (fields, count) = split_fields(
        text.get(header_line.start..header_line.end).unwrap_or(&[]),
        found.delimiter,
        cap,
    );
    let mut headers: Vec<String> = fields.iter().map(|f| decode(f)).collect();
    while headers.last().is_some_and(|h| h.is_empty()) {
        headers.pop();
    }
    if found.headerless {
        for (k, h) in headers.iter_mut().enumerate() {
            *h = format!("column {}", k + 1);
        }
    }
    let width = if count > fields.len() {
        count
    } else {
        headers.len()
    };
    if width > max_columns {
        return Err((
            LogErrorKind::TooManyColumns {
                found: width,
                max_columns,
                headerless: found.headerless,
            },
            Some(found.header + 1),
        ));
    }

    let units_row = found.units.and_then(|u| lines.get(u)).map(|l| {
        let (f, _) = split_fields(
            text.get(l.start..l.end).unwrap_or(&[]),
            found.delimiter,
            cap,
        );
        f.iter().map(|x| decode(x)).collect::<Vec<String>>()
    });
    let data_start = if found.headerless {
        header_line.start
    } else {
        let after_header = found.units.unwrap_or(found.header);
        lines.get(after_header).map_or(text.len(), |l| l.next)
    };
    let first_row = lines.get(found.data).map(|l| {
        let line = text.get(l.start..l.end).unwrap_or(&[]);
        (found.data + 1, split_fields(line, found.delimiter, cap).0)
    });

    // The decimal mark and the mean row length from the sniffed data rows.
    let data_rows: Vec<Line> = lines.iter().skip(found.data).take(200).copied().collect();
    let mark = if found.delimiter == b',' {
        DecimalMark::Point
    } else {
        data_mark(text, &data_rows, found.delimiter, cap)
    };
    let rows = data_rows.len();
    let row_bytes: usize = data_rows.iter().map(|l| l.next - l.start).sum();

    let preamble = lines
        .iter()
        .take(found.header)
        .enumerate()
        .filter_map(|(i, l)| {
            let (key, value) = key_value(text.get(l.start..l.end)?)?;
            Some((i + 1, key, value))
        })
        .collect();

    Ok(Sniffed {
        dialect: Dialect {
            delimiter: found.delimiter,
            decimal_comma: mark == DecimalMark::Comma,
            preamble_lines: found.header,
            header_line: found.header + 1,
            units_line: found.units.map(|u| u + 1),
            bom,
            headerless: found.headerless,
            format: LogFormat::Delimited,
        },
        headers,
        units_row,
        data_start,
        first_row,
        mark,
        preamble,
        row_bytes: if rows > 0 {
            row_bytes as f64 / rows as f64
        } else {
            16.0
        },
        header_why: if found.headerless {
            String::new()
        } else {
            let mut why =
                "the first line of names followed by rows of numbers as wide as it".to_owned();
            let before = passed_over(text, &lines, found.header, found.delimiter, cap);
            if !before.is_empty() {
                why.push_str("; before it, ");
                why.push_str(&before.join("; "));
            }
            why
        },
    })
}

/// Why each non-blank line before the header (`header`, an index into `lines`) under `delim`
/// was not taken as the header: the tests of [`find_header`], said in words.
fn passed_over(text: &[u8], lines: &[Line], header: usize, delim: u8, cap: usize) -> Vec<String> {
    let line_of = |l: &Line| text.get(l.start..l.end).unwrap_or(&[]);
    let shapes: Vec<Shape> = lines
        .iter()
        .take(header.saturating_add(CONFIRM_ROWS + 2))
        .map(|l| Shape::of(line_of(l), delim, cap))
        .collect();
    let next_nonblank = |from: usize| (from..shapes.len()).find(|&j| !shapes[j].is_blank());
    let earlier: Vec<usize> = (0..header.min(shapes.len()))
        .filter(|&i| !shapes[i].is_blank())
        .collect();
    let skipped = earlier.len().saturating_sub(PASSED_OVER);
    let mut out: Vec<String> = Vec::new();
    if skipped > 0 {
        out.push(format!("{skipped} lines before these"));
    }
    for &i in earlier.iter().skip(skipped) {
        let h = shapes[i];
        let shown = super::error::quoted(&decode(line_of(&lines[i])));
        let why = if !h.is_header() {
            format!(
                "is not mostly names ({} of its {} fields are numbers or dates)",
                h.numeric + h.stamps,
                h.nonempty
            )
        } else {
            let mut j = next_nonblank(i + 1);
            if let Some(u) = j
                && shapes[u].is_units_for(&h)
            {
                j = next_nonblank(u + 1);
            }
            match j {
                Some(r) if !shapes[r].is_data_for(&h) => {
                    let next = shapes[r];
                    if next.is_header() {
                        format!(
                            "is followed by line {} of names, not by rows of numbers",
                            r + 1
                        )
                    } else {
                        let fields = |n: usize| {
                            if n == 1 {
                                "1 field".to_owned()
                            } else {
                                format!("{n} fields")
                            }
                        };
                        format!(
                            "has {}, and line {} after it has {}",
                            fields(h.fields),
                            r + 1,
                            fields(next.fields)
                        )
                    }
                }
                _ => {
                    "is followed by too few rows of numbers before another line of names".to_owned()
                }
            }
        };
        out.push(format!("line {} {shown} {why}", i + 1));
    }
    out
}

/// The decimal mark of the first 200 of `rows` (a comma in a tab or `;` file is a decimal
/// comma when more numbers have one than a point); `Unknown` when no number has a fraction.
pub(crate) fn data_mark(text: &[u8], rows: &[Line], delimiter: u8, cap: usize) -> DecimalMark {
    let (mut points, mut commas) = (0usize, 0usize);
    for l in rows.iter().take(200) {
        let (fields, _) = split_fields(text.get(l.start..l.end).unwrap_or(&[]), delimiter, cap);
        for f in &fields {
            let mut m = DecimalMark::Unknown;
            if parse_number(f, &mut m).is_ok() {
                match m {
                    DecimalMark::Point => points += 1,
                    DecimalMark::Comma => commas += 1,
                    DecimalMark::Unknown => {}
                }
            }
        }
    }
    match (points, commas) {
        (0, 0) => DecimalMark::Unknown,
        (p, c) if c > p => DecimalMark::Comma,
        _ => DecimalMark::Point,
    }
}

/// A file that ends with its header (no data rows): the last non-blank line, if it is words.
fn header_only(
    text: &[u8],
    lines: &[Line],
    complete: bool,
    candidates: &[u8],
    cap: usize,
) -> Option<Found> {
    if !complete {
        return None;
    }
    let (i, l) = lines
        .iter()
        .enumerate()
        .rev()
        .find(|(_, l)| !trim(text.get(l.start..l.end).unwrap_or(&[])).is_empty())?;
    let line = text.get(l.start..l.end)?;
    let mut best: Option<Found> = None;
    for &d in candidates {
        let s = Shape::of(line, d, cap);
        if s.is_header() && s.nonempty == s.fields && best.is_none_or(|b| s.fields > b.fields) {
            best = Some(Found {
                delimiter: d,
                header: i,
                units: None,
                data: lines.len(),
                fields: s.fields,
                headerless: false,
            });
        }
    }
    // Only when it names something the reader knows: a sentence is not a header.
    let found = best?;
    let (fields, _) = split_fields(line, found.delimiter, cap);
    fields
        .iter()
        .any(|f| read_header(&decode(f)).guess.is_some())
        .then_some(found)
}

/// A preamble line as key and value: `Serial: 165`, `# rate=10 kHz`, `Date;2026-11-03`,
/// `Operator,J. Smith`. Comment marks (`#`, `%`, `//`) and quotes are dropped; a line without a
/// separator is a key with an empty value. Blank lines and Excel's `sep=` give nothing.
pub(crate) fn key_value(line: &[u8]) -> Option<(String, String)> {
    let text = decode(line);
    let mut t = text.trim();
    for mark in ["//", "#", "%"] {
        t = t.trim_start_matches(mark).trim_start();
    }
    if t.is_empty() || t.starts_with("sep=") {
        return None;
    }
    let sep = t.find([':', '=', ';', ',', '\t']);
    let (key, value) = match sep {
        Some(i) => (t.get(..i).unwrap_or(""), t.get(i + 1..).unwrap_or("")),
        None => (t, ""),
    };
    let clean = |s: &str| {
        s.trim()
            .trim_matches(|c| c == ';' || c == ',' || c == '\t')
            .trim()
            .trim_matches('"')
            .trim()
            .to_owned()
    };
    let key = clean(key);
    if key.is_empty() {
        return None;
    }
    Some((key, clean(value)))
}

/// The sample rate a preamble line gives, Hz: `Sample rate: 10000 Hz`, `rate=10 kHz`,
/// `Sampling interval: 0.1 ms`, `Sample rate [Hz];10000`. `None` when the key is not about the
/// sample rate; `Some(Err(text))` when it is but the value is not a usable rate.
pub(crate) fn preamble_rate(key: &str, value: &str) -> Option<Result<f64, String>> {
    let (name, key_unit) = match key.find(['[', '(']) {
        Some(i) => (
            key.get(..i).unwrap_or(key),
            key.get(i..)
                .map(|u| u.trim_matches(|c| "[]() ".contains(c))),
        ),
        None => (key, None),
    };
    let compact: String = name
        .chars()
        .filter(|c| c.is_alphanumeric())
        .flat_map(char::to_lowercase)
        .collect();
    const RATE: [&str; 14] = [
        "samplerate",
        "samplingrate",
        "rate",
        "fs",
        "samplingfrequency",
        "samplefrequency",
        "scanrate",
        "acquisitionrate",
        "samplespersecond",
        "samplerateperchannel",
        "srate",
        "frequency",
        "samplingfreq",
        "samplefreq",
    ];
    const INTERVAL: [&str; 11] = [
        "deltax",
        "samplinginterval",
        "sampleinterval",
        "interval",
        "dt",
        "timestep",
        "sampleperiod",
        "samplingperiod",
        "deltat",
        "timeinterval",
        "sampletime",
    ];
    let is_rate = RATE.contains(&compact.as_str());
    let is_interval = INTERVAL.contains(&compact.as_str());
    if !is_rate && !is_interval {
        return None;
    }
    let bad = || Err(format!("{key}: {value}"));
    let spaced = value.replace([';', '\t'], " ");
    let mut parts = spaced.split_whitespace();
    let Some(number) = parts.next() else {
        return Some(bad());
    };
    // `10kHz`: the number and unit written together.
    let split = number
        .find(|c: char| c.is_alphabetic() && c != 'e' && c != 'E')
        .unwrap_or(number.len());
    let (digits, glued) = number.split_at(split);
    let mut mark = DecimalMark::Unknown;
    let Ok(v) = parse_number(digits.as_bytes(), &mut mark) else {
        return Some(bad());
    };
    let unit_text: String = if glued.is_empty() {
        parts.collect::<Vec<_>>().join("")
    } else {
        glued.to_owned()
    };
    let unit_text = if unit_text.is_empty() {
        key_unit.unwrap_or("").to_owned()
    } else {
        unit_text
    };
    let unit = unit_text.to_lowercase();
    let hz = match unit.as_str() {
        "" if is_rate => Some(v),
        "" => Some(1.0 / v),
        "hz" | "s/s" | "sa/s" | "sps" | "samples/s" | "1/s" | "/s" | "samples/sec" => Some(v),
        "khz" | "ks/s" | "ksa/s" | "ksps" => Some(v * 1e3),
        "mhz" | "ms/s" | "msps" => Some(v * 1e6),
        "s" | "sec" => Some(1.0 / v),
        "ms" | "msec" => Some(1e3 / v),
        "us" | "µs" | "μs" | "usec" => Some(1e6 / v),
        _ => None,
    };
    match hz {
        Some(r) if r.is_finite() && r > 0.0 => Some(Ok(r)),
        _ => Some(bad()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unit_shaped_words() {
        for u in ["kN", "N", "mm", "mV/V", "[Nm]", "m/s^2", "Volts", "%", "°C"] {
            assert!(is_unit_shaped(u.as_bytes()), "{u}");
        }
        for w in [
            "Pressure",
            "Pump pressure",
            "12.5",
            "",
            "Ps [bar]",
            "Newtons",
        ] {
            assert!(!is_unit_shaped(w.as_bytes()), "{w}");
        }
    }

    #[test]
    fn line_breaks() {
        let t = b"a\r\nb\rc\nd";
        let ls = lines(t, true, 100);
        assert_eq!(ls.len(), 4);
        assert_eq!(&t[ls[1].start..ls[1].end], b"b");
        assert_eq!(line_at(t, ls[3].start), 4);
        assert_eq!(line_at(t, 0), 1);
        assert_eq!(lines(b"a\nb", false, 100).len(), 1, "cut-off line dropped");
    }

    #[test]
    fn lines_without_quotes_split_as_with_them() {
        for line in [
            &b""[..],
            b",",
            b"a,b,,c,",
            b" x ; y\t;z ",
            b"0.000100,470.61,286.58,9.8547",
            b"1,2,3,4,5,6,7,8,9,10",
        ] {
            for delim in [b',', b';', b'\t'] {
                for cap in [0, 1, 3, 64] {
                    assert_eq!(
                        split_fields(line, delim, cap),
                        split_quoted(line, delim, cap),
                        "{line:?} {delim} {cap}"
                    );
                }
            }
        }
    }

    #[test]
    fn fields() {
        let (f, n) = split_fields(b"\"Ps [psi]\",\"a \"\"q\"\"\",x", b',', 10);
        assert_eq!(n, 3);
        assert_eq!(f[0], b"Ps [psi]");
        assert_eq!(f[1], b"a \"q\"");
        let (f, n) = split_fields(b"a,b,c,d", b',', 2);
        assert_eq!((f.len(), n), (2, 4));
        assert_eq!(decode(b"Temp [\xB0C]"), "Temp [°C]");
    }

    #[test]
    fn key_values() {
        let kv = |s: &str| key_value(s.as_bytes());
        assert_eq!(kv("Serial: 165"), Some(("Serial".into(), "165".into())));
        assert_eq!(kv("# rate=10 kHz"), Some(("rate".into(), "10 kHz".into())));
        assert_eq!(
            kv("Date;2026-11-03;;"),
            Some(("Date".into(), "2026-11-03".into()))
        );
        assert_eq!(
            kv("Operator,J. Smith"),
            Some(("Operator".into(), "J. Smith".into()))
        );
        assert_eq!(
            kv("Start: 10:22:01"),
            Some(("Start".into(), "10:22:01".into()))
        );
        assert_eq!(kv("  "), None);
    }

    #[test]
    fn rates() {
        assert_eq!(preamble_rate("Sample rate", "10000 Hz"), Some(Ok(10000.0)));
        assert_eq!(preamble_rate("rate", "10 kHz"), Some(Ok(10000.0)));
        assert_eq!(preamble_rate("rate", "10kHz"), Some(Ok(10000.0)));
        assert_eq!(
            preamble_rate("Sampling interval", "0.1 ms"),
            Some(Ok(10000.0))
        );
        assert_eq!(preamble_rate("Sample rate [Hz]", "2500"), Some(Ok(2500.0)));
        assert_eq!(preamble_rate("Samplerate", "2,5 kHz"), Some(Ok(2500.0)));
        assert_eq!(preamble_rate("dt", "0.001"), Some(Ok(1000.0)));
        assert!(matches!(preamble_rate("Sample rate", "fast"), Some(Err(_))));
        assert!(matches!(preamble_rate("Sample rate", "0 Hz"), Some(Err(_))));
        assert_eq!(preamble_rate("Serial", "165"), None);
    }
}
