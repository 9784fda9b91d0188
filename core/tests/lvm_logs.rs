//! LabVIEW measurement files (`.lvm`) of a virtual-rig step test, written the way LabVIEW's
//! "Write To Measurement File" does (the structure of the real exports in
//! `log/tests/fixtures/real/`): read without a mapping, they give the same channels as the rig's CSV,
//! and the same leakage estimate path works on them.

use pumpwatch_core::log::{BlockStart, Channel, LogErrorKind, LogFormat, ReadOptions, read_log};
use pumpwatch_core::rig::{self, RigConfig, RigLog};

#[derive(Clone, Copy)]
enum XColumns {
    No,
    One,
}

/// An LVM text of `log` (Ps and Pcp in psi, φ in degrees), with `segments` copies of the data
/// each under its own segment header; decimal commas when `comma`.
fn lvm(log: &RigLog, x: XColumns, comma: bool, segments: usize) -> String {
    let n = log.time_s.len();
    let dt = log.time_s[1] - log.time_s[0];
    let num = |v: f64| {
        let s = format!("{v:.6}");
        if comma { s.replace('.', ",") } else { s }
    };
    let x_columns = match x {
        XColumns::No => "No",
        XColumns::One => "One",
    };
    let mut out = format!(
        "LabVIEW Measurement\t\nWriter_Version\t2\nReader_Version\t2\nSeparator\tTab\n\
         Decimal_Separator\t{}\nMulti_Headings\tNo\nX_Columns\t{x_columns}\nTime_Pref\tRelative\n\
         Operator\tbench 3\nDate\t2026/12/15\nTime\t09:30:00{}000000\n***End_of_Header***\t\n\t\n",
        if comma { "," } else { "." },
        if comma { "," } else { "." },
    );
    for _ in 0..segments {
        out += &format!(
            "Channels\t3\t\t\t\nSamples\t{n}\t{n}\t{n}\t\nDate\t2026/12/15\t2026/12/15\t2026/12/15\t\n\
             Y_Unit_Label\tpsi\tpsi\tdeg\t\nX_Dimension\tTime\tTime\tTime\t\n\
             X0\t{z}\t{z}\t{z}\t\nDelta_X\t{d}\t{d}\t{d}\t\n***End_of_Header***\t\t\t\t\n\
             X_Value\tPump pressure\tControl piston pressure\tSwashplate angle\tComment\n",
            z = num(0.0),
            d = format!("{dt:.6E}").replace('.', if comma { "," } else { "." }),
        );
        for i in 0..n {
            let x_value = match x {
                XColumns::No => String::new(),
                XColumns::One => num(log.time_s[i]),
            };
            out += &format!(
                "{x_value}\t{}\t{}\t{}\n",
                num(log.ps_pa[i] / 6894.757293168361),
                num(log.pcp_pa[i] / 6894.757293168361),
                num(log.phi_rad[i].to_degrees()),
            );
        }
    }
    out
}

fn rig_log() -> RigLog {
    rig::run(&RigConfig {
        steps: 2,
        sample_rate_hz: 2500.0,
        ..RigConfig::default()
    })
    .unwrap()
}

#[test]
fn an_lvm_step_test_reads_by_its_own_names_units_and_interval() {
    let log = rig_log();
    for (x, comma) in [(XColumns::No, true), (XColumns::One, false)] {
        let text = lvm(&log, x, comma, 1);
        let read = read_log("step.lvm", text.as_bytes(), &ReadOptions::default()).unwrap();
        assert_eq!(read.dialect.format, LogFormat::LabviewLvm);
        assert_eq!(read.dialect.decimal_comma, comma);
        assert!(
            (read.sample_rate_hz - 2500.0).abs() < 1e-6,
            "{}",
            read.sample_rate_hz
        );
        assert_eq!(read.len(), log.time_s.len());
        assert!(read.warnings.is_empty(), "{:?}", read.warnings);
        for (channel, header, truth) in [
            (Channel::Ps, "Pump pressure", &log.ps_pa),
            (Channel::Pcp, "Control piston pressure", &log.pcp_pa),
        ] {
            let c = read.channel(channel).unwrap();
            assert_eq!(c.header, header);
            assert_eq!(c.unit.symbol(), "psi");
            // Six decimals of psi: within 0.01 Pa.
            let worst = c
                .values
                .iter()
                .zip(truth.iter())
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            assert!(worst < 0.01, "{header}: {worst} Pa");
        }
        let phi = read.channel(Channel::Phi).unwrap();
        assert!((phi.values[100] - log.phi_rad[100]).abs() < 1e-7);
        assert_eq!(read.metadata_value("Operator"), Some("bench 3"));
    }
}

#[test]
fn segments_are_blocks_listed_without_a_choice_and_read_one_at_a_time() {
    let log = rig_log();
    let text = lvm(&log, XColumns::One, false, 2);
    let err = read_log("two.lvm", text.as_bytes(), &ReadOptions::default()).unwrap_err();
    let LogErrorKind::SeveralBlocks { blocks } = &err.kind else {
        panic!("{err}");
    };
    assert_eq!(blocks.len(), 2, "{err}");
    let n = log.time_s.len();
    assert!(blocks.iter().all(|b| b.rows == n), "{blocks:?}");
    assert_eq!(blocks[1].start, BlockStart::Segment);
    assert!(blocks[1].first_line > blocks[0].last_line, "{blocks:?}");
    assert!(err.to_string().contains("block 2: lines"), "{err}");

    for block in [1, 2] {
        let options = ReadOptions {
            block: Some(block),
            ..ReadOptions::default()
        };
        let read = read_log("two.lvm", text.as_bytes(), &options).unwrap();
        assert_eq!(read.len(), n, "block {block}: one segment's samples");
        assert_eq!(read.block, Some(block));
        assert_eq!(read.blocks.len(), 2);
        let ps = read.channel(Channel::Ps).unwrap();
        let worst = ps
            .values
            .iter()
            .zip(&log.ps_pa)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(worst < 0.01, "block {block}: {worst} Pa");
        // The names line is the segment's own, numbered as in the file.
        let names_line = text
            .lines()
            .enumerate()
            .filter(|(_, l)| l.starts_with("X_Value"))
            .nth(block - 1)
            .map(|(i, _)| i + 1)
            .unwrap();
        assert_eq!(read.dialect.header_line, names_line, "block {block}");
    }
    let beyond = ReadOptions {
        block: Some(3),
        ..ReadOptions::default()
    };
    let err = read_log("two.lvm", text.as_bytes(), &beyond).unwrap_err();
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
}
