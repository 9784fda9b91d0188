//! Real exports that no one here wrote (`tests/fixtures/real/`, sources and licences in its
//! `SOURCES.md`), read by name with a mapping a user would write: an HBM catman ASCII export as
//! catman writes it, and a testing machine's file of two specimens with event marks. And a
//! property: any real export of the corpus, re-written with blocks, blank lines, repeated time
//! stamps and CRLF, reads to the same samples.

use proptest::prelude::*;
use pumpwatch_log::{Channel, Log, LogErrorKind, LogFormat, ReadOptions, Unit, read_log};

const CATMAN: &[u8] =
    include_bytes!("fixtures/real/cycle01_2019_12_18_16_15_36_Job1_001_002_001_001_001.txt");
/// The same bench's export of the cycle before (MAXLINES 2776, one row missing at 444 s).
const CATMAN_CYCLE0: &[u8] =
    include_bytes!("fixtures/real/cycle00_2019_12_18_16_15_36_Job1_001_002_001_001.txt");
const PUNCH: &[u8] = include_bytes!("fixtures/real/Double_Punch.txt");
const LVM_SHORT: &[u8] = include_bytes!("fixtures/real/lvm_read_short.lvm");
const LVM_MESSUNG: &[u8] = include_bytes!("fixtures/real/LVMReader_Messung_1.lvm");

/// Options from JSON, as a user writes them in a `--mapping` file or a bench profile.
fn options(json: &str) -> ReadOptions {
    serde_json::from_str(json).unwrap_or_else(|e| panic!("{e}: {json}"))
}

/// The catman file's pressure channel, by its name in the file.
const CATMAN_OPTIONS: &str = r#"{
    "required": ["ps"],
    "mapping": [{ "column": "Pressure CH=2", "channel": "ps" }]
}"#;

/// The testing machine's force, read as the stress on the cube's 150 × 150 mm face
/// (22.5 kN on 0.0225 m² is 1000 kPa).
const PUNCH_OPTIONS: &str = r#"{
    "required": ["load_pressure"],
    "mapping": [{ "column": "Kraft", "channel": "load_pressure", "unit": "kPa",
                  "scale": { "raw_lo": 0, "raw_hi": 22.5, "value_lo": 0, "value_hi": 1000 } }]
}"#;

fn close(got: f64, want: f64, tol: f64, what: &str) {
    assert!(
        (got - want).abs() <= tol,
        "{what}: {got}, expected {want} ± {tol}"
    );
}

#[test]
fn the_catman_export_reads_by_name() {
    let log = read_log("cycle01.txt", CATMAN, &options(CATMAN_OPTIONS)).unwrap();
    assert_eq!(log.dialect.format, LogFormat::CatmanAscii);
    assert_eq!(
        (log.dialect.header_line, log.dialect.units_line),
        (9, Some(10))
    );
    assert_eq!(log.dialect.delimiter, b'\t');
    assert!(!log.dialect.decimal_comma);
    // 1808 rows (MAXLINES: 1808), 0 to 903.5 s: dt = 500 ms is 2 Hz.
    assert_eq!(log.len(), 1808);
    close(log.sample_rate_hz, 2.0, 1e-12, "rate");
    assert_eq!(log.start_time_s, 0.0);
    let ps = log.channel(Channel::Ps).unwrap();
    assert_eq!(ps.header, "Pressure CH=2");
    assert_eq!(ps.column, 1);
    assert_eq!(ps.unit, Unit::Bar);
    close(ps.values[0], 2.980e5, 1e-6, "first Ps");
    close(ps.values[1807], 0.1600e5, 1e-6, "last Ps");
    assert_eq!(log.start_stamp.as_deref(), Some("19.12.18 18:14:09"));
    assert_eq!(log.metadata_value("format"), Some("HBM_CATMAN_DATAFILE_40"));
    assert_eq!(log.metadata_value("date"), Some("18.12.2019"));
    assert_eq!(log.metadata_value("time"), Some("18:33"));
    assert_eq!(log.metadata_value("18"), None, "the time is no key");
    assert_eq!(log.metadata_value("CHANNELS"), Some("14"));
    assert_eq!(log.metadata_value("MAXLINES"), Some("1808"));
    assert_eq!(log.metadata_value("dt"), Some("5e-1 s"));
    assert_eq!(
        log.metadata_value("Filter"),
        Some("Not available ID=0; Bessel lowpass ID=142")
    );
    let why = log.header_reason().unwrap();
    assert!(
        why.starts_with("line 9: the names line after the catman file header (HBM_CATMAN_DATAFILE_40, CHANNELS: 14)"),
        "{why}"
    );
    assert!(log.warnings.is_empty(), "{:?}", log.warnings);

    // Without its time column the interval is dt's.
    let mut o = options(CATMAN_OPTIONS);
    o.time_column = pumpwatch_log::TimeColumn::Ignore;
    let by_dt = read_log("cycle01.txt", CATMAN, &o).unwrap();
    close(by_dt.sample_rate_hz, 2.0, 1e-12, "rate from dt");
    assert_eq!(by_dt.get(Channel::Ps), log.get(Channel::Ps));
}

/// The bench's other export reads with the same mapping: what a bench profile is for. Its row
/// of 444.0 s is missing (443.5 s is followed by 444.5 s, line 927): the reader says so and
/// fills the 2 Hz grid, so the 2775 rows give the 2776 samples MAXLINES states.
#[test]
fn the_same_benchs_other_catman_export_reads_with_the_same_mapping() {
    let log = read_log("cycle00.txt", CATMAN_CYCLE0, &options(CATMAN_OPTIONS)).unwrap();
    assert_eq!(log.dialect.format, LogFormat::CatmanAscii);
    assert_eq!(log.metadata_value("MAXLINES"), Some("2776"));
    assert_eq!(log.metadata_value("time"), Some("18:10"));
    assert_eq!(log.len(), 2776);
    close(log.sample_rate_hz, 2.0, 1e-12, "rate");
    let ps = log.channel(Channel::Ps).unwrap();
    assert_eq!((ps.header.as_str(), ps.unit), ("Pressure CH=2", Unit::Bar));
    close(ps.values[0], 2.980e5, 1e-6, "first Ps");
    close(ps.values[2775], -1.060e5, 1e-6, "last Ps");
    assert_eq!(log.start_stamp.as_deref(), Some("19.12.18 17:46:04"));
    assert!(
        log.warnings.iter().any(|w| w
            .contains("resampled linearly onto a uniform 2 Hz grid (2775 rows → 2776 samples)")),
        "{:?}",
        log.warnings
    );
}

#[test]
fn a_mapping_by_a_name_not_in_the_catman_file_lists_the_names() {
    let o =
        options(r#"{"required": ["ps"], "mapping": [{"column": "Pressure", "channel": "ps"}]}"#);
    let e = read_log("cycle01.txt", CATMAN, &o).unwrap_err();
    let m = e.to_string();
    assert!(
        m.contains("no column named \"Pressure\"; expected one of \"Time  1 - default sample rate CH=1\", \"Pressure CH=2\""),
        "{m}"
    );
}

#[test]
fn every_block_of_the_testing_machine_export_is_listed() {
    let e = read_log("Double_Punch.txt", PUNCH, &options(PUNCH_OPTIONS)).unwrap_err();
    let LogErrorKind::SeveralBlocks { blocks } = &e.kind else {
        panic!("{e}");
    };
    let listed: Vec<(usize, usize, usize)> = blocks
        .iter()
        .map(|b| (b.first_line, b.last_line, b.rows))
        .collect();
    // 170 and 220 rows, less the event mark in each that repeats its row's time.
    assert_eq!(listed, [(8, 177, 169), (182, 401, 219)]);
    assert_eq!(blocks[0].time_s, Some((0.0, 294.91)));
    assert_eq!(blocks[1].time_s, Some((0.0, 393.51)));
    let m = e.to_string();
    assert!(m.contains("block 2: lines 182–401, 219 rows, 0–393.51 s (after \"2 150.000 150.000 7728 2915 141.7 8.0 1.31\" at line 179, then the header repeated at line 180)"), "{m}");
}

#[test]
fn each_block_of_the_testing_machine_export_can_be_chosen() {
    // (block, samples, rate Hz, first and last force kN, the event mark's line): the rows
    // resampled onto the median step (1.9 s, 2 s) from the first row, the last sample
    // interpolated between the rows around it (computed apart from the reader, in Python).
    let expected = [
        (1, 156, 1.0 / 1.9, 4.99, 21.511_000_000_034_386, 174),
        (2, 197, 0.5, 5.00, 134.652_888_888_888_95, 397),
    ];
    for (block, samples, rate, first_kn, last_kn, mark_line) in expected {
        let mut o = options(PUNCH_OPTIONS);
        o.block = Some(block);
        let log = read_log("Double_Punch.txt", PUNCH, &o).unwrap();
        assert_eq!(log.block, Some(block));
        assert_eq!(log.blocks.len(), 2);
        assert_eq!(log.dialect.header_line, 6);
        assert_eq!(log.len(), samples, "block {block}");
        close(log.sample_rate_hz, rate, 1e-9, "rate");
        let stress = log.channel(Channel::LoadPressure).unwrap();
        assert_eq!(stress.header, "Kraft");
        assert_eq!(stress.unit, Unit::KPa);
        let pa_per_kn = 1000e3 / 22.5;
        close(stress.values[0], first_kn * pa_per_kn, 1e-6, "first");
        // 0.01 Pa of 6 MPa: the grid's times differ from Python's in the last bits.
        close(
            stress.values[samples - 1],
            last_kn * pa_per_kn,
            1e-2,
            "last",
        );
        let mark = format!("line {mark_line}: the row repeats the previous row's time");
        assert!(
            log.warnings.iter().any(|w| w.starts_with(&mark)),
            "{mark}: {:?}",
            log.warnings
        );
        // The steps are irregular (0.1 to 3.1 s): resampled, and said so.
        assert!(
            log.warnings
                .iter()
                .any(|w| w.contains("resampled linearly")),
            "{:?}",
            log.warnings
        );
    }
}

#[test]
fn blocks_are_found_without_the_blank_line_between_them() {
    let text = String::from_utf8(PUNCH.to_vec()).unwrap();
    let joined = text.replacen("\n\n2;150.000", "\n2;150.000", 1);
    assert_ne!(joined, text);
    let mut o = options(PUNCH_OPTIONS);
    for block in [1, 2] {
        o.block = Some(block);
        let a = read_log("a.txt", PUNCH, &o).unwrap();
        let b = read_log("b.txt", joined.as_bytes(), &o).unwrap();
        assert_eq!(a.channels, b.channels, "block {block}");
        assert_eq!(b.blocks.len(), 2);
        assert_eq!(b.blocks[1].first_line, 181);
    }
}

// ---------------------------------------------------------------------------------------------
// The property: re-written, the same samples.

/// A real export, the options it is read with, and where its data rows are.
struct Export {
    name: &'static str,
    bytes: &'static [u8],
    options: ReadOptions,
    /// Whether the rows carry a time (a repeated row then repeats a time stamp).
    timed: bool,
    /// Whether blank lines between its rows are only blank lines (in LabVIEW files a blank
    /// line begins a segment).
    blank_ok: bool,
}

fn corpus() -> Vec<Export> {
    let lvm = |pairs: &[(&str, &str, &str)]| {
        let mapping: Vec<String> = pairs
            .iter()
            .map(|(c, ch, u)| format!(r#"{{"column": "{c}", "channel": "{ch}", "unit": "{u}"}}"#))
            .collect();
        let required: Vec<String> = pairs.iter().map(|(_, ch, _)| format!("\"{ch}\"")).collect();
        options(&format!(
            r#"{{"min_samples": 4, "required": [{}], "mapping": [{}]}}"#,
            required.join(","),
            mapping.join(",")
        ))
    };
    let mut punch = options(PUNCH_OPTIONS);
    punch.block = Some(2);
    vec![
        Export {
            name: "cycle01.txt",
            bytes: CATMAN,
            options: options(CATMAN_OPTIONS),
            timed: true,
            blank_ok: true,
        },
        Export {
            name: "Double_Punch.txt",
            bytes: PUNCH,
            options: punch,
            timed: true,
            blank_ok: true,
        },
        Export {
            name: "short.lvm",
            bytes: LVM_SHORT,
            options: lvm(&[
                ("Excitation (Trigger)", "ps", "bar"),
                ("Response (Trigger)", "pcp", "bar"),
            ]),
            timed: false,
            blank_ok: false,
        },
        Export {
            name: "Messung_1.lvm",
            bytes: LVM_MESSUNG,
            options: lvm(&[
                ("Untitled", "ps", "bar"),
                ("Untitled 1", "pcp", "bar"),
                ("Untitled 2", "phi", "deg"),
            ]),
            timed: false,
            blank_ok: false,
        },
    ]
}

/// How an export is re-written.
#[derive(Debug, Clone)]
struct Rewrite {
    crlf: bool,
    /// Data rows (as fractions of the block read) after which a blank line goes.
    blanks: Vec<f64>,
    /// Data rows written twice (the copy repeats its time stamp).
    repeats: Vec<f64>,
    /// Another block after the last: the header again and the first rows.
    extra_block: bool,
}

fn rewrite() -> impl Strategy<Value = Rewrite> {
    (
        any::<bool>(),
        prop::collection::vec(0.0..1.0f64, 0..4),
        prop::collection::vec(0.02..0.98f64, 0..3),
        any::<bool>(),
    )
        .prop_map(|(crlf, blanks, repeats, extra_block)| Rewrite {
            crlf,
            blanks,
            repeats,
            extra_block,
        })
}

/// The export's lines (without their ends), and the indices of the data rows of the block read.
fn lines_and_rows(export: &Export, log: &Log) -> (Vec<String>, Vec<usize>) {
    let text = String::from_utf8_lossy(export.bytes).replace("\r\n", "\n");
    let lines: Vec<String> = text.split('\n').map(str::to_owned).collect();
    let (first, last) = match log.blocks.get(log.block.unwrap_or(1) - 1) {
        Some(b) => (b.first_line, b.last_line),
        None => {
            let first = log.dialect.units_line.unwrap_or(log.dialect.header_line) + 1;
            let last = lines
                .iter()
                .rposition(|l| !l.trim().is_empty())
                .map_or(first, |i| i + 1);
            (first, last)
        }
    };
    let rows = (first - 1..last)
        .filter(|&i| {
            lines[i]
                .split(['\t', ';', ','])
                .any(|f| f.trim().parse::<f64>().is_ok())
        })
        .collect();
    (lines, rows)
}

fn apply(export: &Export, log: &Log, w: &Rewrite) -> (Vec<u8>, ReadOptions) {
    let (lines, rows) = lines_and_rows(export, log);
    let pick = |f: f64| rows[((f * rows.len() as f64) as usize).min(rows.len() - 1)];
    let blanks: Vec<usize> = if export.blank_ok {
        w.blanks.iter().map(|&f| pick(f)).collect()
    } else {
        Vec::new()
    };
    // Repeated rows: only where rows carry time, and not the block's first or last.
    let repeats: Vec<usize> = if export.timed {
        w.repeats.iter().map(|&f| pick(f)).collect()
    } else {
        Vec::new()
    };
    let mut out: Vec<String> = Vec::with_capacity(lines.len() + 8);
    for (i, line) in lines.iter().enumerate() {
        out.push(line.clone());
        if repeats.contains(&i) {
            out.push(line.clone());
        }
        if blanks.contains(&i) {
            out.push(String::new());
        }
    }
    let mut options = export.options.clone();
    if w.extra_block && export.blank_ok {
        // The header (and units row) again after the data, and rows of another session.
        while out.last().is_some_and(String::is_empty) {
            out.pop();
        }
        let header = log.dialect.header_line - 1;
        let after = log.dialect.units_line.map_or(header, |u| u - 1);
        let block: Vec<String> = lines[header..=after]
            .iter()
            .chain(rows.iter().take(20).map(|&i| &lines[i]))
            .cloned()
            .collect();
        out.push(String::new());
        out.extend(block);
        out.push(String::new());
        if options.block.is_none() {
            options.block = Some(1);
        }
    }
    let end = if w.crlf { "\r\n" } else { "\n" };
    (out.join(end).into_bytes(), options)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    #[test]
    fn a_real_export_rewritten_reads_to_the_same_samples(which in 0..4usize, w in rewrite()) {
        let corpus = corpus();
        let export = &corpus[which];
        let log = read_log(export.name, export.bytes, &export.options).unwrap();
        let (bytes, options) = apply(export, &log, &w);
        let again = read_log(export.name, &bytes, &options)
            .unwrap_or_else(|e| panic!("{}: {e}\n{w:?}", export.name));
        prop_assert_eq!(again.len(), log.len());
        prop_assert_eq!(again.sample_rate_hz, log.sample_rate_hz);
        for (a, b) in again.channels.iter().zip(&log.channels) {
            prop_assert_eq!(a.channel, b.channel);
            prop_assert_eq!(&a.values, &b.values, "{}: {:?}", export.name, w);
        }
        prop_assert_eq!(again.channels.len(), log.channels.len());
    }
}

const ZILLEN_PK: &[u8] = include_bytes!("fixtures/real/zillen_PK_5bar.csv");
const ZILLEN_PRUSA: &[u8] = include_bytes!("fixtures/real/zillen_Prusa.csv");

/// A headerless log as its README describes it: time in ms in column 0, the pressure in bar in
/// column `ps`.
fn by_index(ps: usize) -> ReadOptions {
    options(&format!(
        r#"{{ "min_samples": 4, "required": ["ps"],
              "mapping": [{{ "column": {ps}, "channel": "ps", "unit": "bar" }}],
              "time_column": {{ "column": {{ "column": 0, "unit": "milliseconds" }} }} }}"#
    ))
}

/// The lines of `bytes` from `first` to `last` (1-based, inclusive), with their CRLF.
fn lines(bytes: &[u8], first: usize, last: usize) -> Vec<u8> {
    bytes
        .split_inclusive(|&b| b == b'\n')
        .skip(first - 1)
        .take(last + 1 - first)
        .flatten()
        .copied()
        .collect()
}

/// A real pneumatic bench's DAQ export (tabs, CRLF, no header, ms with jitter) is refused where
/// it dropped samples, with the line, and read where it did not; the short way for plain rows
/// and the csv crate agree on every part of it.
#[test]
fn a_real_bench_log_with_dropped_samples_is_refused_at_the_gap_and_read_between() {
    use pumpwatch_log::read_log_csv_only;
    let o = by_index(5);
    let whole = read_log("PK_5bar.csv", ZILLEN_PK, &o).unwrap_err();
    assert_eq!((whole.line, whole.column), (Some(2), Some(1)), "{whole}");
    assert!(
        matches!(whole.kind, LogErrorKind::TimeGap { .. }),
        "{whole}"
    );
    assert!(whole.to_string().contains("0.269 s"), "{whole}");

    let from_second = lines(ZILLEN_PK, 2, 9677);
    let e = read_log("PK_5bar.csv", &from_second, &o).unwrap_err();
    // Line 885 of this part is line 886 of the file: 9236 → 9264 ms.
    assert_eq!(e.line, Some(885), "{e}");
    assert!(e.to_string().contains("0.028 s"), "{e}");

    let between = lines(ZILLEN_PK, 2, 885);
    let log = read_log("PK_5bar.csv", &between, &o).unwrap();
    assert!(log.len() >= 884, "{} samples", log.len());
    // ≈ 10 ms steps: about 100 Hz; the pressure near 5 bar (0.5 MPa), as the file's name says.
    close(log.sample_rate_hz, 100.0, 10.0, "rate");
    let ps = log.channel(Channel::Ps).unwrap();
    assert!(
        ps.values.iter().all(|p| (4.5e5..5.5e5).contains(p)),
        "{:?}",
        &ps.values[..5]
    );
    assert!(!log.warnings.is_empty(), "the jitter is said");
    for bytes in [ZILLEN_PK, &from_second[..], &between[..]] {
        assert_eq!(
            format!("{:?}", read_log("PK_5bar.csv", bytes, &o)),
            format!("{:?}", read_log_csv_only("PK_5bar.csv", bytes, &o))
        );
    }
}

/// Thousands grouped by `.` in the time column (`1.002.000` ms) is refused at its first row.
#[test]
fn a_real_log_with_grouped_thousands_is_refused_at_the_first_such_time() {
    let e = read_log("Prusa.csv", ZILLEN_PRUSA, &by_index(2)).unwrap_err();
    assert_eq!((e.line, e.column), (Some(11), Some(1)), "{e}");
    assert!(e.to_string().contains("1.002.000"), "{e}");
}
