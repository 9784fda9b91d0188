//! Files of several blocks of rows — sessions under a repeated header, summaries between or
//! after them, a logger's clock that starts again, the next day's session in `Date`/`Time`
//! columns, a block under a header of other columns: found, listed when no block is chosen, and
//! read one at a time with their own lines in messages.

use pumpwatch_log::{BlockStart, Channel, Log, LogErrorKind, ReadOptions, read_log};

const HEADER: &str = "t [s];Ps [bar];Pcp [bar];Swash [deg]\n";

/// `n` rows at 100 Hz from `t0`, Ps = `base` + k bar.
fn rows(t0: f64, n: usize, base: f64) -> String {
    (0..n)
        .map(|k| {
            format!(
                "{:.2};{:.1};{:.1};{:.2}\n",
                t0 + k as f64 * 0.01,
                base + k as f64,
                20.0,
                12.5
            )
            .replace('.', ",")
        })
        .collect()
}

fn block(k: usize) -> ReadOptions {
    ReadOptions {
        block: Some(k),
        ..ReadOptions::default()
    }
}

fn ps_bar(log: &Log) -> Vec<f64> {
    log.get(Channel::Ps)
        .unwrap()
        .iter()
        .map(|p| p / 1e5)
        .collect()
}

#[test]
fn sessions_under_repeated_headers_are_listed_then_read_one_at_a_time() {
    let text = format!(
        "Operator;bench 3\n\n{HEADER}{}\n{HEADER}{}",
        rows(0.0, 20, 100.0),
        rows(0.0, 30, 200.0)
    );
    let err = read_log("sessions.csv", text.as_bytes(), &ReadOptions::default()).unwrap_err();
    let LogErrorKind::SeveralBlocks { blocks } = &err.kind else {
        panic!("{err}");
    };
    assert_eq!(blocks.len(), 2);
    assert_eq!(
        (blocks[0].first_line, blocks[0].last_line, blocks[0].rows),
        (4, 23, 20)
    );
    assert_eq!(
        (blocks[1].first_line, blocks[1].last_line, blocks[1].rows),
        (26, 55, 30)
    );
    assert_eq!(blocks[0].start, BlockStart::File);
    assert!(
        matches!(
            blocks[1].start,
            BlockStart::Lines {
                line: 25,
                header: Some(25),
                same_columns: true,
                ..
            }
        ),
        "{:?}",
        blocks[1].start
    );
    let message = err.to_string();
    assert!(
        message.contains(
            "block 2: lines 26–55, 30 rows, 0–0.29 s (after the header repeated at line 25)"
        ),
        "{message}"
    );
    assert!(message.contains("\"block\" (1 to 2)"), "{message}");

    let one = read_log("sessions.csv", text.as_bytes(), &block(1)).unwrap();
    assert_eq!(one.len(), 20);
    assert_eq!(ps_bar(&one)[19].round(), 119.0);
    let two = read_log("sessions.csv", text.as_bytes(), &block(2)).unwrap();
    assert_eq!(two.len(), 30);
    assert_eq!(ps_bar(&two)[0].round(), 200.0);
    assert_eq!(two.block, Some(2));
    assert_eq!(two.blocks.len(), 2);
    assert_eq!(two.metadata_value("Operator"), Some("bench 3"));

    let err = read_log("sessions.csv", text.as_bytes(), &block(3)).unwrap_err();
    assert!(
        matches!(
            err.kind,
            LogErrorKind::NoSuchBlock {
                block: 3,
                blocks: 2
            }
        ),
        "{err}"
    );
    let err = read_log("sessions.csv", text.as_bytes(), &block(0)).unwrap_err();
    assert!(
        matches!(err.kind, LogErrorKind::NoSuchBlock { block: 0, .. }),
        "{err}"
    );
}

#[test]
fn a_bad_value_in_a_later_block_is_placed_on_its_own_line() {
    let second = rows(0.0, 30, 200.0).replacen("205,0", "2O5,0", 1);
    let text = format!("{HEADER}{}{HEADER}{second}", rows(0.0, 20, 100.0));
    // The first block reads: the second's rows are not parsed for it.
    assert_eq!(
        read_log("s.csv", text.as_bytes(), &block(1)).unwrap().len(),
        20
    );
    let err = read_log("s.csv", text.as_bytes(), &block(2)).unwrap_err();
    let line = text.lines().position(|l| l.contains("2O5")).unwrap() + 1;
    assert_eq!(err.line, Some(line), "{err}");
    assert!(matches!(err.kind, LogErrorKind::NotANumber { .. }), "{err}");
}

#[test]
fn a_summary_after_the_data_is_not_read_as_rows() {
    let text = format!(
        "{HEADER}{}\nSummary\nMax;119,0;20,0;12,5\nMin;100,0;20,0;12,5\n",
        rows(0.0, 20, 100.0)
    );
    let log = read_log("summary.csv", text.as_bytes(), &ReadOptions::default()).unwrap();
    assert_eq!(log.len(), 20);
    assert!(log.blocks.is_empty(), "one block: {:?}", log.blocks);
    assert!(
        log.warnings
            .iter()
            .any(|w| w.contains("lines 23–25 after the data (from \"Summary\") are not data rows")),
        "{:?}",
        log.warnings
    );
}

#[test]
fn a_summary_between_sessions_separates_blocks() {
    let text = format!(
        "{HEADER}{}Mean;109,5;20,0;12,5\nMax;119,0;20,0;12,5\n{}",
        rows(0.0, 20, 100.0),
        rows(10.0, 20, 300.0)
    );
    let err = read_log("cycles.csv", text.as_bytes(), &ReadOptions::default()).unwrap_err();
    let LogErrorKind::SeveralBlocks { blocks } = &err.kind else {
        panic!("{err}");
    };
    assert_eq!(blocks.len(), 2);
    assert!(
        matches!(&blocks[1].start, BlockStart::Lines { line: 22, text, header: None, .. } if text.starts_with("Mean")),
        "{:?}",
        blocks[1].start
    );
    let two = read_log("cycles.csv", text.as_bytes(), &block(2)).unwrap();
    assert_eq!(two.len(), 20);
    assert!((two.start_time_s - 10.0).abs() < 1e-9);
    assert_eq!(ps_bar(&two)[0].round(), 300.0);
}

#[test]
fn one_bad_row_with_a_word_first_is_a_bad_row_not_a_block() {
    let text = format!(
        "{HEADER}{}abc;1,0;2,0;3,0\n{}",
        rows(0.0, 20, 100.0),
        rows(0.2, 20, 100.0)
    );
    let err = read_log("bad.csv", text.as_bytes(), &ReadOptions::default()).unwrap_err();
    assert_eq!(err.line, Some(22), "{err}");
    assert!(
        matches!(&err.kind, LogErrorKind::NotANumber { found, .. } if found == "abc"),
        "{err}"
    );
}

#[test]
fn a_clock_that_starts_again_begins_a_block_and_one_row_back_is_an_error() {
    let text = format!("{HEADER}{}{}", rows(0.0, 20, 100.0), rows(0.0, 25, 200.0));
    let err = read_log("restart.csv", text.as_bytes(), &ReadOptions::default()).unwrap_err();
    let LogErrorKind::SeveralBlocks { blocks } = &err.kind else {
        panic!("{err}");
    };
    assert_eq!(blocks.len(), 2);
    assert_eq!(blocks[1].start, BlockStart::TimeRestart);
    assert_eq!((blocks[1].first_line, blocks[1].rows), (22, 25));
    assert_eq!(blocks[1].time_s, Some((0.0, 0.24)));
    assert_eq!(
        read_log("restart.csv", text.as_bytes(), &block(2))
            .unwrap()
            .len(),
        25
    );

    // A single row back at the start is time going back, not a new block.
    let text = format!("{HEADER}{}0,00;1,0;2,0;3,0\n", rows(0.0, 20, 100.0));
    let err = read_log("back.csv", text.as_bytes(), &ReadOptions::default()).unwrap_err();
    assert!(
        matches!(err.kind, LogErrorKind::TimeNotIncreasing { .. }),
        "{err}"
    );
    assert_eq!(err.line, Some(22));
}

/// `n` rows of `Date;Time;…` at 10 Hz from `date` `hh:mm:ss`.
fn dated(date: &str, h: u32, m: u32, s: u32, n: usize) -> String {
    (0..n)
        .map(|k| {
            let tenths = s * 10 + k as u32;
            let total = (h * 3600 + m * 60) * 10 + tenths;
            let (hh, mm, ss, t) = (
                total / 36000 % 24,
                total / 600 % 60,
                total / 10 % 60,
                total % 10,
            );
            format!("{date};{hh:02}:{mm:02}:{ss:02},{t};150,0;30,0;12,5\n")
        })
        .collect()
}

#[test]
fn a_date_column_joins_the_times_of_day_and_the_next_days_session_is_a_block() {
    let header = "Date;Time;Ps [bar];Pcp [bar];Swash [deg]\n";
    // One session over midnight: one block, time continuous through it.
    let text = format!(
        "{header}{}{}",
        dated("14.12.2026", 23, 59, 58, 20),
        dated("15.12.2026", 0, 0, 0, 20)
    );
    let log = read_log("night.csv", text.as_bytes(), &ReadOptions::default()).unwrap();
    assert_eq!(log.len(), 40);
    assert!(
        (log.sample_rate_hz - 10.0).abs() < 1e-6,
        "{}",
        log.sample_rate_hz
    );
    assert_eq!(log.start_stamp.as_deref(), Some("14.12.2026 23:59:58,0"));
    assert!(
        log.warnings.iter().any(|w| w.contains("one time base")),
        "{:?}",
        log.warnings
    );

    // The next morning's session: a second block.
    let text = format!(
        "{header}{}{}",
        dated("14.12.2026", 16, 0, 0, 20),
        dated("15.12.2026", 8, 30, 0, 30)
    );
    let err = read_log("days.csv", text.as_bytes(), &ReadOptions::default()).unwrap_err();
    let LogErrorKind::SeveralBlocks { blocks } = &err.kind else {
        panic!("{err}");
    };
    assert_eq!(blocks.len(), 2);
    assert_eq!(
        blocks[1].start,
        BlockStart::DateChange {
            from: "14.12.2026".into(),
            to: "15.12.2026".into()
        }
    );
    assert_eq!(
        blocks[1].stamps,
        Some((
            "15.12.2026 08:30:00,0".into(),
            "15.12.2026 08:30:02,9".into()
        ))
    );
    let two = read_log("days.csv", text.as_bytes(), &block(2)).unwrap();
    assert_eq!(two.len(), 30);
    assert_eq!(two.start_stamp.as_deref(), Some("15.12.2026 08:30:00,0"));
    assert!((two.sample_rate_hz - 10.0).abs() < 1e-6);
}

#[test]
fn a_block_under_a_header_of_other_columns_is_read_by_its_own_header() {
    let other = "t [s];Swash [deg];Pcp [bar];Ps [psi]\n";
    let second: String = (0..20)
        .map(|k| format!("{:.2};12,5;20,0;{}\n", k as f64 * 0.01, 1000 + k).replace('.', ","))
        .collect();
    let text = format!("{HEADER}{}\n{other}{second}", rows(0.0, 20, 100.0));
    let err = read_log("mixed.csv", text.as_bytes(), &ReadOptions::default()).unwrap_err();
    let LogErrorKind::SeveralBlocks { blocks } = &err.kind else {
        panic!("{err}");
    };
    assert!(
        matches!(
            blocks[1].start,
            BlockStart::Lines {
                header: Some(23),
                same_columns: false,
                ..
            }
        ),
        "{:?}",
        blocks[1].start
    );
    assert!(
        err.to_string()
            .contains("a header of other columns at line 23"),
        "{err}"
    );
    let two = read_log("mixed.csv", text.as_bytes(), &block(2)).unwrap();
    assert_eq!(two.len(), 20);
    assert_eq!(two.dialect.header_line, 23);
    let ps = two.channel(Channel::Ps).unwrap();
    assert_eq!(ps.header, "Ps [psi]");
    assert!((ps.values[0] - 1000.0 * pumpwatch_log::PSI_PA).abs() < 1e-6);
    assert_eq!(two.blocks.len(), 2);
    // Its errors name the file's lines.
    let broken = text.replacen("1005", "x", 1);
    let err = read_log("mixed.csv", broken.as_bytes(), &block(2)).unwrap_err();
    let line = text.lines().position(|l| l.ends_with(";1005")).unwrap() + 1;
    assert_eq!(err.line, Some(line), "{err}");
}
