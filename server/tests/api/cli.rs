//! The `pumpwatch` binary's command line at its edges: a reader that stops early, numbers that
//! are not numbers, and the messages that say which flag or file is at fault.

use std::io::Read;
use std::path::Path;
use std::process::{Command, Output, Stdio};

fn pumpwatch(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_pumpwatch"))
        .args(args)
        .env_remove("RUST_BACKTRACE")
        .output()
        .expect("run pumpwatch")
}

fn stderr(output: &Output) -> String {
    String::from_utf8_lossy(&output.stderr).into_owned()
}

/// Run `pumpwatch args` as `pumpwatch args | head -c 10` does: read 10 bytes (or none), then
/// close the pipe while the command still has output to write.
fn with_stdout_closed_early(args: &[&str], read: usize) -> Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_pumpwatch"))
        .args(args)
        .env_remove("RUST_BACKTRACE")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn pumpwatch");
    let mut stdout = child.stdout.take().expect("piped stdout");
    let mut head = vec![0; read];
    stdout.read_exact(&mut head).expect("the first bytes");
    drop(stdout);
    child.wait_with_output().expect("wait for pumpwatch")
}

/// A labelled rig log of two steps in `dir`.
fn rig_log(dir: &Path) -> String {
    let log = dir.join("log.csv").display().to_string();
    let output = pumpwatch(&[
        "rig",
        "--r-slope-factor",
        "1",
        "--steps",
        "2",
        "--out",
        &log,
    ]);
    assert!(output.status.success(), "rig: {}", stderr(&output));
    log
}

#[test]
fn a_closed_stdout_ends_the_command_quietly_and_successfully() {
    let dir = tempfile::tempdir().unwrap();
    let log = rig_log(dir.path());
    for (args, read) in [
        // Megabytes of output: the command is still writing when the pipe closes.
        (vec!["simulate", "--points", "20000"], 10),
        (
            vec!["simulate", "--points", "20000", "--format", "json"],
            10,
        ),
        (vec!["inspect", &log, "--json"], 10),
        // Short outputs, the pipe closed before the command has written a byte.
        (vec!["inspect", &log], 0),
        (vec!["steady"], 0),
    ] {
        let output = with_stdout_closed_early(&args, read);
        let stderr = stderr(&output);
        assert!(!stderr.contains("panicked"), "{args:?}: {stderr}");
        assert_eq!(stderr, "", "{args:?}");
        assert!(output.status.success(), "{args:?}: {:?}", output.status);
    }
}

#[test]
fn numeric_flags_must_be_positive_and_finite_and_the_error_names_flag_value_and_unit() {
    let model = "model.json"; // never read: the flags are checked first
    for (args, flag, value, unit) in [
        (
            vec!["inspect", "log.csv", "--speed-rpm", "nan"],
            "--speed-rpm <RPM>",
            "nan",
            "rev/min",
        ),
        (
            vec!["predict", "--model", model, "log.csv", "--speed-rpm", "0"],
            "--speed-rpm <RPM>",
            "0",
            "rev/min",
        ),
        (
            vec!["inspect", "log.csv", "--rate", "-100"],
            "--rate <HZ>",
            "-100",
            "Hz",
        ),
        (
            vec![
                "predict",
                "--model",
                model,
                "log.csv",
                "--limit-l-min",
                "nan",
            ],
            "--limit-l-min <L/MIN>",
            "nan",
            "L/min",
        ),
        (
            vec!["predict", "--model", model, "log.csv", "--limit-l-min", "0"],
            "--limit-l-min <L/MIN>",
            "0",
            "L/min",
        ),
        (
            vec![
                "predict",
                "--model",
                model,
                "log.csv",
                "--limit-l-min",
                "-5",
            ],
            "--limit-l-min <L/MIN>",
            "-5",
            "L/min",
        ),
        (
            vec![
                "predict",
                "--model",
                model,
                "log.csv",
                "--reference-mpa",
                "nan",
            ],
            "--reference-mpa <MPA>",
            "nan",
            "MPa",
        ),
        (vec!["simulate", "--t-end", "0"], "--t-end <S>", "0", "s"),
        (
            vec!["simulate", "--rtol", "inf"],
            "--rtol <RTOL>",
            "inf",
            "a relative tolerance, e.g. 1e-6",
        ),
        (
            vec!["steady", "--k-load", "-3.9e6"],
            "--k-load <M2>",
            "-3.9e6",
            "m²",
        ),
        (
            vec!["steady", "--r-slope-factor", "0"],
            "--r-slope-factor <F>",
            "0",
            "a factor on the median, 1 = nominal",
        ),
        (
            vec![
                "rig",
                "--r-slope-factor",
                "1",
                "--rate",
                "0",
                "--out",
                "x.csv",
            ],
            "--rate <HZ>",
            "0",
            "Hz",
        ),
        (
            vec!["rig", "--r-slope", "nan", "--out", "x.csv"],
            "--r-slope <R>",
            "nan",
            "m³/(s·Pa)",
        ),
        (
            vec![
                "rig",
                "--r-slope-factor",
                "1",
                "--duration",
                "0",
                "--out",
                "x.csv",
            ],
            "--duration <S>",
            "0",
            "s",
        ),
        (
            vec!["leakage-fit", "levels.csv", "--rate", "nan"],
            "--rate <HZ>",
            "nan",
            "Hz",
        ),
        (
            vec!["bench", "simulate", "--atol", "0"],
            "--atol <ATOL>",
            "0",
            "a fraction of each state's typical magnitude",
        ),
    ] {
        let output = pumpwatch(&args);
        let stderr = stderr(&output);
        let expected = format!(
            "invalid value '{value}' for '{flag}': must be a positive finite number ({unit})"
        );
        assert!(stderr.contains(&expected), "{args:?}: {stderr}");
        assert_eq!(output.status.code(), Some(2), "{args:?}: a usage error");
    }
}

#[test]
fn cutoff_is_a_frequency_or_none() {
    let output = pumpwatch(&["inspect", "log.csv", "--cutoff", "nan"]);
    assert!(
        stderr(&output).contains(
            "invalid value 'nan' for '--cutoff <HZ|none>': must be a positive finite frequency in Hz, or `none`"
        ),
        "{}",
        stderr(&output)
    );
    assert_eq!(output.status.code(), Some(2));
}

#[test]
fn limits_the_core_knows_are_reported_by_the_flag_not_the_config_field() {
    for (args, message, field) in [
        (
            vec!["simulate", "--t-end", "0.01"],
            "invalid value for '--t-end': must be after the step at 0.05 s (got 0.01)",
            "t_end_s",
        ),
        (
            vec!["simulate", "--points", "1"],
            "invalid value for '--points': must be between 2 and 1000000 (got 1)",
            "step test field",
        ),
        (
            vec!["simulate", "--rtol", "2"],
            "invalid value for '--rtol': must be in (0, 1) (got 2)",
            "solver.rtol",
        ),
        (
            vec![
                "rig",
                "--r-slope-factor",
                "1",
                "--rate",
                "50",
                "--out",
                "x.csv",
            ],
            "invalid value for '--rate': must be 100 Hz to 100 kHz (got 50 Hz)",
            "sample_rate_hz",
        ),
        (
            vec![
                "rig",
                "--r-slope-factor",
                "1",
                "--half-period",
                "0.1",
                "--out",
                "x.csv",
            ],
            "invalid value for '--half-period': must be at least 0.5 s (got 0.1 s)",
            "half_period_s",
        ),
        (
            // 1e308 MPa is finite, but not in Pa.
            vec![
                "predict",
                "--model",
                "model.json",
                "log.csv",
                "--reference-mpa",
                "1e308",
            ],
            "invalid value for '--reference-mpa': must be a positive pressure (got inf Pa)",
            "reference_pressure_pa",
        ),
    ] {
        let output = pumpwatch(&args);
        let stderr = stderr(&output);
        assert!(stderr.contains(message), "{args:?}: {stderr}");
        assert!(!stderr.contains(field), "{args:?}: {stderr}");
        assert_eq!(output.status.code(), Some(1), "{args:?}");
    }
}

/// A level table whose headers carry no units (`P1`, `Q_drain`): read with `--mapping`.
#[test]
fn leakage_fit_reads_a_table_without_units_through_a_mapping() {
    let dir = tempfile::tempdir().unwrap();
    let table = dir.path().join("levels.csv");
    // Q = R·p + y_int with R = 2.4e-12 m³/(s·Pa) ≈ 1 L/min per 6.9 MPa: exactly on a line.
    let mut text = String::from("Stufe;P1;Q_drain\n");
    for (k, bar) in [60.0, 100.0, 140.0, 180.0].iter().enumerate() {
        let q_l_min = (2.4e-12 * bar * 1e5 + 1e-6) * 60_000.0;
        text += &format!("{};{};{}\n", k + 1, bar, q_l_min).replace('.', ",");
    }
    std::fs::write(&table, text).unwrap();
    let table = table.display().to_string();

    let without = pumpwatch(&["leakage-fit", &table]);
    assert_eq!(without.status.code(), Some(1));
    assert!(stderr(&without).contains("P1"), "{}", stderr(&without));

    let mapping = dir.path().join("mapping.json");
    std::fs::write(
        &mapping,
        r#"[{"column": "P1", "channel": "ps", "unit": "bar"},
            {"column": "Q_drain", "channel": "case_drain_flow", "unit": "l/min"}]"#,
    )
    .unwrap();
    let output = pumpwatch(&[
        "leakage-fit",
        &table,
        "--mapping",
        &mapping.display().to_string(),
        "--json",
    ]);
    assert!(output.status.success(), "{}", stderr(&output));
    let fit: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    let r = fit["r_slope_m3_s_pa"].as_f64().unwrap();
    assert!((r - 2.4e-12).abs() < 1e-15, "{fit}");
    assert!(
        (fit["y_int_m3_s"].as_f64().unwrap() - 1e-6).abs() < 1e-9,
        "{fit}"
    );
    assert_eq!(fit["levels"].as_array().unwrap().len(), 4);
}

#[test]
fn a_failed_leakage_fit_names_the_file_and_speaks_mpa_and_l_min() {
    let dir = tempfile::tempdir().unwrap();
    let table = dir.path().join("levels.csv");
    // Three levels, the second without flow: a sensor fault.
    std::fs::write(
        &table,
        "Pump pressure (psi);Qcd_lpm;oil_temp_C\n1000;3;50\n1500;0;50\n2000;6;50\n",
    )
    .unwrap();

    let output = pumpwatch(&["leakage-fit", &table.display().to_string()]);

    let stderr = stderr(&output);
    let expected = format!(
        "{}: leakage fit: level 2 (at 10.342 MPa, 1500 psi) has a case-drain flow of 0.000 L/min; expected a positive flow",
        table.display()
    );
    assert!(stderr.contains(&expected), "{stderr}");
    assert!(!stderr.contains(" Pa)"), "{stderr}");
    assert_eq!(output.status.code(), Some(1));
}

/// A file without a header, its time as European date-time stamps through midnight, read by
/// `inspect` with `--mapping` holding the read options (time column and mappings by index).
#[test]
fn inspect_reads_a_headerless_stamped_log_with_read_options() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("bench7.csv");
    let mut text = String::new();
    for i in 0..8_000u32 {
        // 1 kHz from 23:59:58.000; Ps steps from 3 to 15 MPa (435 → 2176 psi) at 1 s.
        let ms = 58_000 + i;
        let (day, s) = if ms >= 60_000 {
            (14, ms - 60_000)
        } else {
            (13, ms)
        };
        let minute = if day == 13 { "23:59" } else { "00:00" };
        let ps = if i < 1000 { "435,1" } else { "2175,6" };
        text.push_str(&format!(
            "{day}.12.2026 {minute}:{:02},{:03};{ps};900,0;9,0\n",
            s / 1000,
            s % 1000
        ));
    }
    std::fs::write(&log, text).unwrap();
    let options = dir.path().join("bench7.json");
    std::fs::write(
        &options,
        r#"{"time_column": {"column": {"column": 0}},
            "mapping": [{"column": 1, "channel": "ps", "unit": "psi"},
                        {"column": 2, "channel": "pcp", "unit": "psi"},
                        {"column": 3, "channel": "phi", "unit": "deg"}]}"#,
    )
    .unwrap();
    let output = pumpwatch(&[
        "inspect",
        log.to_str().unwrap(),
        "--mapping",
        options.to_str().unwrap(),
        "--speed-rpm",
        "1740",
    ]);
    assert!(output.status.success(), "{}", stderr(&output));
    let stdout = String::from_utf8_lossy(&output.stdout);
    let first = stdout.lines().next().unwrap();
    assert!(
        first.ends_with("bench7.csv: 8000 samples at 1000 Hz (8.000 s)"),
        "{first}"
    );
    assert!(stdout.contains("\"column 2\""), "{stdout}");
}

/// A file of two sessions: `inspect` lists the blocks and shows the first (or `--block 2`);
/// `predict` needs a block and its error lists them.
#[test]
fn inspect_lists_the_blocks_of_a_file_of_two_sessions_and_block_chooses_one() {
    let dir = tempfile::tempdir().unwrap();
    let one = std::fs::read_to_string(rig_log(dir.path())).unwrap();
    let log = dir.path().join("sessions.csv");
    std::fs::write(&log, format!("{one}\n{one}")).unwrap();
    let log = log.to_str().unwrap();
    let rows = one
        .lines()
        .filter(|l| l.starts_with(|c: char| c.is_ascii_digit()))
        .count();

    let output = pumpwatch(&["inspect", log]);
    assert!(output.status.success(), "{}", stderr(&output));
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(
        stdout.contains("blocks: 2 in the file; block 1 is shown (choose one with --block N)"),
        "{stdout}"
    );
    assert!(stdout.contains("block 1: lines "), "{stdout}");
    assert!(stdout.contains(&format!(", {rows} rows, ")), "{stdout}");
    assert!(
        stdout.contains("then the header repeated at line"),
        "{stdout}"
    );

    let output = pumpwatch(&["inspect", log, "--block", "2", "--json"]);
    assert!(output.status.success(), "{}", stderr(&output));
    let json: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    assert_eq!(json["block"], 2);
    assert_eq!(json["blocks"].as_array().map(Vec::len), Some(2));
    assert_eq!(json["samples"].as_u64(), Some(rows as u64));

    let output = pumpwatch(&["inspect", log, "--block", "3"]);
    assert!(!output.status.success());
    assert!(
        stderr(&output).contains("the read options ask for block 3, but the file holds 2"),
        "{}",
        stderr(&output)
    );
    let output = pumpwatch(&["inspect", log, "--block", "0"]);
    assert!(!output.status.success());
    assert!(stderr(&output).contains("--block"), "{}", stderr(&output));
}

/// `train --method plateau` writes the baseline, `predict` reads it like any artifact, and a
/// signal set without the swash angle is refused by its flag.
#[test]
fn train_writes_the_method_it_was_asked_for_and_predict_reads_it() {
    let dir = tempfile::tempdir().unwrap();
    let path = |name: &str| dir.path().join(name).display().to_string();
    let output = pumpwatch(&[
        "dataset",
        "--samples",
        "40",
        "--nuisance",
        "typical",
        "--out",
        &path("set.json"),
    ]);
    assert!(output.status.success(), "dataset: {}", stderr(&output));
    let set = path("set.json");
    let train_plateau = |extra: &[&str], out: &str| {
        let mut args = vec!["train", "--dataset", &set, "--method", "plateau"];
        args.extend_from_slice(extra);
        args.extend_from_slice(&["--out", out]);
        pumpwatch(&args)
    };
    let output = train_plateau(&[], &path("plateau.json"));
    assert!(output.status.success(), "train: {}", stderr(&output));
    assert!(
        stderr(&output).contains("plateau baseline on 40 samples"),
        "{}",
        stderr(&output)
    );
    let artifact: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(path("plateau.json")).unwrap()).unwrap();
    assert_eq!(artifact["kind"], "plateau");
    let log = rig_log(dir.path());
    let output = pumpwatch(&["predict", "--model", &path("plateau.json"), &log, "--json"]);
    assert!(output.status.success(), "predict: {}", stderr(&output));
    let results: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    let factor = results[0]["leakage_factor"].as_f64().unwrap();
    assert!(
        (0.6..1.4).contains(&factor),
        "the rig pump leaks 1 × nominal: {factor}"
    );

    let output = train_plateau(&["--signals", "ps,pcp"], &path("x.json"));
    assert_eq!(output.status.code(), Some(1));
    assert!(
        stderr(&output).contains("invalid value for '--signals'")
            && stderr(&output).contains("ps and phi"),
        "{}",
        stderr(&output)
    );
    let output = pumpwatch(&[
        "train",
        "--dataset",
        "d.json",
        "--method",
        "pls",
        "--out",
        "x",
    ]);
    assert_eq!(output.status.code(), Some(2), "clap refuses it");
    assert!(stderr(&output).contains("model-fit"), "{}", stderr(&output));
}
