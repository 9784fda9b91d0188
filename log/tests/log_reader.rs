//! The test-log reader (issue 4, "Reading logs"): every dialect it accepts, exact unit
//! conversions, the mapping, the header-name table, and every rejection with the place and the
//! expectation in its message.

use pumpwatch_log::{
    Channel, ColumnMapping, ColumnRef, DateOrder, HeaderlessHint, Limits, LinearScale, Log,
    LogErrorKind, MappingProblem, PSI_PA, ReadOptions, StampProblem, TimeColumn, Unit, read_log,
};
use std::f64::consts::PI;

/// Options for small test files: the default channels, at least 2 samples.
fn opts() -> ReadOptions {
    ReadOptions {
        min_samples: 2,
        ..ReadOptions::default()
    }
}

/// Options that require nothing (for one-column files).
fn any() -> ReadOptions {
    ReadOptions {
        required: vec![],
        min_samples: 2,
        ..ReadOptions::default()
    }
}

fn ok(text: &str, options: &ReadOptions) -> Log {
    match read_log("test.csv", text.as_bytes(), options) {
        Ok(log) => log,
        Err(e) => panic!("{e}"),
    }
}

/// The message of a rejection, after checking it starts with the source.
fn rejected(text: &[u8], options: &ReadOptions) -> (String, LogErrorKind) {
    match read_log("pump165.csv", text, options) {
        Ok(log) => panic!("accepted: {log:?}"),
        Err(e) => {
            let message = e.to_string();
            assert!(message.starts_with("pump165.csv"), "{message}");
            (message, e.kind)
        }
    }
}

fn contains_all(message: &str, parts: &[&str]) {
    for p in parts {
        assert!(message.contains(p), "{message:?} lacks {p:?}");
    }
}

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * b.abs().max(1e-300)
}

/// Step-test rows: t, Ps, Pcp, phi with a delimiter and decimal mark.
fn rows(n: usize, dt: f64, delim: char, comma: bool) -> String {
    let mut s = String::new();
    for i in 0..n {
        let line = format!(
            "{:.4}{d}{:.2}{d}{:.2}{d}{:.3}\n",
            i as f64 * dt,
            1000.0 + i as f64,
            900.0 + i as f64 / 2.0,
            15.0 - i as f64 / 100.0,
            d = delim
        );
        s.push_str(&if comma { line.replace('.', ",") } else { line });
    }
    s
}

// ---------------------------------------------------------------------------------------------
// Dialects

#[test]
fn comma_and_point_with_time_in_seconds() {
    let text = format!(
        "Time [s],Ps [psi],Pcp [psi],Swash [deg]\n{}",
        rows(20, 0.001, ',', false)
    );
    let log = ok(&text, &opts());
    assert_eq!(log.len(), 20);
    assert!(
        close(log.sample_rate_hz, 1000.0, 1e-9),
        "{}",
        log.sample_rate_hz
    );
    assert_eq!(log.start_time_s, 0.0);
    assert_eq!(log.dialect.delimiter, b',');
    assert!(!log.dialect.decimal_comma);
    assert_eq!(log.dialect.header_line, 1);
    assert_eq!(log.get(Channel::Ps).unwrap()[0], 1000.0 * PSI_PA);
    assert!(close(
        log.get(Channel::Phi).unwrap()[0],
        15.0 * PI / 180.0,
        1e-15
    ));
    let ps = log.channel(Channel::Ps).unwrap();
    assert_eq!(
        (ps.column, ps.header.as_str(), ps.unit),
        (1, "Ps [psi]", Unit::Psi)
    );
    assert!(log.warnings.is_empty(), "{:?}", log.warnings);
    assert!(close(log.duration_s(), 0.02, 1e-9));
}

#[test]
fn semicolon_and_decimal_comma_with_preamble_and_time_in_ms() {
    let text = format!(
        "Serial: 165\nDate;2026-11-03\nOperator;J. Smith\n\nZeit [ms];Ps [bar];Pcp [bar];phi [°]\n{}",
        rows(10, 0.5, ';', true)
    );
    let log = ok(&text, &opts());
    assert!(log.dialect.decimal_comma);
    assert_eq!(log.dialect.delimiter, b';');
    assert_eq!(log.dialect.header_line, 5);
    assert_eq!(log.dialect.preamble_lines, 4);
    assert!(close(log.sample_rate_hz, 2000.0, 1e-9));
    assert_eq!(log.metadata_value("serial"), Some("165"));
    assert_eq!(log.metadata_value("DATE"), Some("2026-11-03"));
    assert_eq!(log.metadata_value("Operator"), Some("J. Smith"));
    assert_eq!(log.metadata.len(), 3);
    assert_eq!(log.get(Channel::Ps).unwrap()[1], 1001.0 * 1e5);
    assert_eq!(log.get(Channel::Pcp).unwrap()[1], 900.5 * 1e5);
}

#[test]
fn tab_bom_crlf_quotes_trailing_delimiter_and_blank_lines() {
    let mut text =
        String::from("\u{feff}\"t [s]\"\t\"Ps [MPa]\"\t\"Pcp [MPa]\"\t\"phi [rad]\"\t\r\n");
    for i in 0..5 {
        text.push_str(&format!(
            "{}\t{}.5\t{}\t0.25\t\r\n",
            i as f64 * 0.01,
            10 + i,
            9
        ));
    }
    text.push_str("\r\n\r\n   \r\n");
    let log = ok(&text, &opts());
    assert!(log.dialect.bom);
    assert_eq!(log.dialect.delimiter, b'\t');
    assert_eq!(log.len(), 5);
    assert_eq!(log.get(Channel::Ps).unwrap()[2], 12.5e6);
    assert_eq!(log.get(Channel::Phi).unwrap()[4], 0.25);
    assert!(close(log.sample_rate_hz, 100.0, 1e-9));
}

#[test]
fn tab_with_decimal_comma() {
    let text = format!(
        "t [s]\tPs [bar]\tPcp [bar]\tphi [deg]\n{}",
        rows(8, 0.01, '\t', true)
    );
    let log = ok(&text, &opts());
    assert!(log.dialect.decimal_comma);
    assert_eq!(log.get(Channel::Ps).unwrap()[3], 1003.0e5);
}

#[test]
fn lone_carriage_returns_end_lines_too() {
    let text = format!(
        "t [s],Ps [psi],Pcp [psi],phi [deg]\r{}",
        rows(5, 0.001, ',', false).replace('\n', "\r")
    );
    let log = ok(&text, &opts());
    assert_eq!(log.len(), 5);
    let bad = text.replacen("1002.00", "x", 1);
    let (message, _) = rejected(bad.as_bytes(), &opts());
    assert!(message.starts_with("pump165.csv:4:2 "), "{message}");
}

#[test]
fn no_time_column_with_a_preamble_rate() {
    let body = "Ps [psi],Pcp [psi],phi [deg]\n1,2,3\n1,2,3\n1,2,3\n";
    for (preamble, rate) in [
        ("# rate=10 kHz\n", 10_000.0),
        ("Sample rate: 10000 Hz\n", 10_000.0),
        ("Sampling interval: 0.1 ms\n", 10_000.0),
        ("Sample rate [Hz];2500\n", 2500.0),
        ("fs = 5kHz\n", 5000.0),
    ] {
        let log = ok(&format!("Serial: 1\n{preamble}{body}"), &opts());
        assert!(
            close(log.sample_rate_hz, rate, 1e-12),
            "{preamble}: {}",
            log.sample_rate_hz
        );
        assert_eq!(log.start_time_s, 0.0);
        assert_eq!(log.len(), 3);
    }
}

#[test]
fn no_time_column_with_the_option_rate_which_beats_the_preamble() {
    let body = "Ps [psi],Pcp [psi],phi [deg]\n1,2,3\n1,2,3\n";
    let options = ReadOptions {
        sample_rate_hz: Some(2000.0),
        ..opts()
    };
    assert_eq!(ok(body, &options).sample_rate_hz, 2000.0);
    let with_preamble = format!("Sample rate: 10000 Hz\n{body}");
    assert_eq!(ok(&with_preamble, &options).sample_rate_hz, 2000.0);
}

#[test]
fn a_units_row_under_the_header() {
    let text = "Time;Ps;Pcp;Swash\ns;bar;bar;deg\n0;1;2;3\n0,5;1;2;3\n1;1;2;3\n";
    let log = ok(text, &opts());
    assert_eq!(log.dialect.units_line, Some(2));
    assert_eq!(log.get(Channel::Ps).unwrap()[0], 1e5);
    assert!(close(log.sample_rate_hz, 2.0, 1e-12));
}

#[test]
fn a_units_row_with_units_the_reader_does_not_know() {
    // A testing machine's export: force in kN, travel in mm, a bridge in mV/V beside the bar and
    // degree columns the pump needs. The row is still the units row, the unknown units are kept
    // for the columns nobody reads, and a mapping by name finds the columns.
    let text = "Time;Force;Travel;Bridge;Ps;Pcp;Swash\n\
                s;kN;mm;mV/V;bar;bar;deg\n\
                0;1,5;0,2;0,01;1;2;3\n0,5;1,5;0,2;0,01;1;2;3\n1;1,5;0,2;0,01;1;2;3\n";
    let log = ok(text, &opts());
    assert_eq!(log.dialect.units_line, Some(2));
    assert_eq!(log.dialect.header_line, 1);
    assert_eq!(log.get(Channel::Ps).unwrap()[0], 1e5);
    assert!(close(log.sample_rate_hz, 2.0, 1e-12));

    // A column in an unknown unit is an error only when it is read, and says so where.
    let options = ReadOptions {
        mapping: vec![ColumnMapping {
            column: ColumnRef::Name("Force".into()),
            channel: Channel::Ps,
            unit: None,
            scale: None,
        }],
        ..opts()
    };
    let (message, kind) = rejected(text.as_bytes(), &options);
    assert!(
        matches!(kind, LogErrorKind::UnknownUnit { .. }),
        "{message}"
    );
    assert!(
        message.contains("kN") && message.contains("Force"),
        "{message}"
    );
}

#[test]
fn excel_sep_line_and_latin1_degree_sign() {
    let mut text = b"sep=;\nt [s];Ps [psi];Pcp [psi];phi [\xB0];Oil temp [\xB0C]\n".to_vec();
    for i in 0..4 {
        text.extend_from_slice(format!("{i};1;2;3;50\n").as_bytes());
    }
    let log = read_log("x.csv", &text, &opts()).unwrap();
    assert_eq!(
        log.channel(Channel::Temperature).unwrap().header,
        "Oil temp [°C]"
    );
    assert!(close(
        log.get(Channel::Temperature).unwrap()[0],
        323.15,
        1e-12
    ));
    assert!(close(
        log.get(Channel::Phi).unwrap()[0],
        3.0 * PI / 180.0,
        1e-15
    ));
}

#[test]
fn columns_not_recognised_are_ignored_and_not_parsed() {
    let text = "Sample,t [s],Ps [psi],Comment,Pcp [psi],phi [deg]\n1,0,1,ok,2,3\n2,1,1,fine,2,3\n";
    let log = ok(text, &opts());
    assert_eq!(log.channels.len(), 3);
    assert_eq!(log.channel(Channel::Pcp).unwrap().column, 4);
}

#[test]
fn a_key_value_table_in_the_preamble_is_not_the_header() {
    let text = format!(
        "Operator,J. Smith\nGain,2.5\nOffset,0.1\nChannel,AI0,AI1,AI2\nScale,1.5,2.5,3.5\n\
         {GOOD_HEADER}{}",
        good_rows(6)
    );
    let log = ok(&text, &opts());
    assert_eq!(log.dialect.header_line, 6);
    assert_eq!(log.metadata_value("gain"), Some("2.5"));
    assert_eq!(log.metadata_value("Channel"), Some("AI0,AI1,AI2"));
    assert_eq!(log.len(), 6);
}

#[test]
fn a_text_column_and_a_bad_first_row_still_find_the_header() {
    let text = "t [s],Status,Ps [psi],Pcp [psi],phi [deg]\n0,ok,1,1,1\n0.001,ok,1,1,1\n";
    assert_eq!(ok(text, &opts()).len(), 2);
    let text = "t [s],Ps [psi],Pcp [psi],phi [deg]\n0,x,1,1\n0.001,1,1,1\n0.002,1,1,1\n";
    let (m, _) = rejected(text.as_bytes(), &opts());
    assert!(
        m.starts_with("pump165.csv:2:2 (column \"Ps [psi]\"): expected a number"),
        "{m}"
    );
}

// ---------------------------------------------------------------------------------------------
// Units

#[test]
fn units_convert_exactly() {
    let text = "t [s],Ps [psi],Pcp [bar],phi [deg],PL [MPa],Qcd [gpm],T [°F],Speed [rpm]\n\
                0,1,1,1,1,1,212,1740\n1,2,2,2,2,2,32,60\n";
    let log = ok(text, &opts());
    let v = |c: Channel| log.get(c).unwrap().to_vec();
    assert_eq!(v(Channel::Ps), [6894.757293168361, 2.0 * 6894.757293168361]);
    assert!(close(v(Channel::Ps)[0], 6894.757293168, 1e-12));
    assert_eq!(v(Channel::Pcp), [1e5, 2e5]);
    assert_eq!(v(Channel::Phi)[0], PI / 180.0);
    assert_eq!(v(Channel::LoadPressure), [1e6, 2e6]);
    assert!(close(
        v(Channel::CaseDrainFlow)[0],
        3.785411784e-3 / 60.0,
        1e-15
    ));
    assert!(close(v(Channel::Temperature)[0], 373.15, 1e-12));
    assert!(close(v(Channel::Temperature)[1], 273.15, 1e-12));
    assert!(close(v(Channel::Speed)[0], 29.0, 1e-15));
    assert!(close(v(Channel::Speed)[1], 1.0, 1e-15));

    let text = "time_ms,P_s_kPa,Pcp [Pa],phi (rad),Qcd_lpm,oil_temp_C,n [Hz]\n0,1,1,1,60,20,1\n1,2,2,2,6,25,2\n";
    let log = ok(text, &opts());
    let v = |c: Channel| log.get(c).unwrap().to_vec();
    assert!(close(log.sample_rate_hz, 1000.0, 1e-12));
    assert_eq!(v(Channel::Ps), [1e3, 2e3]);
    assert_eq!(v(Channel::Pcp), [1.0, 2.0]);
    assert_eq!(v(Channel::Phi), [1.0, 2.0]);
    assert!(
        close(v(Channel::CaseDrainFlow)[0], 1e-3, 1e-15),
        "60 L/min is 1 L/s"
    );
    assert!(close(v(Channel::CaseDrainFlow)[1], 6.0 / 60000.0, 1e-15));
    assert!(close(v(Channel::Temperature)[0], 293.15, 1e-12));
    assert_eq!(v(Channel::Speed), [1.0, 2.0]);

    let text = "t [us],Ps [psi],Pcp [psi],phi [deg],Qcd [mL/min],T [K],omega [rad/s]\n\
                0,1,1,1,60,300,6.283185307179586\n100,1,1,1,60,300,0\n";
    let log = ok(text, &opts());
    assert!(close(log.sample_rate_hz, 10_000.0, 1e-12));
    assert!(close(
        log.get(Channel::CaseDrainFlow).unwrap()[0],
        1e-6,
        1e-12
    ));
    assert_eq!(log.get(Channel::Temperature).unwrap()[0], 300.0);
    assert!(close(log.get(Channel::Speed).unwrap()[0], 1.0, 1e-15));

    // Two flow columns, neither required: both left out, with a warning.
    let text = "t [s],Ps [psi],Pcp [psi],phi [deg],Qcd [mL/min],Case drain (m3/s)\n0,1,1,1,1,1\n1,1,1,1,1,1\n";
    let log = ok(text, &opts());
    assert!(log.get(Channel::CaseDrainFlow).is_none());
    assert!(
        log.warnings
            .iter()
            .any(|w| w.contains("all look like case-drain flow")),
        "{:?}",
        log.warnings
    );
}

#[test]
fn a_mapping_with_a_zero_to_five_volt_scaling() {
    let text = "t [s],AI0 [V],AI1 [V],AI2 [mV],Ps [bar]\n0,0,2.5,500,1\n0.1,5,1.25,1000,1\n";
    let psi_0_5000 = LinearScale {
        raw_lo: 0.0,
        raw_hi: 5.0,
        value_lo: 0.0,
        value_hi: 5000.0,
    };
    let options = ReadOptions {
        mapping: vec![
            ColumnMapping {
                column: ColumnRef::Name("AI0 [V]".into()),
                channel: Channel::Ps,
                unit: Some(Unit::Psi),
                scale: Some(psi_0_5000),
            },
            ColumnMapping {
                column: ColumnRef::Index(2),
                channel: Channel::Pcp,
                unit: Some(Unit::Psi),
                scale: Some(psi_0_5000),
            },
            ColumnMapping {
                column: ColumnRef::Name("ai2 [mv]".into()),
                channel: Channel::Phi,
                unit: Some(Unit::Deg),
                scale: Some(LinearScale {
                    raw_lo: 0.0,
                    raw_hi: 1000.0,
                    value_lo: 0.0,
                    value_hi: 18.0,
                }),
            },
        ],
        ..opts()
    };
    let log = ok(text, &options);
    assert_eq!(log.get(Channel::Ps).unwrap()[0], 0.0);
    assert!(close(
        log.get(Channel::Ps).unwrap()[1],
        5000.0 * PSI_PA,
        1e-15
    ));
    assert!(close(
        log.get(Channel::Pcp).unwrap()[0],
        2500.0 * PSI_PA,
        1e-15
    ));
    assert!(close(
        log.get(Channel::Phi).unwrap()[0],
        9.0 * PI / 180.0,
        1e-15
    ));
    let ps = log.channel(Channel::Ps).unwrap();
    assert_eq!((ps.unit, ps.scale), (Unit::Psi, Some(psi_0_5000)));
    // The guessed "Ps [bar]" column gives way to the mapping.
    assert_eq!(ps.column, 1);
    assert!(
        log.warnings
            .iter()
            .any(|w| w.contains("\"Ps [bar]\" also looks like"))
    );
}

#[test]
fn a_mapping_can_give_a_unit_the_header_lacks_and_name_the_time_column() {
    let text = "stamp,Druck1,Druck2,Winkel\n0,1,2,3\n2,1,2,3\n4,1,2,3\n";
    let map = |col: &str, channel, unit| ColumnMapping {
        column: ColumnRef::Name(col.into()),
        channel,
        unit: Some(unit),
        scale: None,
    };
    let options = ReadOptions {
        mapping: vec![
            map("Druck1", Channel::Ps, Unit::Bar),
            map("Druck2", Channel::Pcp, Unit::Bar),
            map("Winkel", Channel::Phi, Unit::Deg),
        ],
        time_column: TimeColumn::Column {
            column: ColumnRef::Name("stamp".into()),
            unit: Some(Unit::Milliseconds),
        },
        ..opts()
    };
    let log = ok(text, &options);
    assert!(close(log.sample_rate_hz, 500.0, 1e-12));
    assert_eq!(log.get(Channel::Pcp).unwrap()[0], 2e5);
}

#[test]
fn time_column_ignore_uses_the_rate() {
    let text = "Time,Ps [psi],Pcp [psi],phi [deg]\n10:00:01.000,1,2,3\n10:00:01.001,1,2,3\n";
    let options = ReadOptions {
        time_column: TimeColumn::Ignore,
        sample_rate_hz: Some(1000.0),
        ..opts()
    };
    assert_eq!(ok(text, &options).len(), 2);
}

/// One header in a file with a time column; what it is read as and the SI value of "2".
#[test]
fn header_names_map_to_channels_and_units() {
    use Channel::*;
    let table: &[(&str, Channel, Unit)] = &[
        ("Ps [psi]", Ps, Unit::Psi),
        ("Pump pressure (bar)", Ps, Unit::Bar),
        ("P_s_MPa", Ps, Unit::MPa),
        ("pump_pressure_pa", Ps, Unit::Pa),
        ("Supply pressure [kPa]", Ps, Unit::KPa),
        ("CH1 Ps / bar", Ps, Unit::Bar),
        ("PumpPressure [psig]", Ps, Unit::Psi),
        ("Pcp [MPa]", Pcp, Unit::MPa),
        ("Control piston pressure (bar)", Pcp, Unit::Bar),
        ("Pcp_MPa", Pcp, Unit::MPa),
        ("P_cp [psi]", Pcp, Unit::Psi),
        ("swash_deg", Phi, Unit::Deg),
        ("Swashplate angle [°]", Phi, Unit::Deg),
        ("phi (rad)", Phi, Unit::Rad),
        ("φ [deg]", Phi, Unit::Deg),
        ("Swash position [deg]", Phi, Unit::Deg),
        ("Load pressure [bar]", LoadPressure, Unit::Bar),
        ("PL [psi]", LoadPressure, Unit::Psi),
        ("P_L_bar", LoadPressure, Unit::Bar),
        ("Case drain flow [L/min]", CaseDrainFlow, Unit::LPerMin),
        ("Qcd_lpm", CaseDrainFlow, Unit::LPerMin),
        ("case drain (gpm)", CaseDrainFlow, Unit::GpmUs),
        ("Leakage [l/min]", CaseDrainFlow, Unit::LPerMin),
        ("Temperature [°C]", Temperature, Unit::Celsius),
        ("oil_temp_C", Temperature, Unit::Celsius),
        (
            "Case drain temperature (degF)",
            Temperature,
            Unit::Fahrenheit,
        ),
        ("T_oil [K]", Temperature, Unit::Kelvin),
        ("Speed [rpm]", Speed, Unit::Rpm),
        ("n_rpm", Speed, Unit::Rpm),
        ("Shaft speed (1/min)", Speed, Unit::Rpm),
        ("rpm", Speed, Unit::Rpm),
    ];
    for &(header, channel, unit) in table {
        let text = format!("t [s],{header}\n0,2\n1,2\n");
        let log = match read_log("h.csv", text.as_bytes(), &any()) {
            Ok(log) => log,
            Err(e) => panic!("{header}: {e}"),
        };
        let c = log
            .channel(channel)
            .unwrap_or_else(|| panic!("{header}: {log:?}"));
        assert_eq!(c.unit, unit, "{header}");
        assert_eq!(c.values[0], unit.to_si(2.0), "{header}");
    }
    for (header, rate) in [
        ("t", 1.0),
        ("time", 1.0),
        ("Time [s]", 1.0),
        ("time_ms", 1000.0),
        ("Time (ms)", 1000.0),
        ("timestamp_s", 1.0),
        ("Zeit [µs]", 1e6),
        ("t_us", 1e6),
        ("X_Value", 1.0),
    ] {
        let text = format!("{header},Ps [bar]\n0,1\n1,1\n2,1\n");
        let log =
            read_log("h.csv", text.as_bytes(), &any()).unwrap_or_else(|e| panic!("{header}: {e}"));
        assert!(
            close(log.sample_rate_hz, rate, 1e-12),
            "{header}: {}",
            log.sample_rate_hz
        );
    }
    // A unit-less time column is seconds, with a warning.
    let log = ok("t,Ps [bar]\n0,1\n1,1\n", &any());
    assert!(
        log.warnings
            .iter()
            .any(|w| w.contains("no unit; read as seconds"))
    );
    // Not channels: case drain pressure, an index, a comment.
    for header in [
        "Case drain pressure [bar]",
        "Sample",
        "Inlet pressure [bar]",
        "Comment",
    ] {
        let text = format!("t [s],{header},Ps [bar]\n0,1,1\n1,1,1\n");
        let log = read_log("h.csv", text.as_bytes(), &any()).unwrap();
        assert_eq!(log.channels.len(), 1, "{header}");
    }
}

// ---------------------------------------------------------------------------------------------
// Time bases

#[test]
fn stamps_with_too_few_digits_are_kept_with_a_warning() {
    // 3 kHz printed in 0.1 ms: steps of 0.3 and 0.4 ms, every stamp within 0.05 ms of the grid.
    let mut text = String::from("t [ms],Ps [bar],Pcp [bar],phi [deg]\n");
    for i in 0..300 {
        text.push_str(&format!("{:.1},{i},1,1\n", i as f64 / 3.0));
    }
    let log = ok(&text, &opts());
    assert_eq!(log.len(), 300);
    assert!(
        close(log.sample_rate_hz, 3000.0, 2e-3),
        "{}",
        log.sample_rate_hz
    );
    assert_eq!(log.get(Channel::Ps).unwrap()[299], 299e5);
    assert!(
        log.warnings.iter().any(|w| w.contains("samples kept")),
        "{:?}",
        log.warnings
    );
}

#[test]
fn irregular_sampling_is_resampled_with_a_warning() {
    // Steps alternating 0.8 and 1.2 ms, drifting: t = 0, 0.8, 2.0, 2.8, 4.0 … plus a slow drift
    // so the stamps leave the uniform grid.
    let mut text = String::from("t [ms],Ps [bar],Pcp [bar],phi [deg]\n");
    let mut t = 0.0;
    for i in 0..200 {
        text.push_str(&format!("{t:.6},{},1,1\n", 2.0 * t));
        t += if i % 2 == 0 { 0.8 } else { 1.2 } + if i < 100 { 0.05 } else { -0.05 };
    }
    let log = ok(&text, &opts());
    assert!(
        log.warnings.iter().any(|w| w.contains("resampled")),
        "{:?}",
        log.warnings
    );
    let dt = 1.0 / log.sample_rate_hz;
    let ps = log.get(Channel::Ps).unwrap();
    for (k, v) in ps.iter().enumerate() {
        // Ps in bar was 2·t[ms]: linear, so interpolation is exact.
        let want = 2.0 * (k as f64 * dt * 1e3) * 1e5;
        assert!(
            (v - want).abs() < 1e-6 * want.max(1.0),
            "{k}: {v} vs {want}"
        );
    }
}

#[test]
fn a_time_column_and_a_different_rate_warn() {
    let text = format!(
        "Sample rate: 500 Hz\nt [s],Ps [psi],Pcp [psi],phi [deg]\n{}",
        rows(5, 0.001, ',', false)
    );
    let log = ok(&text, &opts());
    assert!(close(log.sample_rate_hz, 1000.0, 1e-9));
    assert!(
        log.warnings
            .iter()
            .any(|w| w.contains("the preamble 500 Hz")),
        "{:?}",
        log.warnings
    );
}

#[test]
fn optional_channels_with_problems_are_left_out_with_a_warning() {
    let text =
        "t [s],Ps [psi],Pcp [psi],phi [deg],Temperature,Speed [V]\n0,1,1,1,50,1\n1,1,1,1,50,1\n";
    let log = ok(text, &opts());
    assert!(log.get(Channel::Temperature).is_none());
    assert!(log.get(Channel::Speed).is_none());
    assert!(
        log.warnings
            .iter()
            .any(|w| w.contains("\"Temperature\"") && w.contains("no unit"))
    );
    assert!(
        log.warnings
            .iter()
            .any(|w| w.contains("needs a linear scale"))
    );
}

// ---------------------------------------------------------------------------------------------
// Rejections: each names the place and what was expected.

const GOOD_HEADER: &str = "t [s],Ps [psi],Pcp [psi],phi [deg]\n";

fn good_rows(n: usize) -> String {
    rows(n, 0.001, ',', false)
}

#[test]
fn rejects_too_large() {
    let options = ReadOptions {
        limits: Limits {
            max_bytes: 10,
            ..Limits::default()
        },
        ..opts()
    };
    let (m, k) = rejected(b"t,Ps\n0,1\n1,1\n", &options);
    assert!(matches!(
        k,
        LogErrorKind::TooLarge {
            bytes: 13,
            max_bytes: 10
        }
    ));
    assert_eq!(
        m,
        "pump165.csv: the file has 13 bytes, more than the limit of 10"
    );
}

#[test]
fn rejects_empty() {
    for text in ["", "\n\r\n  \n", "\u{feff}"] {
        let (m, _) = rejected(text.as_bytes(), &opts());
        contains_all(
            &m,
            &["pump165.csv: the file is empty", "expected a header line"],
        );
    }
}

#[test]
fn rejects_binary_and_utf16() {
    let (m, _) = rejected(b"t,Ps\n0,\x001\n", &opts());
    contains_all(
        &m,
        &[
            "pump165.csv: not a text file (a NUL byte at byte 7)",
            "expected a CSV",
        ],
    );
    let (m, _) = rejected(b"\xFF\xFEt\x00,\x00", &opts());
    contains_all(&m, &["UTF-16", "save the export as UTF-8"]);
}

#[test]
fn rejects_no_header() {
    let (m, k) = rejected(b"1,2,3\n4,5,6\n", &opts());
    assert!(matches!(
        k,
        LogErrorKind::NoHeader {
            lines_scanned: 2,
            ..
        }
    ));
    contains_all(
        &m,
        &[
            "pump165.csv: no header found in the first 2 lines",
            "expected a line of column names",
        ],
    );
    let (m, _) = rejected(
        b"This is a note, not a log.\nIt has words, only.\n",
        &opts(),
    );
    contains_all(&m, &["no header found"]);
}

#[test]
fn rejects_too_many_columns() {
    let options = ReadOptions {
        limits: Limits {
            max_columns: 3,
            ..Limits::default()
        },
        ..opts()
    };
    let text = format!("Serial: 1\n{GOOD_HEADER}{}", good_rows(3));
    let (m, _) = rejected(text.as_bytes(), &options);
    assert_eq!(
        m,
        "pump165.csv:2: the header has 4 columns, more than the limit of 3"
    );
}

#[test]
fn rejects_too_many_rows() {
    let options = ReadOptions {
        limits: Limits {
            max_rows: 2,
            ..Limits::default()
        },
        ..opts()
    };
    let text = format!("{GOOD_HEADER}{}", good_rows(5));
    let (m, _) = rejected(text.as_bytes(), &options);
    assert_eq!(
        m,
        "pump165.csv:4: more than 2 data rows, the limit; expected a shorter log"
    );
}

#[test]
fn rejects_a_field_that_is_not_a_number() {
    let text = format!("{GOOD_HEADER}{}", good_rows(5)).replacen("1002.00", "abc", 1);
    let (m, _) = rejected(text.as_bytes(), &opts());
    assert_eq!(
        m,
        "pump165.csv:4:2 (column \"Ps [psi]\"): expected a number with a decimal point, found \"abc\""
    );
    let text = format!(
        "t [s];Ps [bar];Pcp [bar];phi [deg]\n{}",
        rows(5, 0.001, ';', true)
    )
    .replacen("901,00", "901.00", 1);
    let (m, _) = rejected(text.as_bytes(), &opts());
    assert_eq!(
        m,
        "pump165.csv:4:3 (column \"Pcp [bar]\"): expected a number with a decimal comma (like the rest of the file), found \"901.00\""
    );
    let text = format!("{GOOD_HEADER}0,1,,3\n0.1,1,2,3\n");
    let (m, _) = rejected(text.as_bytes(), &opts());
    assert_eq!(
        m,
        "pump165.csv:2:3 (column \"Pcp [psi]\"): expected a number with a decimal point, found an empty field"
    );
    // A time stamp that is not a number, with the header named.
    let text = format!("{GOOD_HEADER}0,1,2,3\n10:00:01,1,2,3\n");
    let (m, _) = rejected(text.as_bytes(), &opts());
    assert!(
        m.starts_with("pump165.csv:3:1 (column \"t [s]\"): expected a number"),
        "{m}"
    );
}

#[test]
fn rejects_non_finite_numbers() {
    for bad in ["NaN", "inf", "-infinity", "1e999"] {
        let text = format!("{GOOD_HEADER}{}", good_rows(4)).replacen("15.000", bad, 1);
        let (m, k) = rejected(text.as_bytes(), &opts());
        assert!(matches!(k, LogErrorKind::NonFinite { .. }), "{bad}: {m}");
        assert_eq!(
            m,
            format!(
                "pump165.csv:2:4 (column \"phi [deg]\"): expected a finite number, found \"{bad}\""
            )
        );
    }
}

#[test]
fn rejects_ragged_rows() {
    let text = format!("{GOOD_HEADER}{}0.1,2,3\n{}", good_rows(2), "");
    let (m, _) = rejected(text.as_bytes(), &opts());
    assert_eq!(
        m,
        "pump165.csv:4: expected 4 fields like the header, found 3"
    );
    let text = format!("{GOOD_HEADER}{}0.1,2,3,4,5\n", good_rows(2));
    let (m, _) = rejected(text.as_bytes(), &opts());
    assert_eq!(
        m,
        "pump165.csv:4: expected 4 fields like the header, found 5"
    );
}

#[test]
fn rejects_a_missing_required_channel() {
    let text = "Serial: 2\nt [s],Ps [psi],Temp [°C],phi [deg],Spare [V]\n0,1,2,3,4\n1,1,2,3,4\n";
    let (m, k) = rejected(text.as_bytes(), &opts());
    assert!(matches!(
        k,
        LogErrorKind::MissingChannel {
            channel: Channel::Pcp,
            ..
        }
    ));
    contains_all(
        &m,
        &[
            "pump165.csv:2: no column for control-piston pressure Pcp",
            "expected a header like \"Pcp [MPa]\"",
            "the columns are \"t [s]\", \"Ps [psi]\", \"Temp [°C]\", \"phi [deg]\", \"Spare [V]\"",
        ],
    );
}

#[test]
fn rejects_no_channel_at_all() {
    let (m, _) = rejected(b"t [s],Spare\n0,1\n1,1\n", &any());
    contains_all(
        &m,
        &[
            "pump165.csv:1: no column recognised",
            "the columns are \"t [s]\", \"Spare\"",
        ],
    );
}

#[test]
fn rejects_two_columns_for_one_channel() {
    let text = "t [s],Ps [psi],Pcp [psi],phi [deg],Pump pressure [bar]\n0,1,1,1,1\n1,1,1,1,1\n";
    let (m, _) = rejected(text.as_bytes(), &opts());
    assert_eq!(
        m,
        "pump165.csv:1: 2 columns hold pump pressure Ps: column 2 \"Ps [psi]\" and column 5 \"Pump pressure [bar]\"; expected one (map the one to use)"
    );
    let text = "t [s],Time [ms],Ps [psi],Pcp [psi],phi [deg]\n0,0,1,1,1\n1,1,1,1,1\n";
    let (m, _) = rejected(text.as_bytes(), &opts());
    contains_all(
        &m,
        &[
            "pump165.csv:1: 2 time columns: column 1 \"t [s]\" and column 2 \"Time [ms]\"",
            "set time_column",
        ],
    );
}

#[test]
fn rejects_unknown_missing_and_mismatched_units() {
    let cases: &[(&str, &str)] = &[
        (
            "t [s],Ps [atm],Pcp [psi],phi [deg]",
            "pump165.csv:1:2 (column \"Ps [atm]\"): unknown unit \"atm\" for a pressure; expected one of Pa, kPa, MPa, bar, psi, psia, bara",
        ),
        (
            "t [s],Ps,Pcp [psi],phi [deg]",
            "pump165.csv:1:2 (column \"Ps\"): no unit for pump pressure Ps: give one in the header (e.g. \"Ps [psi]\" or \"Pump pressure (bar)\") or in the mapping",
        ),
        (
            "t [s],Ps [psi],Pcp [degC],phi [deg]",
            "pump165.csv:1:3 (column \"Pcp [degC]\"): degC is a temperature unit, but control-piston pressure Pcp is a pressure; expected one of Pa, kPa, MPa, bar, psi, psia, bara",
        ),
        (
            "t [s],Ps [psi],Pcp [psi],phi [V]",
            "pump165.csv:1:4 (column \"phi [V]\"): V is a raw reading: swash angle phi needs a linear scale in the mapping (e.g. 0–5 V for 0–5000 psi)",
        ),
        (
            "t [bar],Ps [psi],Pcp [psi],phi [deg]",
            "pump165.csv:1:1 (column \"t [bar]\"): bar is a pressure unit, but the time column is a time; expected one of s, ms, µs (us)",
        ),
        (
            "Time [fortnights],Ps [psi],Pcp [psi],phi [deg]",
            "pump165.csv:1:1 (column \"Time [fortnights]\"): unknown unit \"fortnights\" for a time; expected one of s, ms, µs (us)",
        ),
    ];
    for (header, want) in cases {
        let text = format!("{header}\n{}", good_rows(3));
        let (m, _) = rejected(text.as_bytes(), &opts());
        assert_eq!(&m, want);
    }
}

#[test]
fn rejects_no_sample_rate() {
    let (m, _) = rejected(b"Ps [psi],Pcp [psi],phi [deg]\n1,2,3\n1,2,3\n", &opts());
    contains_all(
        &m,
        &[
            "pump165.csv: no time column and no sample rate",
            "expected a time column",
            "\"Sample rate: 10000 Hz\"",
        ],
    );
}

#[test]
fn rejects_a_bad_sample_rate() {
    let text = b"Serial: 3\nSample rate: fast\nPs [psi],Pcp [psi],phi [deg]\n1,2,3\n1,2,3\n";
    let (m, _) = rejected(text, &opts());
    assert_eq!(
        m,
        "pump165.csv:2: sample rate \"Sample rate: fast\" is not usable; expected a positive frequency such as \"10 kHz\" or an interval such as \"0.1 ms\""
    );
    let options = ReadOptions {
        sample_rate_hz: Some(-5.0),
        ..opts()
    };
    let (m, _) = rejected(b"Ps [psi],Pcp [psi],phi [deg]\n1,2,3\n1,2,3\n", &options);
    contains_all(
        &m,
        &[
            "pump165.csv: sample rate \"-5 Hz (in the options)\" is not usable",
            "expected a positive",
        ],
    );
}

#[test]
fn rejects_a_sample_rate_too_low_saying_why() {
    let options = ReadOptions {
        min_sample_rate_hz: Some(2200.0),
        min_sample_rate_reason: Some("the 90 % piston-frequency filter needs it".into()),
        ..opts()
    };
    let text = format!("{GOOD_HEADER}{}", good_rows(4));
    let (m, _) = rejected(text.as_bytes(), &options);
    assert_eq!(
        m,
        "pump165.csv: sample rate 1000 Hz is too low; expected at least 2200 Hz (the 90 % piston-frequency filter needs it)"
    );
}

#[test]
fn rejects_time_that_goes_back_or_repeats() {
    let text = format!("{GOOD_HEADER}0.000,1,1,1\n0.002,1,1,1\n0.001,1,1,1\n");
    let (m, _) = rejected(text.as_bytes(), &opts());
    assert_eq!(
        m,
        "pump165.csv:4:1 (column \"t [s]\"): time goes back from 0.002 s to 0.001 s; expected strictly increasing time"
    );
    let text = format!("{GOOD_HEADER}0.000,1,1,1\n0.001,1,1,1\n0.001,1,1,1\n");
    let (m, _) = rejected(text.as_bytes(), &opts());
    contains_all(
        &m,
        &[
            "pump165.csv:4:1 (column \"t [s]\"): time 0.001 s repeats the previous row's",
            "expected strictly increasing time",
            "time_column",
        ],
    );
}

#[test]
fn rejects_a_gap_of_dropped_samples() {
    let mut text = String::from(GOOD_HEADER);
    for i in (0..10).chain(15..20) {
        text.push_str(&format!("{},1,1,1\n", i as f64 * 0.001));
    }
    let (m, _) = rejected(text.as_bytes(), &opts());
    assert_eq!(
        m,
        "pump165.csv:12:1 (column \"t [s]\"): a gap of 0.006 s before this row, 6 sample intervals of 0.001 s: samples were dropped; expected uniform sampling (no step longer than 2 intervals)"
    );
    // Blank lines in between do not shift the line named.
    let spaced = text.replacen("0.002,", "\n\n0.002,", 1);
    let (m, _) = rejected(spaced.as_bytes(), &opts());
    assert!(m.starts_with("pump165.csv:14:1 "), "{m}");
}

#[test]
fn rejects_too_few_samples() {
    let text = format!("{GOOD_HEADER}{}", good_rows(3));
    let (m, _) = rejected(text.as_bytes(), &ReadOptions::default());
    assert_eq!(m, "pump165.csv: 3 samples; expected at least 16");
    let (m, _) = rejected(GOOD_HEADER.as_bytes(), &opts());
    assert_eq!(m, "pump165.csv: 0 samples; expected at least 2");
    let text = format!("{GOOD_HEADER}{}", good_rows(1));
    let (m, _) = rejected(
        text.as_bytes(),
        &ReadOptions {
            min_samples: 1,
            ..opts()
        },
    );
    assert_eq!(m, "pump165.csv: 1 samples; expected at least 2");
}

#[test]
fn rejects_bad_mappings() {
    let text = format!("{GOOD_HEADER}{}", good_rows(3));
    let map = |column: ColumnRef, channel, unit, scale| ColumnMapping {
        column,
        channel,
        unit,
        scale,
    };
    let name = |s: &str| ColumnRef::Name(s.into());
    let volts = Some(LinearScale {
        raw_lo: 0.0,
        raw_hi: 5.0,
        value_lo: 0.0,
        value_hi: 5000.0,
    });
    let cases: Vec<(Vec<ColumnMapping>, &str)> = vec![
        (
            vec![map(name("Pressure 1"), Channel::Ps, None, None)],
            "pump165.csv: bad mapping: no column named \"Pressure 1\"; expected one of \"t [s]\", \"Ps [psi]\", \"Pcp [psi]\", \"phi [deg]\"",
        ),
        (
            vec![map(ColumnRef::Index(4), Channel::Ps, None, None)],
            "pump165.csv: bad mapping: column index 4 (0-based) is past the last column; the file has 4",
        ),
        (
            vec![
                map(ColumnRef::Index(1), Channel::Ps, None, None),
                map(name("ps [PSI]"), Channel::Pcp, None, None),
            ],
            "pump165.csv: bad mapping: column 2 \"Ps [psi]\" is mapped twice; expected one mapping per column",
        ),
        (
            vec![
                map(ColumnRef::Index(1), Channel::Ps, None, None),
                map(ColumnRef::Index(2), Channel::Ps, None, None),
            ],
            "pump165.csv: bad mapping: pump pressure Ps is mapped twice (column 2 \"Ps [psi]\" and column 3 \"Pcp [psi]\"); expected one",
        ),
        (
            vec![map(
                ColumnRef::Index(1),
                Channel::Ps,
                Some(Unit::Psi),
                Some(LinearScale {
                    raw_lo: 1.0,
                    raw_hi: 1.0,
                    value_lo: 0.0,
                    value_hi: 5.0,
                }),
            )],
            "pump165.csv: bad mapping: the linear scale 1..1 → 0..5 is not usable; expected finite values and raw_lo ≠ raw_hi",
        ),
        (
            vec![map(
                ColumnRef::Index(1),
                Channel::Ps,
                Some(Unit::Volt),
                volts,
            )],
            "pump165.csv:1:2 (column \"Ps [psi]\"): bad mapping: a linear scale needs the unit of the values it gives (e.g. \"psi\" for a 0–5 V = 0–5000 psi transducer); set unit in the mapping",
        ),
        (
            vec![map(
                ColumnRef::Index(3),
                Channel::Phi,
                Some(Unit::Bar),
                None,
            )],
            "pump165.csv:1:4 (column \"phi [deg]\"): bar is a pressure unit, but swash angle phi is an angle; expected one of rad, deg (°)",
        ),
    ];
    for (mapping, want) in cases {
        let options = ReadOptions { mapping, ..opts() };
        let (m, _) = rejected(text.as_bytes(), &options);
        assert_eq!(m, want);
    }
    let dup = "t [s],Ps [psi],Ps [psi],Pcp [psi],phi [deg]\n0,1,1,1,1\n1,1,1,1,1\n";
    let options = ReadOptions {
        mapping: vec![map(name("Ps [psi]"), Channel::Ps, None, None)],
        ..opts()
    };
    let (m, k) = rejected(dup.as_bytes(), &options);
    assert!(matches!(
        k,
        LogErrorKind::BadMapping(p) if matches!(*p, MappingProblem::ColumnNameNotUnique { .. })
    ));
    contains_all(
        &m,
        &["\"Ps [psi]\" names more than one column; map it by index"],
    );
    let options = ReadOptions {
        time_column: TimeColumn::Column {
            column: ColumnRef::Index(1),
            unit: None,
        },
        mapping: vec![map(ColumnRef::Index(1), Channel::Ps, None, None)],
        ..opts()
    };
    let (m, _) = rejected(text.as_bytes(), &options);
    contains_all(&m, &["bad mapping: column 2 \"Ps [psi]\" is mapped twice"]);
}

// ---------------------------------------------------------------------------------------------
// Files without a header: read when the mapping names every required column by index.

/// Ps, Pcp, phi by index (columns 1, 2, 3) with units.
fn by_index() -> Vec<ColumnMapping> {
    let map = |i, channel, unit| ColumnMapping {
        column: ColumnRef::Index(i),
        channel,
        unit: Some(unit),
        scale: None,
    };
    vec![
        map(1, Channel::Ps, Unit::Psi),
        map(2, Channel::Pcp, Unit::Bar),
        map(3, Channel::Phi, Unit::Deg),
    ]
}

#[test]
fn a_file_without_a_header_is_read_by_index_with_the_preamble_rate() {
    let text = format!(
        "Serial: 165\nSample rate: 2000 Hz\nOperator,J. Smith\n\n{}",
        rows(6, 0.001, ',', false)
    );
    let options = ReadOptions {
        mapping: by_index(),
        ..opts()
    };
    let log = ok(&text, &options);
    assert!(log.dialect.headerless);
    assert_eq!(log.dialect.header_line, 5, "the first data row");
    assert_eq!(log.dialect.preamble_lines, 4);
    assert_eq!(log.len(), 6);
    assert_eq!(log.sample_rate_hz, 2000.0);
    assert_eq!(log.metadata_value("operator"), Some("J. Smith"));
    assert_eq!(log.get(Channel::Ps).unwrap()[0], 1000.0 * PSI_PA);
    assert_eq!(log.get(Channel::Pcp).unwrap()[1], 900.5e5);
    assert!(close(
        log.get(Channel::Phi).unwrap()[2],
        14.98 * PI / 180.0,
        1e-15
    ));
    let ps = log.channel(Channel::Ps).unwrap();
    assert_eq!((ps.column, ps.header.as_str()), (1, "column 2"));
    assert!(log.warnings.is_empty(), "{:?}", log.warnings);
    // Column 0 (time) is not read: no time column was named, so the rate is the preamble's.
    assert_eq!(log.start_time_s, 0.0);
}

#[test]
fn a_file_without_a_header_takes_its_time_column_by_index() {
    // Semicolons, decimal commas, a trailing delimiter, CRLF; time in ms in column 0.
    let text = rows(8, 0.5, ';', true).replace('\n', ";\r\n");
    let options = ReadOptions {
        mapping: by_index(),
        time_column: TimeColumn::Column {
            column: ColumnRef::Index(0),
            unit: Some(Unit::Milliseconds),
        },
        ..opts()
    };
    let log = ok(&text, &options);
    assert!(log.dialect.headerless && log.dialect.decimal_comma);
    assert_eq!(log.dialect.delimiter, b';');
    assert_eq!(log.dialect.header_line, 1);
    assert!(close(log.sample_rate_hz, 2000.0, 1e-12));
    assert_eq!(log.get(Channel::Pcp).unwrap()[3], 901.5e5);
    // Without a unit the time column is seconds, with the warning a headed file gets.
    let options = ReadOptions {
        time_column: TimeColumn::Column {
            column: ColumnRef::Index(0),
            unit: None,
        },
        ..options
    };
    let log = ok(&text, &options);
    assert!(close(log.sample_rate_hz, 2.0, 1e-12));
    assert_eq!(
        log.warnings,
        ["time column \"column 1\" has no unit; read as seconds"]
    );
    // No time column and no rate: the same error as for a headed file.
    let options = ReadOptions {
        mapping: by_index(),
        ..opts()
    };
    let (m, _) = rejected(text.as_bytes(), &options);
    assert_eq!(
        m,
        "pump165.csv: no time column and no sample rate; expected a time column (in a file without a header, by index: \"time_column\": {\"column\": {\"column\": 0, \"unit\": \"s\"}}), a preamble line like \"Sample rate: 10000 Hz\", or a sample rate in the options"
    );
}

#[test]
fn a_file_with_a_header_is_read_as_before_when_mapped_by_index() {
    let text = format!("{GOOD_HEADER}{}", good_rows(4));
    let options = ReadOptions {
        mapping: by_index(),
        ..opts()
    };
    let log = ok(&text, &options);
    assert!(!log.dialect.headerless);
    assert_eq!(log.channel(Channel::Ps).unwrap().header, "Ps [psi]");
    assert!(close(log.sample_rate_hz, 1000.0, 1e-9));
}

#[test]
fn rejects_a_file_without_a_header_unless_every_required_column_is_mapped_by_index() {
    let text = rows(6, 0.001, ',', false);
    // No mapping: the message says how to read it.
    let (m, k) = rejected(text.as_bytes(), &opts());
    assert_eq!(
        m,
        "pump165.csv: no header found in the first 6 lines; expected a line of column names (e.g. \"Time [s],Ps [psi],Pcp [psi],Swash [deg]\") followed by rows of numbers; a file without a header is read when the mapping names every required column by 0-based index with its unit, e.g. {\"column\": 1, \"channel\": \"ps\", \"unit\": \"bar\"}"
    );
    assert!(matches!(
        k,
        LogErrorKind::NoHeader {
            lines_scanned: 6,
            headerless: HeaderlessHint::NoIndexMapping
        }
    ));
    // A mapping by name expects a header.
    let mut named = by_index();
    for m in &mut named {
        m.column = ColumnRef::Name("Ps".into());
    }
    let options = ReadOptions {
        mapping: named,
        ..opts()
    };
    let (_, k) = rejected(text.as_bytes(), &options);
    assert!(matches!(
        k,
        LogErrorKind::NoHeader {
            headerless: HeaderlessHint::NoIndexMapping,
            ..
        }
    ));
    // A required channel not mapped.
    let options = ReadOptions {
        mapping: by_index()[..2].to_vec(),
        ..opts()
    };
    let (m, _) = rejected(text.as_bytes(), &options);
    assert_eq!(
        m,
        "pump165.csv: no header found in the first 6 lines; expected a line of column names (e.g. \"Time [s],Ps [psi],Pcp [psi],Swash [deg]\") followed by rows of numbers, or a mapping by 0-based index of every required column: swash angle phi is not mapped by index"
    );
    // Mapped, but the file is not rows of numbers either.
    let options = ReadOptions {
        mapping: by_index(),
        ..opts()
    };
    let (m, _) = rejected(
        b"This is a note, not a log.\nIt has words, only.\n",
        &options,
    );
    assert_eq!(
        m,
        "pump165.csv: no header, and no rows of numbers for the mapping by index, in the first 2 lines; expected rows of numbers (or date-time stamps) of one width, after an optional preamble of key/values"
    );
    // A lone number before the rows is not skipped over.
    let (m, _) = rejected(format!("165\n{text}").as_bytes(), &options);
    assert!(m.contains("no rows of numbers"), "{m}");
}

#[test]
fn rejects_a_column_of_a_file_without_a_header_mapped_without_a_unit_or_past_the_end() {
    let text = format!("Sample rate: 1000 Hz\n{}", rows(4, 0.001, ',', false));
    let mut mapping = by_index();
    mapping[1].unit = None;
    let options = ReadOptions { mapping, ..opts() };
    let (m, _) = rejected(text.as_bytes(), &options);
    assert_eq!(
        m,
        "pump165.csv:2:3 (column \"column 3\"): no unit for control-piston pressure Pcp: the file has no header, so give it in the mapping (e.g. \"unit\": \"bar\")"
    );
    let mut mapping = by_index();
    mapping[2].column = ColumnRef::Index(4);
    let options = ReadOptions { mapping, ..opts() };
    let (m, _) = rejected(text.as_bytes(), &options);
    assert_eq!(
        m,
        "pump165.csv: bad mapping: column index 4 (0-based) is past the last column; the file has 4"
    );
    // Too wide, counted on the first row.
    let options = ReadOptions {
        mapping: by_index(),
        limits: Limits {
            max_columns: 3,
            ..Limits::default()
        },
        ..opts()
    };
    let (m, _) = rejected(text.as_bytes(), &options);
    assert_eq!(
        m,
        "pump165.csv:2: the first row has 4 columns, more than the limit of 3"
    );
    // A ragged row names its line.
    let options = ReadOptions {
        mapping: by_index(),
        ..opts()
    };
    let (m, _) = rejected(format!("{text}1,2,3\n").as_bytes(), &options);
    assert_eq!(
        m,
        "pump165.csv:6: expected 4 fields like the header, found 3"
    );
}

// ---------------------------------------------------------------------------------------------
// Date-time stamps in the time column: seconds since the first stamp.

/// `n` rows of stamps `stamp(µs since the first)` every `step_us`, with Ps = µs since the first
/// (in bar), Pcp = 2 bar, phi = 3 deg.
fn stamped(
    header: &str,
    n: i64,
    step_us: i64,
    delim: &str,
    stamp: impl Fn(i64) -> String,
) -> String {
    let mut s = format!("{header}{delim}Ps [bar]{delim}Pcp [bar]{delim}phi [deg]\n");
    for i in 0..n {
        let us = i * step_us;
        s.push_str(&format!("{}{delim}{us}{delim}2{delim}3\n", stamp(us)));
    }
    s
}

/// A stamp for µs since the first.
type Stamper = Box<dyn Fn(i64) -> String>;

/// Hours, minutes, seconds and microseconds of `us` after `start_s` into a day.
fn clock(start_s: i64, us: i64) -> (i64, i64, i64, i64) {
    let total = start_s * 1_000_000 + us;
    let (s, frac) = (total.div_euclid(1_000_000), total.rem_euclid(1_000_000));
    ((s / 3600) % 24, (s / 60) % 60, s % 60, frac)
}

#[test]
fn date_time_stamps_of_each_shape_are_seconds_since_the_first() {
    // 20 kHz: a step of 50 µs, so a stamp 0.5 µs off its place would be 1 % jitter (a warning).
    let at = 18 * 3600;
    let cases: Vec<(&str, &str, Stamper, &str)> = vec![
        (
            "Timestamp",
            ",",
            Box::new(move |us| {
                let (h, m, s, f) = clock(at, us);
                format!("2026-12-13 {h:02}:{m:02}:{s:02}.{f:06}")
            }),
            "2026-12-13 18:00:00.000000",
        ),
        (
            "Date/Time",
            ",",
            Box::new(move |us| {
                let (h, m, s, f) = clock(at, us);
                format!("2026-12-13T{h:02}:{m:02}:{s:02}.{f:06}Z")
            }),
            "2026-12-13T18:00:00.000000Z",
        ),
        (
            "Zeit",
            ";",
            Box::new(move |us| {
                let (h, m, s, f) = clock(at, us);
                format!("13.12.2026 {h:02}:{m:02}:{s:02},{f:06}")
            }),
            "13.12.2026 18:00:00,000000",
        ),
        (
            "Time",
            "\t",
            Box::new(move |us| {
                let (h, m, s, f) = clock(at, us);
                format!("{h:02}:{m:02}:{s:02}.{f:06}")
            }),
            "18:00:00.000000",
        ),
        (
            "DateTime",
            ",",
            Box::new(move |us| {
                let (h, m, s, f) = clock(at, us);
                format!("12/13/2026 {}:{m:02}:{s:02}.{f:06} PM", h - 12)
            }),
            "12/13/2026 6:00:00.000000 PM",
        ),
    ];
    for (header, delim, stamp, first) in cases {
        let text = stamped(header, 400, 50, delim, stamp);
        let log = ok(&text, &opts());
        assert!(
            close(log.sample_rate_hz, 20_000.0, 1e-9),
            "{header}: {}",
            log.sample_rate_hz
        );
        assert_eq!(log.len(), 400, "{header}");
        assert_eq!(log.start_time_s, 0.0, "{header}");
        assert_eq!(log.start_stamp.as_deref(), Some(first), "{header}");
        assert!(log.warnings.is_empty(), "{header}: {:?}", log.warnings);
        assert_eq!(log.get(Channel::Ps).unwrap()[399], 399.0 * 50.0 * 1e5);
    }
}

#[test]
fn irregular_stamps_are_converted_to_the_microsecond() {
    // Steps of 180–220 µs, drifting, through midnight (time of day only) and through a change
    // of date: resampled onto the median step, Ps (= µs since the first stamp, in bar) is linear
    // in time, so each resampled value is the grid time exactly when every stamp was converted
    // to the microsecond.
    let start = 23 * 3600 + 59 * 60 + 59;
    let mut offsets = vec![0i64];
    for i in 0..300 {
        let step = if i % 2 == 0 { 180 } else { 220 } + if i < 150 { 7 } else { -7 };
        offsets.push(offsets[i] + step);
    }
    let formats: [(&str, Stamper); 2] = [
        (
            "Time",
            Box::new(move |us| {
                let (h, m, s, f) = clock(start, us);
                format!("{h:02}:{m:02}:{s:02}.{f:06}")
            }),
        ),
        (
            "Timestamp",
            Box::new(move |us| {
                let (h, m, s, f) = clock(start, us);
                let day = if h == 23 { "2026-12-31" } else { "2027-01-01" };
                format!("{day} {h:02}:{m:02}:{s:02}.{f:06}")
            }),
        ),
    ];
    for (header, stamp) in formats {
        let mut text = format!("{header},Ps [bar],Pcp [bar],phi [deg]\n");
        for us in &offsets {
            text.push_str(&format!("{},{us},2,3\n", stamp(*us)));
        }
        let log = ok(&text, &opts());
        assert!(
            log.warnings.iter().any(|w| w.contains("resampled")),
            "{header}: {:?}",
            log.warnings
        );
        let dt_us = 1e6 / log.sample_rate_hz;
        assert!(close(dt_us, 200.0, 0.1), "{header}: {dt_us}");
        for (k, v) in log.get(Channel::Ps).unwrap().iter().enumerate() {
            let want_us = k as f64 * dt_us;
            assert!(
                (v / 1e5 - want_us).abs() < 1e-6,
                "{header} sample {k}: {} µs vs {want_us} µs",
                v / 1e5
            );
        }
    }
}

#[test]
fn a_time_of_day_through_midnight_and_stamps_with_too_few_digits() {
    let start = 23 * 3600 + 59 * 60 + 59;
    let text = stamped("Time", 40, 100_000, ",", |us| {
        let (h, m, s, f) = clock(start, us);
        format!("{h:02}:{m:02}:{s:02}.{:01}", f / 100_000)
    });
    assert!(text.contains("\n23:59:59.9,") && text.contains("\n00:00:00.0,"));
    let log = ok(&text, &opts());
    assert!(
        close(log.sample_rate_hz, 10.0, 1e-9),
        "{}",
        log.sample_rate_hz
    );
    assert_eq!(log.get(Channel::Ps).unwrap()[39], 3.9e6 * 1e5);
    assert!(log.warnings.is_empty(), "{:?}", log.warnings);
    // 3 kHz stamped to 0.1 ms: within half a step of the grid, kept with the warning.
    let mut text = String::from("Timestamp;Ps [bar];Pcp [bar];phi [deg]\n");
    for i in 0..300 {
        let tenths = (f64::from(i) * 10.0 / 3.0).round() as i64;
        text.push_str(&format!(
            "13.12.2026 18:00:{:02},{:04};{i};1;1\n",
            tenths / 10_000,
            tenths % 10_000
        ));
    }
    let log = ok(&text, &opts());
    assert!(
        close(log.sample_rate_hz, 3000.0, 2e-3),
        "{}",
        log.sample_rate_hz
    );
    assert!(
        log.warnings.iter().any(|w| w.contains("samples kept")),
        "{:?}",
        log.warnings
    );
}

#[test]
fn slash_dates_are_read_in_the_order_the_values_or_the_options_give() {
    // A day over 12 after midnight decides day/month/year.
    let text = "Time,Ps [bar],Pcp [bar],phi [deg]\n12/12/2026 23:59:59.5,1,2,3\n\
                13/12/2026 00:00:00.0,1,2,3\n13/12/2026 00:00:00.5,1,2,3\n";
    let log = ok(text, &opts());
    assert!(close(log.sample_rate_hz, 2.0, 1e-12));
    // One date with equal parts reads the same either way.
    let text =
        "Time,Ps [bar],Pcp [bar],phi [deg]\n05/05/2026 10:00:00,1,2,3\n05/05/2026 10:00:01,1,2,3\n";
    assert!(close(ok(text, &opts()).sample_rate_hz, 1.0, 1e-12));
    // Undecided: rejected, unless the options say the order.
    let text =
        "Time,Ps [bar],Pcp [bar],phi [deg]\n03/04/2026 23:59:59,1,2,3\n04/04/2026 00:00:00,1,2,3\n";
    let (m, _) = rejected(text.as_bytes(), &opts());
    assert_eq!(
        m,
        "pump165.csv:3:1 (column \"Time\"): the day/month order of \"04/04/2026 00:00:00\" is ambiguous (4 April 2026 or April 4, 2026): the date changes here before a day over 12 decided the order; expected date_order \"dmy\" or \"mdy\" in the options"
    );
    let dmy = ReadOptions {
        date_order: Some(DateOrder::Dmy),
        ..opts()
    };
    assert!(
        close(ok(text, &dmy).sample_rate_hz, 1.0, 1e-12),
        "3 → 4 April"
    );
    let mdy = ReadOptions {
        date_order: Some(DateOrder::Mdy),
        ..opts()
    };
    let longer = format!("{text}04/04/2026 00:00:01,1,2,3\n04/04/2026 00:00:02,1,2,3\n");
    let (m, _) = rejected(longer.as_bytes(), &mdy);
    assert!(
        m.starts_with("pump165.csv:3:1 (column \"Time\"): a gap of 2592001 s"),
        "March 4 → April 4 is a month: {m}"
    );
    let text =
        "Time,Ps [bar],Pcp [bar],phi [deg]\n03/04/2026 10:00:00,1,2,3\n03/04/2026 10:00:01,1,2,3\n";
    let (m, k) = rejected(text.as_bytes(), &opts());
    assert_eq!(
        m,
        "pump165.csv:2:1 (column \"Time\"): the day/month order of \"03/04/2026 10:00:00\" is ambiguous (3 April 2026 or March 4, 2026): no date in the column has a day over 12 to decide it; expected date_order \"dmy\" or \"mdy\" in the options"
    );
    assert!(matches!(
        k,
        LogErrorKind::BadStamp(p)
            if matches!(*p, StampProblem::AmbiguousDateOrder { at_change: false, .. })
    ));
    assert_eq!(ok(text, &mdy).len(), 2);
}

#[test]
fn rejects_a_stamp_that_goes_back_or_repeats() {
    let text = "Timestamp,Ps [bar],Pcp [bar],phi [deg]\n2026-12-13 18:00:00.125,1,2,3\n\
                2026-12-13 18:00:00.250,1,2,3\n2026-12-13 18:00:00.125,1,2,3\n";
    let (m, k) = rejected(text.as_bytes(), &opts());
    assert_eq!(
        m,
        "pump165.csv:4:1 (column \"Timestamp\"): time goes back from \"2026-12-13 18:00:00.250\" to \"2026-12-13 18:00:00.125\" (0.125 s to 0 s after the first stamp); expected strictly increasing time"
    );
    assert!(matches!(k, LogErrorKind::TimeNotIncreasing { .. }));
    // A day earlier is going back too.
    let back = text.replacen(
        "13 18:00:00.125,1,2,3\n2026-12-13 18:00:00.250",
        "13 18:00:00.125,1,2,3\n2026-12-12 18:00:00.250",
        1,
    );
    let (m, _) = rejected(back.as_bytes(), &opts());
    assert!(
        m.starts_with("pump165.csv:3:1 (column \"Timestamp\"): time goes back from \"2026-12-13 18:00:00.125\" to \"2026-12-12 18:00:00.250\" (0 s to -86399.9 s"),
        "{m}"
    );
    let text = "Time,Ps [bar],Pcp [bar],phi [deg]\n18:00:00.125,1,2,3\n18:00:00.125,1,2,3\n";
    let (m, _) = rejected(text.as_bytes(), &opts());
    assert_eq!(
        m,
        "pump165.csv:3:1 (column \"Time\"): stamp \"18:00:00.125\" repeats the previous row's; expected strictly increasing time (printed with too few digits? set time_column to \"ignore\" and give the sample rate)"
    );
    // A gap of dropped samples, named as for numeric time.
    let text: String = stamped("Time", 12, 1000, ",", |us| format!("18:00:00.{us:06}"))
        .lines()
        .filter(|l| !l.starts_with("18:00:00.00500") && !l.starts_with("18:00:00.00600"))
        .map(|l| format!("{l}\n"))
        .collect();
    let (m, _) = rejected(text.as_bytes(), &opts());
    assert_eq!(
        m,
        "pump165.csv:7:1 (column \"Time\"): a gap of 0.003 s before this row, 3 sample intervals of 0.001 s: samples were dropped; expected uniform sampling (no step longer than 2 intervals)"
    );
}

#[test]
fn rejects_mixed_and_impossible_stamps() {
    let head = "Timestamp;Ps [bar];Pcp [bar];phi [deg]\n";
    let text = format!(
        "{head}13.12.2026 18:00:00,125;1;2;3\n13.12.2026 18:00:00,250;1;2;3\n2026-12-13 18:00:00.375;1;2;3\n"
    );
    let (m, k) = rejected(text.as_bytes(), &opts());
    assert_eq!(
        m,
        "pump165.csv:4:1 (column \"Timestamp\"): expected a date-time stamp of the column's format DD.MM.YYYY hh:mm:ss[,fff] (like \"13.12.2026 18:00:00,125\" on line 2), found \"2026-12-13 18:00:00.375\""
    );
    assert!(matches!(
        k,
        LogErrorKind::BadStamp(p) if matches!(*p, StampProblem::Mismatch { first_line: 2, .. })
    ));
    let text = format!("{head}13.12.2026 18:00:00,125;1;2;3\n13.12.2026 18:00:00.250;1;2;3\n");
    let (m, _) = rejected(text.as_bytes(), &opts());
    assert!(m.starts_with("pump165.csv:3:1 (column \"Timestamp\"): expected a date-time stamp of the column's format DD.MM.YYYY hh:mm:ss[,fff]"), "{m}");
    let text = format!("{head}28.02.2026 23:59:59,5;1;2;3\n29.02.2026 00:00:00,0;1;2;3\n");
    let (m, _) = rejected(text.as_bytes(), &opts());
    assert_eq!(
        m,
        "pump165.csv:3:1 (column \"Timestamp\"): \"29.02.2026 00:00:00,0\" is not a valid date-time (no day 29 in February 2026); expected a calendar date and a time of day from 00:00:00 to 23:59:59"
    );
    let text = format!("{head}12:00:00;1;2;3\n12:61:00;1;2;3\n");
    let (m, _) = rejected(text.as_bytes(), &opts());
    assert!(
        m.contains("\"12:61:00\" is not a valid date-time (minute 61)"),
        "{m}"
    );
    // A time column whose first value is neither a number nor a stamp.
    let text = "Time,Ps [bar],Pcp [bar],phi [deg]\n18:00,1,2,3\n18:01,1,2,3\n";
    let (m, _) = rejected(text.as_bytes(), &opts());
    assert_eq!(
        m,
        "pump165.csv:2:1 (column \"Time\"): expected a time: a number, or a date-time stamp such as \"2026-12-13 18:00:00.125\", \"13.12.2026 18:00:00,125\" or \"18:00:00.125\"; found \"18:00\""
    );
}

#[test]
fn stamps_in_a_column_named_by_the_options_or_in_a_file_without_a_header() {
    // The header's unit does not apply to stamps; the option's neither.
    let text = stamped("Time (UTC)", 5, 1000, ",", |us| {
        format!("2026-12-13T18:00:00.{us:06}Z")
    });
    assert!(close(ok(&text, &opts()).sample_rate_hz, 1000.0, 1e-9));
    let text = stamped("Clock", 5, 1000, ",", |us| format!("18:00:00.{us:06}"));
    let options = ReadOptions {
        time_column: TimeColumn::Column {
            column: ColumnRef::Name("Clock".into()),
            unit: Some(Unit::Seconds),
        },
        ..opts()
    };
    assert!(close(ok(&text, &options).sample_rate_hz, 1000.0, 1e-9));
    // Without a header: the stamp column by index, without a unit.
    let body: String = text.lines().skip(1).map(|l| format!("{l}\n")).collect();
    let mut mapping = by_index();
    mapping[0].unit = Some(Unit::Bar);
    let options = ReadOptions {
        mapping,
        time_column: TimeColumn::Column {
            column: ColumnRef::Index(0),
            unit: None,
        },
        ..opts()
    };
    let log = ok(&format!("Pump: 165\n{body}"), &options);
    assert!(log.dialect.headerless);
    assert!(close(log.sample_rate_hz, 1000.0, 1e-9));
    assert_eq!(log.start_stamp.as_deref(), Some("18:00:00.000000"));
    assert_eq!(log.get(Channel::Ps).unwrap()[4], 4000e5);
    assert!(log.warnings.is_empty(), "{:?}", log.warnings);
    // `ignore` still ignores it.
    let options = ReadOptions {
        time_column: TimeColumn::Ignore,
        sample_rate_hz: Some(500.0),
        ..opts()
    };
    assert_eq!(ok(&text, &options).sample_rate_hz, 500.0);
}

// ---------------------------------------------------------------------------------------------
// Serialisation

#[test]
fn options_and_logs_round_trip_through_json() {
    let text = format!("{GOOD_HEADER}{}", good_rows(4));
    let log = ok(&text, &opts());
    let json = serde_json::to_string(&log).unwrap();
    let back: Log = serde_json::from_str(&json).unwrap();
    assert_eq!(back, log);
    let options = ReadOptions {
        mapping: vec![ColumnMapping {
            column: ColumnRef::Index(1),
            channel: Channel::CaseDrainFlow,
            unit: Some(Unit::LPerMin),
            scale: None,
        }],
        time_column: TimeColumn::Ignore,
        ..ReadOptions::for_leakage_fit()
    };
    let json = serde_json::to_string(&options).unwrap();
    assert_eq!(serde_json::from_str::<ReadOptions>(&json).unwrap(), options);
    let named: ReadOptions =
        serde_json::from_str(r#"{"time_column": {"column": {"column": "stamp", "unit": "ms"}}}"#)
            .unwrap();
    assert_eq!(
        named.time_column,
        TimeColumn::Column {
            column: ColumnRef::Name("stamp".into()),
            unit: Some(Unit::Milliseconds)
        }
    );
    assert!(serde_json::from_str::<ReadOptions>(r#"{"sample_rate": 5}"#).is_err());
}

/// The JSON example in docs/logs.md is valid ReadOptions.
#[test]
fn the_documented_options_example_parses() {
    let doc = include_str!("../../docs/logs.md");
    let start = doc.find("```json\n").expect("a json block in docs/logs.md") + 8;
    let end = start + doc[start..].find("```").unwrap();
    let options: ReadOptions = serde_json::from_str(&doc[start..end]).unwrap();
    assert_eq!(options.mapping.len(), 2);
    assert!(options.mapping[0].scale.is_some());
}

/// The file without a header in docs/logs.md reads with the options given beside it.
#[test]
fn the_documented_headerless_example_reads() {
    let doc = include_str!("../../docs/logs.md");
    let section = &doc[doc.find("### Files without a header").unwrap()..];
    let block = |fence: &str| {
        let start = section.find(fence).unwrap() + fence.len();
        &section[start..start + section[start..].find("```").unwrap()]
    };
    let options: ReadOptions = serde_json::from_str(block("```json\n")).unwrap();
    let options = ReadOptions {
        min_samples: 2,
        ..options
    };
    let log = ok(block("```text\n"), &options);
    assert!(log.dialect.headerless);
    assert!(close(log.sample_rate_hz, 10_000.0, 1e-9));
    assert_eq!(log.metadata_value("Serial"), Some("165"));
    assert_eq!(log.get(Channel::Ps).unwrap()[1], 2512.9 * PSI_PA);
    let date_order: ReadOptions = serde_json::from_str(r#"{"date_order": "mdy"}"#).unwrap();
    assert_eq!(date_order.date_order, Some(DateOrder::Mdy));
    assert!(serde_json::from_str::<ReadOptions>(r#"{"date_order": "ymd"}"#).is_err());
}

// ---------------------------------------------------------------------------------------------
// Speed (not timed in CI): `cargo test --release -p pumpwatch-core --test log_reader -- --ignored --nocapture`

#[test]
#[ignore]
fn parse_speed_of_a_60_s_10_khz_log() {
    let mut text = String::with_capacity(25 << 20);
    text.push_str("Time [s],Ps [psi],Pcp [psi],Swash [deg]\n");
    for i in 0..600_000u32 {
        let t = f64::from(i) * 1e-4;
        let w = (t * 2.0 * PI * 261.0).sin();
        text.push_str(&format!(
            "{t:.4},{:.2},{:.2},{:.4}\n",
            2512.0 + 40.0 * w,
            2301.0 + 25.0 * w,
            12.3456 - 0.2 * w
        ));
    }
    let bytes = text.into_bytes();
    let rss = |field: &str| -> Option<usize> {
        let status = std::fs::read_to_string("/proc/self/status").ok()?;
        let line = status.lines().find(|l| l.starts_with(field))?;
        line.split_whitespace().nth(1)?.parse().ok()
    };
    // Reset the peak (Linux: "5" into clear_refs), so VmHWM measures the parse alone.
    let _ = std::fs::write("/proc/self/clear_refs", "5");
    let before = rss("VmRSS:");
    let log = read_log("speed.csv", &bytes, &ReadOptions::default()).unwrap();
    let peak = rss("VmHWM:");
    assert_eq!(log.len(), 600_000);
    drop(log);
    let mut best = f64::INFINITY;
    let mut rows = 0;
    for _ in 0..5 {
        let start = std::time::Instant::now();
        let log = read_log("speed.csv", &bytes, &ReadOptions::default()).unwrap();
        best = best.min(start.elapsed().as_secs_f64());
        rows = log.len();
    }
    println!(
        "{} MB, {} rows: best of 5 {:.1} ms ({:.0} MB/s)",
        bytes.len() / 1_000_000,
        rows,
        best * 1e3,
        bytes.len() as f64 / best / 1e6
    );
    if let (Some(b), Some(p)) = (before, peak) {
        println!(
            "peak RSS above the input: {:.1} MB (the channels hold {:.1} MB)",
            (p.saturating_sub(b)) as f64 / 1024.0,
            (4 * 8 * 600_000) as f64 / 1e6
        );
    }
    // The same log with ISO date-time stamps (`2026-12-13 18:00:00.0001`) for the time.
    let text = String::from_utf8(bytes).unwrap();
    let mut stamped = String::with_capacity(text.len() * 3 / 2);
    stamped.push_str("Timestamp,Ps [psi],Pcp [psi],Swash [deg]\n");
    for (i, line) in text.lines().skip(1).enumerate() {
        let tenths_ms = i as u64;
        let s = 64_800 + tenths_ms / 10_000;
        let rest = line.split_once(',').map_or("", |(_, r)| r);
        stamped.push_str(&format!(
            "2026-12-13 {:02}:{:02}:{:02}.{:04},{rest}\n",
            s / 3600,
            (s / 60) % 60,
            s % 60,
            tenths_ms % 10_000
        ));
    }
    let mut best = f64::INFINITY;
    for _ in 0..5 {
        let start = std::time::Instant::now();
        let log = read_log("speed.csv", stamped.as_bytes(), &ReadOptions::default()).unwrap();
        best = best.min(start.elapsed().as_secs_f64());
        assert!((log.sample_rate_hz - 10_000.0).abs() < 1e-6);
    }
    println!(
        "with date-time stamps: {} MB, best of 5 {:.1} ms ({:.0} MB/s)",
        stamped.len() / 1_000_000,
        best * 1e3,
        stamped.len() as f64 / best / 1e6
    );
}

#[test]
fn a_missing_channel_names_the_line_taken_as_the_header_and_why_not_the_lines_before() {
    let text =
        "Test rig 4 report\nSerial: 2\nrows;3\nZeit;Druck 1;Druck 2;Winkel\n0;1;2;3\n1;1;2;3\n";
    let (m, k) = rejected(text.as_bytes(), &opts());
    assert!(
        matches!(&k, LogErrorKind::MissingChannel { header, .. } if header.line == 4),
        "{k:?}"
    );
    contains_all(
        &m,
        &[
            "pump165.csv:4: no column for pump pressure Ps",
            "(line 4 was taken as the header: the first line of names followed by rows of numbers as wide as it; before it, ",
            "line 1 \"Test rig 4 report\" is followed by line 2 of names, not by rows of numbers",
            "line 2 \"Serial: 2\" has 1 field, and line 3 after it has 2 fields",
            "line 3 \"rows;3\" is not mostly names (1 of its 2 fields are numbers or dates)",
        ],
    );
    // A numbers-first line before the header says so.
    let text = "12;13\nt [s];Spare\n0;1\n1;1\n";
    let (m, _) = rejected(text.as_bytes(), &any());
    assert!(
        m.contains("line 1 \"12;13\" is not mostly names (2 of its 2 fields are numbers"),
        "{m}"
    );
}

/// The reader's short way for plain rows (straight from the line, no csv crate) gives what the
/// csv crate and the full path give, to the bit or to the error's place, on rows that are plain
/// and on every kind that is not, between plain rows.
#[test]
fn the_short_way_reads_as_the_csv_crate() {
    use pumpwatch_log::read_log_csv_only;
    let plain = |i: usize, delim: char, comma: bool| {
        let t = format!("{:.4}", i as f64 * 0.001);
        let ps = format!("{:.2}", 3000.0 + (i % 7) as f64 * 12.5);
        let pcp = format!("{:.3}", 1000.0 - (i % 5) as f64 * 0.125);
        let phi = format!("{:.5}", 15.0 + (i % 3) as f64 * 0.01);
        let fields = [t, ps, pcp, phi];
        let fields: Vec<String> = fields
            .iter()
            .map(|f| {
                if comma {
                    f.replace('.', ",")
                } else {
                    f.clone()
                }
            })
            .collect();
        fields.join(&delim.to_string())
    };
    // Rows put at row 20 of 40 plain ones (some are refused, some read, some begin a block).
    let odd: &[&str] = &[
        "\"0.0200\",\"3000.00\",\"1000.000\",\"15.00000\"",
        "0.0200, 3000.00 ,1000.000,15.00000",
        "0.0200,3.0e3,1000.000,15.00000",
        "0.0200,3000.00,1000.000,15.00000,",
        "0.0200,3000.00,1000.000,15.00000,,",
        "0.0200,3000.00,1000.000",
        "0.0200,3000.00,1000.000,15.00000,7",
        "0.0200,abc,1000.000,15.00000",
        "0.0200,NaN,1000.000,15.00000",
        "0.0200,inf,1000.000,15.00000",
        "0.0190,3000.00,1000.000,15.00000",
        "0.0000,3000.00,1000.000,15.00000",
        "Mean,3000.00,1000.000,15.00000",
        "",
        "   ",
        "\r",
        "0.0200,30\"00.00,1000.000,15.00000",
        "0.0200,3000.00,1000.000,1234567890123456789",
        "0.0200,-3000.00,+1000.000,.5",
        "0.0200,3000.,1000.000,15.00000",
        "0.0200,3000.00,1000.000,15.00000\r",
        "Time [s],Ps [psi],Pcp [psi],Swash angle [deg]",
        "0.02000000000000000000000001,3000.00,1000.000,15.00000",
    ];
    let header = ["Time [s]", "Ps [psi]", "Pcp [psi]", "Swash angle [deg]"];
    let mut files = 0;
    for (delim, comma) in [
        (',', false),
        (';', true),
        (';', false),
        ('\t', false),
        ('\t', true),
    ] {
        for ending in ["\n", "\r\n", "\r"] {
            for row in odd {
                let mut row = row.replace(',', &delim.to_string());
                if comma {
                    // A decimal comma in the numbers of this row too.
                    row = row.replace('.', ",");
                }
                let mut text = format!("# rig\n{}{ending}", header.join(&delim.to_string()));
                for i in 0..40 {
                    if i == 20 {
                        text += &row;
                        text += ending;
                    }
                    let i = if i >= 20 { i + 1 } else { i };
                    text += &plain(i, delim, comma);
                    text += ending;
                }
                let options = ReadOptions {
                    min_samples: 2,
                    block: Some(1),
                    ..ReadOptions::default()
                };
                for text in [text.clone(), text.trim_end().to_owned()] {
                    let a = read_log("t.csv", text.as_bytes(), &options);
                    let b = read_log_csv_only("t.csv", text.as_bytes(), &options);
                    assert_eq!(
                        format!("{a:?}"),
                        format!("{b:?}"),
                        "{delim:?} {comma} {ending:?} {row:?}"
                    );
                    files += 1;
                }
            }
        }
    }
    assert_eq!(files, 5 * 3 * odd.len() * 2);
}

/// A bad value after many plain rows: the error names its line and column as before.
#[test]
fn a_bad_value_after_plain_rows_is_placed() {
    let mut text = String::from("Time [s],Ps [psi],Pcp [psi],Swash angle [deg]\n");
    for i in 0..1000 {
        text += &format!("{:.4},3000.00,1000.000,15.00000\n", i as f64 * 0.001);
    }
    text += "1.0000,3000.00,12x4,15.00000\n";
    for i in 1001..1010 {
        text += &format!("{:.4},3000.00,1000.000,15.00000\n", i as f64 * 0.001);
    }
    let e = read_log("rig.csv", text.as_bytes(), &opts()).unwrap_err();
    assert_eq!(e.line, Some(1002), "{e}");
    assert_eq!(e.column, Some(3), "{e}");
    assert!(e.to_string().contains("12x4"), "{e}");
}
