//! The `pumpwatch` binary's command line at its edges: a reader that stops early.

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
