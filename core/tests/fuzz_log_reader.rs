//! Bounded fuzzing of the log reader and the leakage fit, on stable Rust (no cargo-fuzz).
//!
//! `corpus_files_read_as_expected` runs with the normal tests: every file of
//! `core/fuzz-corpus/log_reader/` once (`ok_*` must be read, `err_*` rejected; `*leak*` with the
//! leakage options, `*headerless*` with a mapping by index: columns 1–3 Ps, Pcp in psi and φ in
//! degrees, time in column 0).
//!
//! `fuzz_log_reader` is `#[ignore]`d: `cargo xtask fuzz [SECONDS]`, or
//! `PUMPWATCH_FUZZ_SECONDS=60 cargo test -p pumpwatch-core --test fuzz_log_reader -- --ignored --nocapture`.
//! Until the deadline it feeds `read_log` (and `fit_leakage` on what it reads) with the corpus,
//! mutations of it and random bytes, under random options with small limits. It prints its seed;
//! `PUMPWATCH_FUZZ_SEED=<seed>` replays the same inputs (`PUMPWATCH_FUZZ_ITERATIONS` bounds the
//! run). A panic or a broken invariant writes the input and options to `target/fuzz-crashes/` and
//! fails with the path.

use pumpwatch_core::leakage::{LeakageFitOptions, LeakageInput, fit_leakage};
use pumpwatch_core::log::{
    Channel, ColumnMapping, ColumnRef, DateOrder, Limits, LinearScale, Log, LogError, ReadOptions,
    TimeColumn, Unit, read_log, read_log_csv_only,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::collections::BTreeMap;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::PathBuf;
use std::time::{Duration, Instant, SystemTime};

fn corpus_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("fuzz-corpus/log_reader")
}

fn corpus() -> Vec<(String, Vec<u8>)> {
    let mut files: Vec<(String, Vec<u8>)> = std::fs::read_dir(corpus_dir())
        .expect("core/fuzz-corpus/log_reader/")
        .filter_map(|e| {
            let path = e.ok()?.path();
            let name = path.file_name()?.to_string_lossy().into_owned();
            Some((name, std::fs::read(&path).ok()?))
        })
        .collect();
    files.sort();
    files
}

/// The options a corpus file is meant for.
fn corpus_options(name: &str) -> ReadOptions {
    if name.contains("leak") {
        ReadOptions::for_leakage_fit()
    } else if name.contains("headerless") {
        let map = |i, channel, unit| ColumnMapping {
            column: ColumnRef::Index(i),
            channel,
            unit: Some(unit),
            scale: None,
        };
        ReadOptions {
            min_samples: 4,
            time_column: TimeColumn::Column {
                column: ColumnRef::Index(0),
                unit: Some(Unit::Seconds),
            },
            mapping: vec![
                map(1, Channel::Ps, Unit::Psi),
                map(2, Channel::Pcp, Unit::Psi),
                map(3, Channel::Phi, Unit::Deg),
            ],
            ..ReadOptions::default()
        }
    } else if name.contains("real_catman") || name.contains("real_punch") {
        // Real exports (log/tests/fixtures/real/), read by name as a user maps them: the
        // catman file's pressure, the testing machine's force as a stress.
        let mapping = if name.contains("catman") {
            ColumnMapping {
                column: ColumnRef::Name("Pressure CH=2".into()),
                channel: Channel::Ps,
                unit: None,
                scale: None,
            }
        } else {
            ColumnMapping {
                column: ColumnRef::Name("Kraft".into()),
                channel: Channel::Ps,
                unit: Some(Unit::KPa),
                scale: Some(pumpwatch_core::log::LinearScale {
                    raw_lo: 0.0,
                    raw_hi: 22.5,
                    value_lo: 0.0,
                    value_hi: 1000.0,
                }),
            }
        };
        ReadOptions {
            min_samples: 4,
            required: vec![Channel::Ps],
            mapping: vec![mapping],
            block: name.contains("block2").then_some(2),
            ..ReadOptions::default()
        }
    } else {
        ReadOptions {
            min_samples: 4,
            // `…_block2…`: the second block of a file of several.
            block: name.contains("block2").then_some(2),
            ..ReadOptions::default()
        }
    }
}

/// Run the reader (and the fit on success) on one input: what the reader said, or (`Err`) a
/// broken invariant.
fn check(
    bytes: &[u8],
    options: &ReadOptions,
    fit: &LeakageFitOptions,
) -> Result<Result<Log, LogError>, String> {
    let read = read_log("fuzz.csv", bytes, options);
    // The short way for plain rows reads what the csv crate and the full path read: the same
    // log to the bit, or the same error at the same place.
    let by_csv = read_log_csv_only("fuzz.csv", bytes, options);
    let (a, b) = (format!("{read:?}"), format!("{by_csv:?}"));
    if a != b {
        return Err(format!(
            "the short way and the csv crate differ:\n  short way: {}\n  csv only:  {}",
            a.chars().take(600).collect::<String>(),
            b.chars().take(600).collect::<String>()
        ));
    }
    match read {
        Ok(log) => {
            invariants(&log, options)?;
            serde_json::to_string(&log).map_err(|e| format!("log does not serialise: {e}"))?;
            if let Ok(f) = fit_leakage(&log, fit) {
                let finite = [f.r_slope_m3_s_pa, f.y_int_m3_s, f.r_squared, f.rmse_m3_s];
                if !finite.iter().all(|v| v.is_finite()) || f.levels.len() < fit.min_levels {
                    return Err(format!("leakage fit not finite or too few levels: {f:?}"));
                }
                if f.input == LeakageInput::Auto {
                    return Err("the fit reports Auto as the input it used".into());
                }
            }
            Ok(Ok(log))
        }
        Err(e) => {
            let message = e.to_string();
            if !message.starts_with("fuzz.csv") || message.len() < 12 {
                return Err(format!("message without its source: {message:?}"));
            }
            if e.line == Some(0) || e.column == Some(0) {
                return Err(format!("0 as a 1-based place: {message:?}"));
            }
            Ok(Err(e))
        }
    }
}

fn invariants(log: &Log, options: &ReadOptions) -> Result<(), String> {
    let n = log.len();
    if n < options.min_samples.max(1) {
        return Err(format!(
            "{n} samples, fewer than min_samples {}",
            options.min_samples
        ));
    }
    if !(log.sample_rate_hz.is_finite() && log.sample_rate_hz > 0.0) {
        return Err(format!("sample rate {}", log.sample_rate_hz));
    }
    if !log.start_time_s.is_finite() || !log.duration_s().is_finite() {
        return Err(format!(
            "start {} / duration {}",
            log.start_time_s,
            log.duration_s()
        ));
    }
    if log.channels.is_empty() {
        return Err("a log without channels".into());
    }
    for c in &log.channels {
        if c.values.len() != n {
            return Err(format!(
                "{:?} has {} values, the log {n}",
                c.channel,
                c.values.len()
            ));
        }
        if let Some(v) = c.values.iter().find(|v| !v.is_finite()) {
            return Err(format!("{:?} holds {v}", c.channel));
        }
    }
    for r in &options.required {
        if log.get(*r).is_none() {
            return Err(format!("required {r:?} missing from an accepted log"));
        }
    }
    if log.dialect.header_line == 0 {
        return Err("header line 0".into());
    }
    Ok(())
}

#[test]
fn corpus_files_read_as_expected() {
    let files = corpus();
    assert!(files.len() >= 15, "{} corpus files", files.len());
    for (name, bytes) in &files {
        let options = corpus_options(name);
        let got = check(bytes, &options, &LeakageFitOptions::default())
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        let fitted = match &got {
            Ok(log) if name.contains("leak") => {
                Some(fit_leakage(log, &LeakageFitOptions::default()))
            }
            _ => None,
        };
        match (name.starts_with("ok_"), got, fitted) {
            (true, Err(e), _) => panic!("{name} was rejected: {e}"),
            (true, Ok(_), Some(Err(e))) => panic!("{name}: the fit failed: {e}"),
            (true, Ok(log), fit) => {
                let json = serde_json::to_string(&log).unwrap();
                assert_eq!(serde_json::from_str::<Log>(&json).unwrap(), log, "{name}");
                if let Some(Ok(fit)) = fit {
                    assert!(fit.r_slope_m3_s_pa > 0.0, "{name}: {fit:?}");
                }
            }
            (false, Err(e), _) => println!("{name}: {e}"),
            (false, Ok(_), Some(Err(e))) => println!("{name}: the fit failed: {e}"),
            (false, Ok(log), _) => panic!("{name} was accepted: {log:?}"),
        }
    }
}

// ---------------------------------------------------------------------------------------------
// The fuzzer

const TOKENS: &[&str] = &[
    ",",
    ";",
    "\t",
    ".",
    ",",
    "\"",
    "\r",
    "\r\n",
    "\n",
    "\n\n",
    "\u{feff}",
    " ",
    "-",
    "+",
    "e",
    "E",
    "NaN",
    "nan",
    "inf",
    "-inf",
    "Infinity",
    "1e999",
    "-1e999",
    "-0",
    "0",
    "1e-320",
    "4.9e-324",
    "1.7976931348623157e308",
    "0.5",
    "3,5",
    "1.234,5",
    "\"1.5\"",
    "\"\"",
    "sep=;\n",
    "sep=\t\n",
    "[psi]",
    "(bar)",
    "[MPa]",
    "[°C]",
    "[\u{b0}F]",
    "[V]",
    "[mV]",
    "[mA]",
    "[ms]",
    "[us]",
    "[µs]",
    "deg",
    "rad",
    "L/min",
    "gpm",
    "rpm",
    "Hz",
    "K",
    "_MPa",
    "_deg",
    "_lpm",
    "[]",
    "()",
    "[",
    "Time [s]",
    "t",
    "time_ms",
    "Ps",
    "Pcp",
    "phi",
    "PL",
    "Qcd_lpm",
    "oil_temp_C",
    "n_rpm",
    "Sample rate: 10 kHz\n",
    "# rate=0 Hz\n",
    "Sampling interval: 0 ms\n",
    "rate=1e-300 Hz\n",
    "Sample rate: inf Hz\n",
    "dt=1e300\n",
    "Serial: 165\n",
    "Operator,J. Smith\n",
    "Date;2026-11-03\n",
    "# comment\n",
    "Time [s],Ps [psi],Pcp [psi],phi [deg]\n",
    "t;Ps [bar];Pcp [bar];phi [°]\n",
    "Ps [psi],Case drain flow [L/min]\n",
    "s;bar;bar;deg\n",
    "0,1,2,3\n",
    "0;1,5;2,5;3\n",
    "1e308,1e308,1e308,1e308\n",
    "-1e308,-1e308,-1e308,-1e308\n",
    "2026-12-13 18:00:00.125",
    "2026-12-13T18:00:00.125Z",
    "2026-12-13T18:00:00.125+01:00",
    "13.12.2026 18:00:00,125",
    "12/13/2026 6:00:00.125 PM",
    "03/04/2026 ",
    "29.02.2026 ",
    "23:59:59.999",
    "00:00:00.000",
    "24:00:00",
    "18:00:00.123456789",
    "18:00:00.1234567890",
    ":",
    "T",
    "Z",
    " AM",
    "-05",
    "Timestamp",
    "Date/Time",
    "Timestamp,Ps [psi],Pcp [psi],phi [deg]\n",
    "2026-12-13 18:00:00.125,1,2,3\n",
    "1,2,3,4\n",
];

fn token(rng: &mut ChaCha8Rng) -> Vec<u8> {
    match rng.random_range(0..10) {
        0 => "9".repeat(rng.random_range(20..600)).into_bytes(),
        1 => format!("0.{}1", "0".repeat(rng.random_range(20..400))).into_bytes(),
        2 => {
            // A very long line.
            let cell = ["1,", "x,", ";", "\t", "\"a\","][rng.random_range(0..5)];
            cell.repeat(rng.random_range(100..4000)).into_bytes()
        }
        3 => format!(
            "{}",
            rng.random::<f64>() * 10f64.powi(rng.random_range(-320..320))
        )
        .into_bytes(),
        _ => TOKENS[rng.random_range(0..TOKENS.len())]
            .as_bytes()
            .to_vec(),
    }
}

fn mutate(rng: &mut ChaCha8Rng, input: &mut Vec<u8>, corpus: &[(String, Vec<u8>)]) {
    let len = input.len();
    let at = |rng: &mut ChaCha8Rng, len: usize| {
        if len == 0 {
            0
        } else {
            rng.random_range(0..=len)
        }
    };
    match rng.random_range(0..11) {
        0 if len > 0 => {
            let i = rng.random_range(0..len);
            input[i] ^= 1 << rng.random_range(0..8);
        }
        1 if len > 0 => {
            let i = rng.random_range(0..len);
            input[i] = b",;\t\n\r\".0123456789-e \x00\xff\xb0"[rng.random_range(0..19)];
        }
        2 => {
            let i = at(rng, len);
            let k = rng.random_range(1..8);
            for _ in 0..k {
                input.insert(i, rng.random());
            }
        }
        3 if len > 0 => {
            let a = rng.random_range(0..len);
            let b = (a + rng.random_range(1..64)).min(len);
            input.drain(a..b);
        }
        4 if len > 0 => {
            // Duplicate a chunk somewhere (whole lines often: repeated time stamps).
            let a = rng.random_range(0..len);
            let b = (a + rng.random_range(1..256)).min(len);
            let chunk = input[a..b].to_vec();
            let i = at(rng, len);
            input.splice(i..i, chunk);
        }
        5 => {
            // Splice: this file's head, another's tail.
            let other = &corpus[rng.random_range(0..corpus.len())].1;
            let cut = at(rng, len);
            let from = at(rng, other.len());
            input.truncate(cut);
            input.extend_from_slice(&other[from.min(other.len())..]);
        }
        6 if len > 0 => {
            input.truncate(rng.random_range(0..len));
        }
        7 => {
            // Replace a digit run with another number.
            if let Some(start) = (0..len)
                .map(|_| rng.random_range(0..len.max(1)))
                .find(|&i| input.get(i).is_some_and(u8::is_ascii_digit))
            {
                let mut end = start;
                while input
                    .get(end)
                    .is_some_and(|b| b.is_ascii_digit() || *b == b'.')
                {
                    end += 1;
                }
                let t = token(rng);
                input.splice(start..end, t);
            }
        }
        8 if len > 0 => {
            // Swap two lines.
            let lines: Vec<usize> = std::iter::once(0)
                .chain(
                    input
                        .iter()
                        .enumerate()
                        .filter(|(_, b)| **b == b'\n')
                        .map(|(i, _)| i + 1),
                )
                .filter(|&i| i < len)
                .collect();
            if lines.len() >= 3 {
                let a = rng.random_range(0..lines.len() - 1);
                let (s, e) = (lines[a], lines[a + 1]);
                let line = input[s..e].to_vec();
                input.drain(s..e);
                let i = at(rng, input.len());
                input.splice(i..i, line);
            }
        }
        _ => {
            let i = at(rng, len);
            let t = token(rng);
            input.splice(i..i, t);
        }
    }
}

/// A synthetic export, valid more often than not: a random dialect, preamble, header names and
/// units (or no header), a time base that is uniform, quantised, irregular, gappy or absent, in
/// numbers or date-time stamps (near midnight now and then), and steady levels now and then (for
/// the leakage fit). Returns the text, the channels it holds and, for a file without a header,
/// the mapping by index that reads it (with the time column's index).
fn generated(rng: &mut ChaCha8Rng) -> (Vec<u8>, Vec<Channel>, Option<Headerless>) {
    let delim = [",", ";", "\t"][rng.random_range(0..3)];
    let comma = delim != "," && rng.random_bool(0.5);
    let eol = if rng.random_bool(0.3) { "\r\n" } else { "\n" };
    let mut out = String::new();
    if rng.random_bool(0.1) {
        out.push('\u{feff}');
    }
    let preamble = [
        "Serial: 165",
        "# PumpWatch virtual test rig",
        "Sample rate: 1000 Hz",
        "# rate=2 kHz",
        "Sampling interval: 0.5 ms",
        "Date;2026-11-03",
        "Operator,J. Smith",
        "Sample rate: 0 Hz",
    ];
    for _ in 0..rng.random_range(0..4) {
        out.push_str(preamble[rng.random_range(0..preamble.len())]);
        out.push_str(eol);
    }
    let headers: [(&str, Option<Channel>, Option<Unit>); 16] = [
        ("Ps [psi]", Some(Channel::Ps), Some(Unit::Psi)),
        ("Pump pressure (bar)", Some(Channel::Ps), Some(Unit::Bar)),
        ("P_s_MPa", Some(Channel::Ps), Some(Unit::MPa)),
        ("Pcp [MPa]", Some(Channel::Pcp), Some(Unit::MPa)),
        (
            "Control piston pressure (bar)",
            Some(Channel::Pcp),
            Some(Unit::Bar),
        ),
        ("swash_deg", Some(Channel::Phi), Some(Unit::Deg)),
        ("phi (rad)", Some(Channel::Phi), Some(Unit::Rad)),
        (
            "Load pressure [bar]",
            Some(Channel::LoadPressure),
            Some(Unit::Bar),
        ),
        ("Qcd_lpm", Some(Channel::CaseDrainFlow), Some(Unit::LPerMin)),
        (
            "Case drain flow [L/min]",
            Some(Channel::CaseDrainFlow),
            Some(Unit::LPerMin),
        ),
        (
            "Temperature [°C]",
            Some(Channel::Temperature),
            Some(Unit::Celsius),
        ),
        (
            "oil_temp_C",
            Some(Channel::Temperature),
            Some(Unit::Celsius),
        ),
        ("Speed [rpm]", Some(Channel::Speed), Some(Unit::Rpm)),
        ("Spare [V]", None, None),
        ("Sample", None, None),
        ("Ps", Some(Channel::Ps), None),
    ];
    let mut cols: Vec<&str> = Vec::new();
    let mut channels = Vec::new();
    let mut mapping = Vec::new();
    let time = rng.random_bool(0.8);
    // Numbers in a unit, or stamps (scale 0) of one of the shapes DAQ loggers write.
    let time_unit = [
        ("Time [s]", 1.0),
        ("time_ms", 1e3),
        ("t [us]", 1e6),
        ("t", 1.0),
        ("Timestamp", 0.0),
        ("Date/Time", 0.0),
        ("Time", 0.0),
    ][rng.random_range(0..7)];
    let stamp_style = rng.random_range(0..6);
    let midnight = rng.random_bool(0.3);
    if time {
        cols.push(time_unit.0);
    }
    for _ in 0..rng.random_range(1..6) {
        let (h, c, unit) = headers[rng.random_range(0..headers.len())];
        if let Some(c) = c
            && !channels.contains(&c)
        {
            channels.push(c);
            mapping.push(ColumnMapping {
                column: ColumnRef::Index(cols.len()),
                channel: c,
                unit: if rng.random_bool(0.95) { unit } else { None },
                scale: None,
            });
        }
        cols.push(h);
    }
    let headerless = rng.random_bool(0.15);
    let quote = rng.random_bool(0.2);
    let header: Vec<String> = cols
        .iter()
        .map(|h| {
            if quote {
                format!("\"{h}\"")
            } else {
                (*h).to_owned()
            }
        })
        .collect();
    if !headerless {
        out.push_str(&header.join(delim));
        if rng.random_bool(0.1) {
            out.push_str(delim);
        }
        out.push_str(eol);
    }
    let n = rng.random_range(0..400);
    let dt = 10f64.powf(rng.random_range(-4.0..0.0));
    let decimals = rng.random_range(0..7);
    let timing = rng.random_range(0..10);
    let levels = rng.random_bool(0.3);
    let mut t = 0.0;
    let mut walk = 1000.0;
    for i in 0..n {
        let mut fields = Vec::with_capacity(cols.len());
        if time {
            let stamp = match timing {
                0 => t + dt * rng.random_range(-0.3..0.3),
                1 if i == n / 2 => t + 5.0 * dt,
                2 if i == n / 3 && i > 0 => t - dt,
                _ => t,
            };
            let digits = if timing == 3 { 2 } else { 9 };
            if time_unit.1 == 0.0 {
                let start = if midnight { 86_399.5 } else { 64_800.0 };
                fields.push(date_time(start + stamp, stamp_style, digits.min(6), comma));
            } else {
                fields.push(format!("{:.digits$}", stamp * time_unit.1));
            }
        }
        t += dt;
        walk += rng.random_range(-5.0..5.0);
        let value = if levels {
            1000.0 + 200.0 * (i / 50) as f64
        } else {
            walk
        };
        for _ in 1..cols.len() + usize::from(!time) {
            let v = value * rng.random_range(0.9..1.1);
            let f = if rng.random_bool(0.05) {
                format!("{v:e}")
            } else {
                format!("{v:.decimals$}")
            };
            fields.push(if comma { f.replace('.', ",") } else { f });
        }
        out.push_str(&fields.join(delim));
        out.push_str(eol);
    }
    let headerless = headerless.then(|| Headerless {
        mapping,
        time: time.then_some(0),
    });
    (out.into_bytes(), channels, headerless)
}

/// How to read a generated file without a header.
struct Headerless {
    mapping: Vec<ColumnMapping>,
    /// The time column's index.
    time: Option<usize>,
}

/// `seconds` into 13 December 2026 (past midnight into the 14th) as a stamp of one of the
/// shapes DAQ loggers write, with `digits` of fraction.
fn date_time(seconds: f64, style: usize, digits: usize, decimal_comma: bool) -> String {
    let micros = (seconds.max(0.0) * 1e6).round() as u64;
    let (day, rest) = (micros / 86_400_000_000, micros % 86_400_000_000);
    let (s, frac) = (rest / 1_000_000, rest % 1_000_000);
    let (h, m, s) = (s / 3600, (s / 60) % 60, s % 60);
    let fraction = format!("{frac:06}");
    let fraction = fraction.get(..digits).unwrap_or("");
    let mark = if decimal_comma { "," } else { "." };
    let f = if digits == 0 {
        String::new()
    } else {
        format!("{mark}{fraction}")
    };
    let dd = 13 + day;
    match style {
        0 => format!("2026-12-{dd:02} {h:02}:{m:02}:{s:02}{f}"),
        1 => format!("2026-12-{dd:02}T{h:02}:{m:02}:{s:02}{f}Z"),
        2 => format!("{dd:02}.12.2026 {h:02}:{m:02}:{s:02}{f}"),
        3 => format!("{h:02}:{m:02}:{s:02}{f}"),
        4 => {
            let (h12, half) = match h {
                0 => (12, "AM"),
                1..=11 => (h, "AM"),
                12 => (12, "PM"),
                _ => (h - 12, "PM"),
            };
            format!("12/{dd:02}/2026 {h12}:{m:02}:{s:02}{f} {half}")
        }
        // Ambiguous without `date_order` (unless the day is 12).
        _ => format!("{:02}/12/2026 {h:02}:{m:02}:{s:02}{f}", dd - 2),
    }
}

fn random_bytes(rng: &mut ChaCha8Rng) -> Vec<u8> {
    let n = rng.random_range(0..2048);
    if rng.random_bool(0.5) {
        (0..n).map(|_| rng.random()).collect()
    } else {
        let alphabet = b"0123456789.,;\t\n\r-+eE \"abcpstxPT[]()_:=#";
        (0..n)
            .map(|_| alphabet[rng.random_range(0..alphabet.len())])
            .collect()
    }
}

/// Small limits so iterations are fast.
const SMALL: Limits = Limits {
    max_bytes: 64 << 10,
    max_rows: 5000,
    max_columns: 32,
};

/// Options for a mutation of corpus file `name`: half the time the ones it was written for, so
/// that mutants get past the header and into the time base and the fit.
fn random_options(rng: &mut ChaCha8Rng, name: &str) -> ReadOptions {
    if rng.random_bool(0.5) {
        return ReadOptions {
            min_samples: rng.random_range(0..8),
            limits: SMALL,
            ..corpus_options(name)
        };
    }
    let channels = [
        Channel::Ps,
        Channel::Pcp,
        Channel::Phi,
        Channel::CaseDrainFlow,
        Channel::Temperature,
    ];
    let mut options = if rng.random_bool(0.3) {
        ReadOptions::for_leakage_fit()
    } else {
        ReadOptions::default()
    };
    if rng.random_bool(0.3) {
        options.required = channels
            .iter()
            .copied()
            .filter(|_| rng.random_bool(0.4))
            .collect();
    }
    let rates = [
        1000.0,
        1.0,
        0.0,
        -1.0,
        f64::NAN,
        f64::INFINITY,
        1e-300,
        1e300,
    ];
    if rng.random_bool(0.2) {
        options.sample_rate_hz = Some(rates[rng.random_range(0..rates.len())]);
    }
    if rng.random_bool(0.2) {
        options.fallback_sample_rate_hz = Some(rates[rng.random_range(0..rates.len())]);
    }
    let units = [
        Unit::Psi,
        Unit::Bar,
        Unit::Deg,
        Unit::LPerMin,
        Unit::Celsius,
        Unit::Volt,
        Unit::Seconds,
        Unit::Milliseconds,
        Unit::Fahrenheit,
        Unit::Counts,
    ];
    let column = |rng: &mut ChaCha8Rng| {
        if rng.random_bool(0.7) {
            ColumnRef::Index(rng.random_range(0..8))
        } else {
            let names = ["t [s]", "Ps [psi]", "AI0 [V]", "time", "", "Pcp [bar]"];
            ColumnRef::Name(names[rng.random_range(0..names.len())].into())
        }
    };
    options.date_order =
        [None, None, Some(DateOrder::Dmy), Some(DateOrder::Mdy)][rng.random_range(0..4)];
    if rng.random_bool(0.2) {
        options.block = Some(rng.random_range(0..4));
    }
    options.time_column = match rng.random_range(0..10) {
        0 => TimeColumn::Ignore,
        1 => TimeColumn::Column {
            column: column(rng),
            unit: rng
                .random_bool(0.5)
                .then(|| units[rng.random_range(0..units.len())]),
        },
        _ => TimeColumn::Auto,
    };
    if rng.random_bool(0.2) {
        for _ in 0..rng.random_range(1..4) {
            let scale = rng.random_bool(0.4).then(|| LinearScale {
                raw_lo: [0.0, 1.0, f64::NAN][rng.random_range(0..3)],
                raw_hi: [5.0, 0.0, 1e308][rng.random_range(0..3)],
                value_lo: 0.0,
                value_hi: [5000.0, -1e308][rng.random_range(0..2)],
            });
            options.mapping.push(ColumnMapping {
                column: column(rng),
                channel: channels[rng.random_range(0..channels.len())],
                unit: rng
                    .random_bool(0.7)
                    .then(|| units[rng.random_range(0..units.len())]),
                scale,
            });
        }
    }
    options.min_samples = rng.random_range(0..20);
    if rng.random_bool(0.1) {
        options.min_sample_rate_hz = Some(rng.random_range(0.0..5000.0));
    }
    options.limits = if rng.random_bool(0.7) {
        SMALL
    } else {
        Limits {
            max_bytes: rng.random_range(16..=64 << 10),
            max_rows: rng.random_range(1..5000),
            max_columns: rng.random_range(1..32),
        }
    };
    options
}

fn random_fit_options(rng: &mut ChaCha8Rng) -> LeakageFitOptions {
    let mut o = LeakageFitOptions::default();
    if rng.random_bool(0.5) {
        o.input = [
            LeakageInput::Auto,
            LeakageInput::Table,
            LeakageInput::Plateaus,
        ][rng.random_range(0..3)];
        o.table_max_rows = rng.random_range(0..100);
        o.smoothing_s = [0.0, 0.01, 0.5, 2.0, f64::NAN][rng.random_range(0..5)];
        o.tolerance_pa = [1.0, 1e5, 1e12, 0.0][rng.random_range(0..4)];
        o.min_plateau_s = [0.0, 0.1, 3.0, 1e9][rng.random_range(0..4)];
        o.trim_s = [0.0, 0.5, 1e9][rng.random_range(0..3)];
        o.min_levels = rng.random_range(0..6);
        o.min_pressure_pa = [0.0, -1e9, 1e6][rng.random_range(0..3)];
    }
    o
}

fn env_number(name: &str) -> Option<u64> {
    std::env::var(name).ok()?.trim().parse().ok()
}

/// Save a failing input and its options; the path for the message.
fn save_crash(
    seed: u64,
    iteration: u64,
    input: &[u8],
    options: &ReadOptions,
    fit: &LeakageFitOptions,
) -> String {
    let target = std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../target"));
    let dir = target.join("fuzz-crashes");
    let _ = std::fs::create_dir_all(&dir);
    let stem = dir.join(format!("log_reader-seed{seed}-iter{iteration}"));
    let input_path = stem.with_extension("csv");
    let _ = std::fs::write(&input_path, input);
    let _ = std::fs::write(
        stem.with_extension("options.json"),
        serde_json::json!({ "read": options, "fit": fit }).to_string(),
    );
    input_path.display().to_string()
}

#[test]
#[ignore = "bounded fuzzing: cargo xtask fuzz [SECONDS]"]
fn fuzz_log_reader() {
    let seconds = env_number("PUMPWATCH_FUZZ_SECONDS").unwrap_or(10);
    let max_iterations = env_number("PUMPWATCH_FUZZ_ITERATIONS").unwrap_or(u64::MAX);
    let seed = env_number("PUMPWATCH_FUZZ_SEED").unwrap_or_else(|| {
        SystemTime::now()
            .duration_since(SystemTime::UNIX_EPOCH)
            .map_or(1, |d| d.as_nanos() as u64)
    });
    let corpus = corpus();
    println!(
        "fuzz: seed {seed} (replay with PUMPWATCH_FUZZ_SEED={seed}), {seconds} s, {} corpus files",
        corpus.len()
    );
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let deadline = Instant::now() + Duration::from_secs(seconds);
    let mut iterations: u64 = 0;
    let mut accepted: u64 = 0;
    let mut resampled: u64 = 0;
    let mut stamped: u64 = 0;
    let mut headerless: u64 = 0;
    let mut fitted: u64 = 0;
    let mut kinds: BTreeMap<String, u64> = BTreeMap::new();
    while Instant::now() < deadline && iterations < max_iterations {
        let (input, options, fit) = if (iterations as usize) < corpus.len() {
            let (name, bytes) = &corpus[iterations as usize];
            (
                bytes.clone(),
                corpus_options(name),
                LeakageFitOptions::default(),
            )
        } else if rng.random_bool(0.3) {
            let (mut input, channels, headerless) = generated(&mut rng);
            if rng.random_bool(0.3) {
                mutate(&mut rng, &mut input, &corpus);
            }
            let mut options = random_options(&mut rng, "generated");
            if let Some(h) = headerless.filter(|_| rng.random_bool(0.8)) {
                options.required = channels
                    .into_iter()
                    .filter(|c| [Channel::Ps, Channel::Pcp, Channel::Phi].contains(c))
                    .collect();
                options.mapping = h.mapping;
                if let Some(i) = h.time {
                    options.time_column = TimeColumn::Column {
                        column: ColumnRef::Index(i),
                        unit: rng.random_bool(0.5).then_some(Unit::Seconds),
                    };
                }
            } else if rng.random_bool(0.7) {
                options.required = channels
                    .into_iter()
                    .filter(|c| {
                        [
                            Channel::Ps,
                            Channel::Pcp,
                            Channel::Phi,
                            Channel::CaseDrainFlow,
                        ]
                        .contains(c)
                    })
                    .collect();
                options.mapping.clear();
            }
            (input, options, random_fit_options(&mut rng))
        } else if rng.random_bool(0.05) {
            let options = random_options(&mut rng, "");
            (
                random_bytes(&mut rng),
                options,
                random_fit_options(&mut rng),
            )
        } else {
            let (name, base) = &corpus[rng.random_range(0..corpus.len())];
            let mut input = base.clone();
            // Mostly a few mutations: many leave nothing of the header.
            let count = [1, 1, 1, 2, 2, 3, 4, 8][rng.random_range(0..8)];
            for _ in 0..count {
                mutate(&mut rng, &mut input, &corpus);
            }
            let options = random_options(&mut rng, name);
            (input, options, random_fit_options(&mut rng))
        };
        let outcome = catch_unwind(AssertUnwindSafe(|| check(&input, &options, &fit)));
        let failure = match outcome {
            Ok(Ok(Ok(log))) => {
                accepted += 1;
                resampled += u64::from(log.warnings.iter().any(|w| w.contains("resampled")));
                stamped += u64::from(log.start_stamp.is_some());
                headerless += u64::from(log.dialect.headerless);
                fitted += u64::from(fit_leakage(&log, &fit).is_ok());
                None
            }
            Ok(Ok(Err(e))) => {
                let kind = format!("{:?}", e.kind);
                let name = kind.split([' ', '(', '{']).next().unwrap_or("").to_owned();
                *kinds.entry(name).or_default() += 1;
                None
            }
            Ok(Err(broken)) => Some(format!("broken invariant: {broken}")),
            Err(panic) => Some(format!(
                "panic: {}",
                panic
                    .downcast_ref::<String>()
                    .cloned()
                    .or_else(|| panic.downcast_ref::<&str>().map(|s| (*s).to_owned()))
                    .unwrap_or_default()
            )),
        };
        if let Some(failure) = failure {
            let path = save_crash(seed, iterations, &input, &options, &fit);
            panic!("fuzz iteration {iterations} (seed {seed}): {failure}; input saved to {path}");
        }
        iterations += 1;
    }
    println!(
        "fuzz: {iterations} iterations in {seconds} s, {accepted} logs accepted ({resampled} \
         resampled, {stamped} with date-time stamps, {headerless} without a header, {fitted} \
         leakage fits); rejections: {kinds:?}"
    );
}
