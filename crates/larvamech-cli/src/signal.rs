//! SIGINT and SIGTERM for the whole program: one handler, installed once in `main`, that only
//! raises a flag. Work polls the flag (between chunks, between figures, inside a result file
//! being written) and unwinds normally, so temporary files are removed by their destructors
//! and every file on disk is either whole or absent. A second signal ends the process at once
//! (exit 130); the temporaries it leaves carry this process's id in their names and are
//! removed by the next command that writes into that directory (`crate::output`).

use larvamech::Cancel;
use miette::Diagnostic;
use std::sync::LazyLock;
use std::sync::atomic::{AtomicBool, Ordering};

/// Raised by the first SIGINT or SIGTERM.
static INTERRUPTED: AtomicBool = AtomicBool::new(false);

/// Set with [`INTERRUPTED`]: the library's token, which its integrators poll inside a run (every
/// few thousand steps), so that one long run, or one chunk of a sweep, stops within
/// milliseconds instead of at its end.
static CANCEL: LazyLock<Cancel> = LazyLock::new(Cancel::new);

/// The exit code of an interrupted command (128 + SIGINT, the shell's convention for Ctrl-C).
pub const EXIT_INTERRUPTED: u8 = 130;

/// Installs the handler (SIGINT, and SIGTERM and SIGHUP through `ctrlc`'s `termination`
/// feature). Called once, before any work.
pub fn install() {
    // If a handler cannot be installed, the default action (ending the process) remains, and
    // every result file on disk is still whole: results are only ever renamed into place.
    let _ = ctrlc::set_handler(|| {
        if INTERRUPTED.swap(true, Ordering::SeqCst) {
            // Second signal: the user insists.
            eprintln!("interrupted again: stopping now");
            std::process::exit(i32::from(EXIT_INTERRUPTED));
        }
        // After the flag: whoever sees a run cancelled finds `interrupted()` true.
        CANCEL.cancel();
        eprintln!("interrupted: stopping (press Ctrl-C again to stop at once)");
    });
}

/// Whether a signal asked the program to stop.
pub fn interrupted() -> bool {
    INTERRUPTED.load(Ordering::Relaxed)
}

/// The flag itself, for work that polls it in a library call (the experiments' figure
/// computations).
pub fn flag() -> &'static AtomicBool {
    &INTERRUPTED
}

/// The token of the signal, for a run of the library ([`larvamech::Simulation::with_cancel`],
/// [`larvamech::batch::run_batch_cancellable`]): it is set when the flag is.
pub fn cancel() -> Cancel {
    CANCEL.clone()
}

/// Returns [`Interrupted`] as an error once a signal has arrived, so that `?` unwinds.
pub fn check() -> Result<(), Interrupted> {
    if interrupted() {
        Err(Interrupted {
            kept: String::new(),
        })
    } else {
        Ok(())
    }
}

/// The command stopped on a signal; `main` turns this into exit code 130. `kept` says what
/// stayed on disk (empty: nothing new was written).
#[derive(Debug, thiserror::Error, Diagnostic)]
#[error("interrupted{}", if kept.is_empty() { String::new() } else { format!("; {kept}") })]
pub struct Interrupted {
    /// What was kept, as a sentence fragment.
    pub kept: String,
}
