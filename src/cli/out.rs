//! Standard output for every command. `println!` panics when stdout is a closed pipe or a full disk; writes
//! through here return the error instead, named and of its own kind, so that `main` ends quietly with exit 0
//! on a closed pipe (as `head` expects) and exits 2 with a message on anything else.

use std::io::Write;

/// Standard output whose write errors say "writing to standard output" and keep their kind.
pub struct Stdout(std::io::StdoutLock<'static>);

pub fn stdout() -> Stdout {
    Stdout(std::io::stdout().lock())
}

fn named(e: std::io::Error) -> std::io::Error {
    std::io::Error::new(e.kind(), format!("writing to standard output: {e}"))
}

impl Write for Stdout {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.0.write(buf).map_err(named)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.0.flush().map_err(named)
    }
}

/// `println!` that returns the write's error (for `?`) instead of panicking.
macro_rules! outln {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        writeln!($crate::cli::out::stdout(), $($arg)*)
    }};
}
pub(crate) use outln;

/// `print!` that returns the write's error (for `?`) instead of panicking.
macro_rules! out {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        write!($crate::cli::out::stdout(), $($arg)*)
    }};
}
pub(crate) use out;
