//! What the examples share on their command line: positional arguments checked with an error
//! that names the argument, the value and what is allowed (exit 2, never a panic or a silent
//! default), and output that ends quietly when its reader leaves (`| head`), where `println!`
//! would panic.

// Each example uses the part it needs.
#![allow(dead_code)]

use std::fmt;
use std::io::{self, Write};
use std::str::FromStr;

/// An example's positional arguments and its usage line.
pub struct Args {
    values: Vec<String>,
    usage: &'static str,
}

impl Args {
    /// The process's arguments; more than `most` of them is an error.
    pub fn new(usage: &'static str, most: usize) -> Args {
        let values: Vec<String> = std::env::args().skip(1).collect();
        let args = Args { values, usage };
        if args.values.len() > most {
            args.fail(&format!(
                "at most {most} arguments are taken, got {}: {:?}",
                args.values.len(),
                args.values
            ));
        }
        args
    }

    /// Argument `i` (from 0), called `name`: `default` when absent, else its value parsed and
    /// accepted by `ok`; `allowed` says what is accepted, for the error.
    pub fn get<T: FromStr>(
        &self,
        i: usize,
        name: &str,
        default: T,
        allowed: &str,
        ok: impl Fn(&T) -> bool,
    ) -> T {
        match self.values.get(i) {
            None => default,
            Some(text) => match text.parse::<T>() {
                Ok(v) if ok(&v) => v,
                _ => self.fail(&format!("{name} must be {allowed}, got {text:?}")),
            },
        }
    }

    /// Argument `i`, called `name`: one of `options`, `default` when absent.
    pub fn choice(
        &self,
        i: usize,
        name: &str,
        default: &'static str,
        options: &[&'static str],
    ) -> &'static str {
        match self.values.get(i) {
            None => default,
            Some(text) => match options.iter().find(|o| **o == text.as_str()) {
                Some(o) => o,
                None => self.fail(&format!(
                    "{name} must be one of {}, got {text:?}",
                    options.join(", ")
                )),
            },
        }
    }

    /// The error, then the usage line, on standard error; exit 2.
    pub fn fail(&self, message: &str) -> ! {
        eprintln!("error: {message}");
        eprintln!("usage: {}", self.usage);
        std::process::exit(2);
    }
}

/// Writes `text` and a newline to standard output; a reader gone (a closed pipe) ends the
/// example with exit 0, since what it was asked to print is no longer wanted; any other
/// failure to write ends it with exit 1.
pub fn line(text: fmt::Arguments<'_>) {
    let mut out = io::stdout().lock();
    if let Err(e) = writeln!(out, "{text}").and_then(|()| out.flush()) {
        if e.kind() == io::ErrorKind::BrokenPipe {
            std::process::exit(0);
        }
        eprintln!("error: cannot write to standard output: {e}");
        std::process::exit(1);
    }
}

/// `println!` through [`line`].
macro_rules! say {
    ($($arg:tt)*) => {
        $crate::cli::line(format_args!($($arg)*))
    };
}
pub(crate) use say;
