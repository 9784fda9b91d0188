//! LabVIEW measurement files (`.lvm`, "LabVIEW Measurement" text): recognised by their first
//! line, read by their own header rather than sniffed.
//!
//! An LVM file is a file header and one or more segments, each header ended by a line
//! `***End_of_Header***`:
//!
//! ```text
//! LabVIEW Measurement
//! Writer_Version  2            Separator  Tab       Decimal_Separator  .
//! X_Columns  One               (No: the X column is left empty; Multi: one per channel)
//! ***End_of_Header***
//! Channels  3
//! Samples  1000  1000  1000
//! Y_Unit_Label  psi  psi  deg
//! X_Dimension  Time  Time  Time
//! X0  0.0  0.0  0.0
//! Delta_X  0.0001  0.0001  0.0001
//! ***End_of_Header***
//! X_Value  Ps  Pcp  Swash  Comment
//! 0.0000  3.1  1.2  9.8
//! ```
//!
//! The channel-names line has one more field than the data (`Comment`); the sample interval is
//! the segment's `Delta_X` (seconds for an `X_Dimension` of `Time`), the units are
//! `Y_Unit_Label`. The time base is the X column when the file writes one (`X_Columns One`, or
//! the first of `Multi`), else `Delta_X`. Only the first segment is read (a warning says how many
//! there are).

use super::dialect::{
    Dialect, Line, LogFormat, SniffError, Sniffed, decode, line_at, lines, split_fields,
};
use super::number::{DecimalMark, trim};
use super::{BlockStart, LogBlock, LogErrorKind};

/// The first line of every LVM file.
const MAGIC: &[u8] = b"LabVIEW Measurement";
const END_OF_HEADER: &[u8] = b"***End_of_Header***";
/// Lines of file and segment header read, at most (real headers have 10–30).
const MAX_HEADER_LINES: usize = 400;

/// The file is an LVM export (its first non-blank line says so).
pub(crate) fn is_lvm(text: &[u8]) -> bool {
    let start = text
        .iter()
        .position(|b| !b.is_ascii_whitespace())
        .unwrap_or(text.len());
    text.get(start..)
        .is_some_and(|rest| rest.starts_with(MAGIC))
}

/// What [`sniff`] found: the reader's view of the file, and where the first segment's data end
/// (bytes into the text; the data after it belong to further segments).
#[derive(Debug, Clone)]
pub(crate) struct LvmFile {
    pub sniffed: Sniffed,
    pub data_end: usize,
    /// Where the first segment's header begins (after the file header), bytes.
    pub header_end: usize,
    /// Each segment's bytes, from its header to the next segment's.
    pub segments: Vec<(usize, usize)>,
}

fn bad(reason: impl Into<String>, line: Option<usize>) -> SniffError {
    (
        LogErrorKind::BadLvm {
            reason: reason.into(),
        },
        line,
    )
}

/// The fields of a header line: the key and its values, without the trailing empty ones.
fn fields(text: &[u8], line: &Line, delimiter: u8, cap: usize) -> Vec<String> {
    let (f, _) = split_fields(
        text.get(line.start..line.end).unwrap_or(&[]),
        delimiter,
        cap,
    );
    let mut out: Vec<String> = f.iter().map(|x| decode(x).trim().to_owned()).collect();
    while out.last().is_some_and(String::is_empty) {
        out.pop();
    }
    out
}

fn is_end(text: &[u8], line: &Line) -> bool {
    trim(text.get(line.start..line.end).unwrap_or(&[])).starts_with(END_OF_HEADER)
}

/// Read an LVM file's header and its first segment's header and channel names.
pub(crate) fn sniff(text: &[u8], bom: bool, max_columns: usize) -> Result<LvmFile, SniffError> {
    let cap = max_columns.saturating_add(1);
    let window = text.get(..super::dialect::SNIFF_BYTES).unwrap_or(text);
    let complete = window.len() == text.len();
    let ls = lines(window, complete, MAX_HEADER_LINES);

    // The file header: `Key<sep>Value` lines up to the first end marker. The separator is
    // itself one of them, so each line is split at its first tab or comma.
    let mut preamble: Vec<(usize, String, String)> = Vec::new();
    let mut i = 0;
    let mut delimiter = b'\t';
    let mut decimal_comma = false;
    let mut x_columns = String::from("One");
    while let Some(l) = ls.get(i) {
        if is_end(text, l) {
            break;
        }
        let raw = text.get(l.start..l.end).unwrap_or(&[]);
        let cut = raw.iter().position(|&b| b == b'\t' || b == b',');
        let (key, value) = match cut {
            Some(c) => (
                decode(raw.get(..c).unwrap_or(&[])),
                decode(raw.get(c + 1..).unwrap_or(&[])),
            ),
            None => (decode(raw), String::new()),
        };
        let key = key.trim().to_owned();
        // Trailing separators go, but a value that is one (`Decimal_Separator ,`) stays.
        let mut value = value.trim_matches(|c: char| c == '\t' || c.is_whitespace());
        while value.len() > 1 && value.ends_with(',') {
            value = value[..value.len() - 1].trim_end();
        }
        match key.as_str() {
            "Separator" => {
                delimiter = match value {
                    "Tab" | "" => b'\t',
                    "Comma" | "," => b',',
                    other => {
                        return Err(bad(
                            format!("Separator {other:?}: expected Tab or Comma"),
                            Some(i + 1),
                        ));
                    }
                }
            }
            "Decimal_Separator" => decimal_comma = value == ",",
            "X_Columns" => x_columns = value.to_owned(),
            _ => {}
        }
        if !key.is_empty() && i > 0 {
            preamble.push((i + 1, key, value.to_owned()));
        }
        i += 1;
    }
    if ls.get(i).is_none() {
        return Err(bad(
            "no ***End_of_Header*** line after the file header",
            None,
        ));
    }
    let file_header_end = i;
    let file_header_next = ls.get(i).map_or(text.len(), |l| l.next);
    i += 1;

    // The segment header: per-channel rows (`Y_Unit_Label  psi  psi  deg`) up to the next end.
    let mut channels = None;
    let mut unit_labels: Vec<String> = Vec::new();
    let mut units_line = None;
    let mut x_dimension: Vec<String> = Vec::new();
    let mut delta_x: Vec<String> = Vec::new();
    let mut delta_line = None;
    let mut samples: Vec<String> = Vec::new();
    while let Some(l) = ls.get(i) {
        if is_end(text, l) {
            break;
        }
        let f = fields(text, l, delimiter, cap);
        if let Some((key, values)) = f.split_first() {
            // Per channel; with `X_Columns Multi` every other field is empty (under the X columns).
            let values: Vec<String> = values.iter().filter(|v| !v.is_empty()).cloned().collect();
            match key.as_str() {
                "Channels" => channels = values.first().and_then(|v| v.parse::<usize>().ok()),
                "Y_Unit_Label" => {
                    unit_labels = values.to_vec();
                    units_line = Some(i + 1);
                }
                "X_Dimension" => x_dimension = values.to_vec(),
                "Samples" => samples = values.to_vec(),
                "Delta_X" => {
                    delta_x = values.to_vec();
                    delta_line = Some(i + 1);
                }
                _ => {}
            }
            if !key.is_empty() && key != "Delta_X" {
                preamble.push((i + 1, key.clone(), values.join(" ")));
            }
        }
        i += 1;
    }
    if ls.get(i).is_none() {
        return Err(bad(
            "the first segment's header has no ***End_of_Header*** line",
            Some(file_header_end + 2),
        ));
    }
    i += 1;
    // Blank lines, then the channel names (absent when the file says `Multi_Headings No`… and
    // the data follow at once: then the columns are named from the channel count).
    while ls
        .get(i)
        .is_some_and(|l| trim(text.get(l.start..l.end).unwrap_or(&[])).is_empty())
    {
        i += 1;
    }
    let Some(names_line) = ls.get(i).copied() else {
        return Err(bad("no data after the segment header", None));
    };
    let mut headers = fields(text, &names_line, delimiter, cap);
    let has_names = headers.first().is_some_and(|h| h == "X_Value")
        || headers.last().is_some_and(|h| h == "Comment");
    if !has_names {
        return Err(bad(
            format!(
                "expected the channel-names line (X_Value …) after the segment header, found {:?}",
                headers.join(" ")
            ),
            Some(i + 1),
        ));
    }
    // The last name, `Comment`, is a column only when the rows fill it (with text); usually
    // they end a field short of it.
    let data_fields = ls
        .get(i + 1)
        .map(|l| split_fields(text.get(l.start..l.end).unwrap_or(&[]), delimiter, cap).1);
    if headers.last().is_some_and(|h| h == "Comment")
        && data_fields.is_some_and(|n| n < headers.len())
    {
        headers.pop();
    }
    let comment = headers.last().is_some_and(|h| h == "Comment");
    if headers.len() > max_columns {
        return Err((
            LogErrorKind::TooManyColumns {
                found: headers.len(),
                max_columns,
                headerless: false,
            },
            Some(i + 1),
        ));
    }
    let data_start = names_line.next;

    // Units per column: the channel's `Y_Unit_Label`, seconds for a time X column.
    let multi = x_columns.eq_ignore_ascii_case("Multi");
    // `X_Columns No` leaves the X column empty: the time base is then `X0` and `Delta_X`.
    let x_written = !x_columns.eq_ignore_ascii_case("No");
    let mut units_row = Vec::with_capacity(headers.len());
    let mut channel = 0;
    let mut x_seen = 0;
    let named = headers.len() - usize::from(comment);
    for h in headers.iter_mut().take(named) {
        if h == "X_Value" {
            let dim = x_dimension.get(channel).map_or("Time", String::as_str);
            let time = dim == "Time" && x_written;
            units_row.push(if time { "s".to_owned() } else { String::new() });
            x_seen += 1;
            // Multi: one X column per channel; names kept apart so a mapping by name is clear.
            if multi && x_seen > 1 {
                *h = format!("X_Value {x_seen}");
            }
        } else {
            units_row.push(unit_labels.get(channel).cloned().unwrap_or_default());
            channel += 1;
        }
    }
    if comment {
        units_row.push(String::new());
    }
    if let Some(n) = channels
        && n != channel
    {
        return Err(bad(
            format!("the segment header says {n} channels, the names line names {channel}"),
            Some(i + 1),
        ));
    }

    // The sample interval: the channels' `Delta_X`, which must agree.
    let interval = delta_x.first().cloned().ok_or_else(|| {
        bad(
            "the segment header has no Delta_X (the sample interval)",
            Some(file_header_end + 2),
        )
    })?;
    // Channels without samples (`Samples 0`, blank in every row) may state any interval.
    let sampled_channels = |k: usize| samples.get(k).is_none_or(|n| n != "0");
    if delta_x
        .iter()
        .enumerate()
        .any(|(k, d)| k < channel && sampled_channels(k) && d != &interval)
    {
        return Err(bad(
            format!(
                "the channels have different Delta_X ({}); only equally sampled channels can be read together",
                delta_x.join(", ")
            ),
            delta_line,
        ));
    }
    if x_dimension.first().is_some_and(|d| d != "Time") {
        return Err(bad(
            format!(
                "X_Dimension is {:?}, not Time: not a time record",
                x_dimension.first().map_or("", String::as_str)
            ),
            None,
        ));
    }
    // One number, written with the file's decimal mark (older writers use a comma in the header
    // even when the data have points).
    let interval = interval.replace(',', ".");
    preamble.push((
        delta_line.unwrap_or(0),
        "Delta_X".into(),
        format!("{interval} s"),
    ));

    // Each segment begins at its header (the line that begins with `Channels`, or failing
    // that the end marker's own line); the first segment's data end where the second begins.
    let rest = text.get(data_start..).unwrap_or(&[]);
    let mut starts = vec![file_header_next];
    let mut at = 0;
    while let Some(p) = find(rest.get(at..).unwrap_or(&[]), END_OF_HEADER) {
        let abs = at + p;
        let head = rest.get(at..abs).unwrap_or(&[]);
        let begin = find_last(head, b"\nChannels").map_or_else(
            || head.iter().rposition(|&b| b == b'\n').map_or(0, |q| q + 1),
            |q| q + 1,
        );
        starts.push(data_start + at + begin);
        at = abs + END_OF_HEADER.len();
    }
    let data_end = starts.get(1).copied().unwrap_or(text.len());
    let segments: Vec<(usize, usize)> = starts
        .iter()
        .enumerate()
        .map(|(k, &s)| (s, starts.get(k + 1).copied().unwrap_or(text.len())))
        .collect();

    let first_row = ls.get(i + 1).map(|l| {
        let line = text.get(l.start..l.end).unwrap_or(&[]);
        (i + 2, split_fields(line, delimiter, cap).0)
    });
    let sampled: Vec<&Line> = ls.iter().skip(i + 1).take(200).collect();
    let row_bytes = if sampled.is_empty() {
        16.0
    } else {
        sampled.iter().map(|l| l.next - l.start).sum::<usize>() as f64 / sampled.len() as f64
    };
    Ok(LvmFile {
        sniffed: Sniffed {
            dialect: Dialect {
                delimiter,
                decimal_comma,
                preamble_lines: i,
                header_line: i + 1,
                units_line,
                bom,
                headerless: false,
                format: LogFormat::LabviewLvm,
            },
            headers,
            units_row: Some(units_row),
            data_start,
            first_row,
            mark: if decimal_comma {
                DecimalMark::Comma
            } else {
                DecimalMark::Point
            },
            preamble,
            row_bytes,
            header_why: "the channel-names line after the segment header (***End_of_Header***)"
                .into(),
        },
        data_end,
        header_end: file_header_next,
        segments,
    })
}

impl LvmFile {
    /// The segments as blocks, for the message that lists them: their lines and rows (the
    /// non-blank lines after each segment's names line).
    pub(crate) fn blocks(&self, text: &[u8]) -> Vec<LogBlock> {
        self.segments
            .iter()
            .enumerate()
            .map(|(k, &(start, end))| {
                let part = text.get(start..end).unwrap_or(&[]);
                let body_at = find(part, END_OF_HEADER).map_or(part.len(), |p| {
                    // After the segment's last end marker.
                    let mut q = p;
                    while let Some(n) = find(part.get(q + 1..).unwrap_or(&[]), END_OF_HEADER) {
                        q = q + 1 + n;
                    }
                    q
                });
                let body = part.get(body_at..).unwrap_or(&[]);
                let nonblank: Vec<&[u8]> = body
                    .split(|&b| b == b'\n')
                    .skip(1)
                    .filter(|l| !trim(l).is_empty())
                    .collect();
                LogBlock {
                    index: k + 1,
                    first_line: line_at(text, start),
                    last_line: line_at(text, end.saturating_sub(1)),
                    rows: nonblank.len().saturating_sub(1),
                    time_s: None,
                    stamps: None,
                    start: if k == 0 {
                        BlockStart::File
                    } else {
                        BlockStart::Segment
                    },
                }
            })
            .collect()
    }
}

fn find(hay: &[u8], needle: &[u8]) -> Option<usize> {
    hay.windows(needle.len()).position(|w| w == needle)
}

fn find_last(hay: &[u8], needle: &[u8]) -> Option<usize> {
    hay.windows(needle.len()).rposition(|w| w == needle)
}

#[cfg(test)]
mod tests {
    use super::super::{
        Channel, ColumnMapping, ColumnRef, LogErrorKind, LogFormat, ReadOptions, TimeColumn, Unit,
        read_log,
    };

    /// Real LabVIEW exports from other people's setups (log/tests/fixtures/real/SOURCES.md).
    const SHORT: &[u8] = include_bytes!("../tests/fixtures/real/lvm_read_short.lvm");
    const MULTI: &[u8] = include_bytes!("../tests/fixtures/real/lvm_read_no_decimal_separator.lvm");
    const COMMENTS: &[u8] = include_bytes!("../tests/fixtures/real/lvm_read_with_comments.lvm");
    const EMPTY_FIELDS: &[u8] =
        include_bytes!("../tests/fixtures/real/lvm_read_with_empty_fields.lvm");
    const MESSUNG: &[u8] = include_bytes!("../tests/fixtures/real/LVMReader_Messung_1.lvm");

    fn map(column: &str, channel: Channel, unit: Option<Unit>) -> ColumnMapping {
        ColumnMapping {
            column: ColumnRef::Name(column.into()),
            channel,
            unit,
            scale: None,
        }
    }

    fn options(mapping: Vec<ColumnMapping>) -> ReadOptions {
        ReadOptions {
            required: mapping.iter().map(|m| m.channel).collect(),
            mapping,
            min_samples: 1,
            ..ReadOptions::default()
        }
    }

    #[test]
    fn x_columns_no_with_decimal_commas_takes_delta_x_as_the_interval() {
        // Delta_X 3,906250E-5 s: 25.6 kHz; the X column is empty; units Newtons and m/s^2.
        let o = options(vec![
            map("Excitation (Trigger)", Channel::Ps, Some(Unit::Bar)),
            map("Response (Trigger)", Channel::Pcp, Some(Unit::Bar)),
        ]);
        let log = read_log("short.lvm", SHORT, &o).unwrap();
        assert_eq!(log.dialect.format, LogFormat::LabviewLvm);
        assert!(log.dialect.decimal_comma);
        assert!(
            (log.sample_rate_hz - 25_600.0).abs() < 1e-6,
            "{}",
            log.sample_rate_hz
        );
        let ps = log.channel(Channel::Ps).unwrap();
        assert_eq!(ps.values.len(), 10);
        assert!((ps.values[0] - 0.914018e5).abs() < 1e-3, "{}", ps.values[0]);
        assert_eq!(ps.header, "Excitation (Trigger)");
        let pcp = log.channel(Channel::Pcp).unwrap();
        assert!((pcp.values[9] - 1.212775e5).abs() < 1e-3);
    }

    #[test]
    fn an_unknown_unit_label_is_an_error_only_when_that_column_is_read_without_one() {
        // "Newtons" is no unit of a pump pressure: said with the column and the file's word.
        let o = options(vec![map("Excitation (Trigger)", Channel::Ps, None)]);
        let e = read_log("short.lvm", SHORT, &o).unwrap_err();
        let text = e.to_string();
        assert!(text.contains("Newtons"), "{text}");
        assert!(text.contains("Excitation (Trigger)"), "{text}");
    }

    #[test]
    fn x_columns_multi_reads_each_channel_beside_its_own_x_column() {
        let o = options(vec![
            map("ax", Channel::Ps, Some(Unit::Bar)),
            map("az", Channel::Phi, Some(Unit::Deg)),
        ]);
        let log = read_log("multi.lvm", MULTI, &o).unwrap();
        assert!(!log.dialect.decimal_comma, "the data use points");
        assert!(
            (log.sample_rate_hz - 4000.0).abs() < 1e-6,
            "{}",
            log.sample_rate_hz
        );
        let ps = log.channel(Channel::Ps).unwrap();
        assert_eq!(ps.column, 1);
        assert_eq!(ps.values.len(), 4);
        assert!((ps.values[1] - (-0.025979e5)).abs() < 1e-3);
        let phi = log.channel(Channel::Phi).unwrap();
        assert_eq!(phi.column, 5);
        assert!((phi.values[3] - (-0.009433f64).to_radians()).abs() < 1e-12);
    }

    #[test]
    fn units_come_from_y_unit_label_and_a_comment_column_is_not_data() {
        // `Pressão ABS. (MPa)` in Latin-1, Y_Unit_Label MPa; an irregular X column in seconds,
        // and a text comment in every row.
        let mut o = options(vec![map("Volume (ml)", Channel::Ps, Some(Unit::Bar))]);
        // Its X column jumps 4.1 s where the rows before came every 0.9 s: refused, where.
        let e = read_log("comments.lvm", COMMENTS, &o).unwrap_err();
        assert!(matches!(e.kind, LogErrorKind::TimeGap { .. }), "{e}");
        assert_eq!(
            (e.line, e.column_name.as_deref()),
            (Some(31), Some("X_Value"))
        );
        // Read by its Delta_X instead (1 s), as the caller may choose.
        o.time_column = TimeColumn::Ignore;
        let log = read_log("comments.lvm", COMMENTS, &o).unwrap();
        assert!((log.sample_rate_hz - 1.0).abs() < 1e-12);
        let ps = log.channel(Channel::Ps).unwrap();
        assert!((ps.values[0] - 0.0).abs() < 1e-9);
        assert!(log.metadata_value("Operator").is_some());
        let headers: Vec<&str> = log.channels.iter().map(|c| c.header.as_str()).collect();
        assert!(!headers.contains(&"Comment"), "{headers:?}");
    }

    #[test]
    fn empty_channels_and_a_notes_line_do_not_stop_the_read() {
        let o = options(vec![
            map("Dev0/Ai0", Channel::Ps, Some(Unit::Bar)),
            map("Dev0/Ai2", Channel::Pcp, Some(Unit::Bar)),
        ]);
        let log = read_log("empty.lvm", EMPTY_FIELDS, &o).unwrap();
        assert!(
            (log.sample_rate_hz - 1000.0).abs() < 1e-6,
            "{}",
            log.sample_rate_hz
        );
        assert_eq!(log.channel(Channel::Pcp).unwrap().values.len(), 7);
    }

    #[test]
    fn crlf_and_no_unit_labels_read_with_the_mapping_units() {
        let o = options(vec![
            map("Untitled", Channel::Ps, Some(Unit::Bar)),
            map("Untitled 1", Channel::Pcp, Some(Unit::Bar)),
            map("Untitled 2", Channel::Phi, Some(Unit::Deg)),
        ]);
        let log = read_log("Messung_1.lvm", MESSUNG, &o).unwrap();
        assert!((log.sample_rate_hz - 1.0).abs() < 1e-12);
        let ps = log.channel(Channel::Ps).unwrap();
        assert_eq!(ps.values.len(), 34);
        assert!((ps.values[0] - 50e5).abs() < 1e-6);
    }

    #[test]
    fn a_broken_header_says_what_is_missing() {
        let cut = &MESSUNG[..400];
        let e = read_log("cut.lvm", cut, &options(vec![])).unwrap_err();
        assert!(matches!(e.kind, LogErrorKind::BadLvm { .. }), "{e}");
    }
}
