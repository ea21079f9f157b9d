//! The commands' lines on standard output, written so that a reader that leaves early
//! (`larvamech modes | head -3`) ends the output, not the command: `println!` panics on a
//! closed pipe. Every command writes its result files before it prints anything, so a closed
//! pipe loses nothing, and the command exits with its own code. Any other failure to write (a
//! full disk under `> file`) is the command's error.

use miette::{Result, miette};
use std::fmt;
use std::io::{self, Write};
use std::sync::atomic::{AtomicBool, Ordering};

/// Set once a write found the reader gone: later lines are dropped.
static CLOSED: AtomicBool = AtomicBool::new(false);

/// Writes `text` and a newline to standard output (see the module docs).
pub fn line(text: fmt::Arguments<'_>) -> Result<()> {
    if CLOSED.load(Ordering::Relaxed) {
        return Ok(());
    }
    let mut out = io::stdout().lock();
    match writeln!(out, "{text}").and_then(|()| out.flush()) {
        Err(e) if e.kind() == io::ErrorKind::BrokenPipe => {
            CLOSED.store(true, Ordering::Relaxed);
            Ok(())
        }
        Err(e) => Err(miette!("cannot write to standard output: {e}")),
        Ok(()) => Ok(()),
    }
}

/// `println!` through [`line`]: `say!("{x}")?`.
#[macro_export]
macro_rules! say {
    ($($arg:tt)*) => {
        $crate::stdout::line(format_args!($($arg)*))
    };
}
