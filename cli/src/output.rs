//! Where the commands print: standard output, locked and buffered, so that every write returns
//! its error to the command (`?`) instead of panicking as `println!` does. A reader that closed
//! the pipe early (`pumpwatch … | head`) is such an error; `main` ends quietly on it.

use serde::Serialize;
use std::io::{BufWriter, StdoutLock, Write};

/// Standard output for one command. Call `flush()?` at the end (and where a person waits for a
/// line): dropping the writer would discard a failure to write the rest.
pub fn stdout() -> BufWriter<StdoutLock<'static>> {
    BufWriter::new(std::io::stdout().lock())
}

/// Standard output, locked and line-buffered, for a command that prints a line now and then over
/// a long computation (`bench`): each line shows when it is done.
pub fn stdout_lines() -> StdoutLock<'static> {
    std::io::stdout().lock()
}

/// `value` as pretty JSON and a newline. A failed write comes back as the `io::Error` it was
/// (serde_json's error is unwrapped), so a closed pipe is recognised as one.
pub fn write_json(out: &mut impl Write, value: &impl Serialize) -> std::io::Result<()> {
    serde_json::to_writer_pretty(&mut *out, value)?;
    writeln!(out)
}

/// Did writing to a closed pipe cause `err`? (`main` ends quietly then.)
pub fn is_broken_pipe(err: &anyhow::Error) -> bool {
    err.chain().any(|cause| {
        let kind = cause
            .downcast_ref::<std::io::Error>()
            .map(std::io::Error::kind)
            .or_else(|| cause.downcast_ref::<serde_json::Error>()?.io_error_kind());
        kind == Some(std::io::ErrorKind::BrokenPipe)
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use anyhow::Context as _;
    use std::io::{Error, ErrorKind};

    /// A writer whose reader has gone.
    struct ClosedPipe;

    impl Write for ClosedPipe {
        fn write(&mut self, _: &[u8]) -> std::io::Result<usize> {
            Err(Error::from(ErrorKind::BrokenPipe))
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }

    #[test]
    fn json_to_a_closed_pipe_is_a_broken_pipe_io_error() {
        let err = write_json(&mut ClosedPipe, &serde_json::json!({"t_s": [0.0, 0.1]})).unwrap_err();
        assert_eq!(err.kind(), ErrorKind::BrokenPipe);
    }

    #[test]
    fn json_is_pretty_with_a_final_newline() {
        let mut out = Vec::new();
        write_json(&mut out, &serde_json::json!({"a_s": 1})).unwrap();
        assert_eq!(String::from_utf8(out).unwrap(), "{\n  \"a_s\": 1\n}\n");
    }

    #[test]
    fn a_broken_pipe_is_recognised_through_context_and_serde_json() {
        let direct = anyhow::Error::from(Error::from(ErrorKind::BrokenPipe));
        assert!(is_broken_pipe(&direct));
        let wrapped = Err::<(), _>(Error::from(ErrorKind::BrokenPipe))
            .context("writing the table")
            .unwrap_err();
        assert!(is_broken_pipe(&wrapped));
        let json = serde_json::to_writer(ClosedPipe, &[1.0, 2.0]).unwrap_err();
        assert!(is_broken_pipe(&anyhow::Error::from(json)));
    }

    #[test]
    fn other_errors_are_not_a_broken_pipe() {
        assert!(!is_broken_pipe(&anyhow::anyhow!(
            "--rate: must be positive"
        )));
        let full = anyhow::Error::from(Error::from(ErrorKind::StorageFull));
        assert!(!is_broken_pipe(&full));
    }
}
