//! Writing results to stdout without panicking when its reader has gone (`strapnav eval … |
//! head`): the rest of the output is dropped quietly; any other write error is reported once
//! on stderr.

use std::io::{ErrorKind, Write};
use std::sync::atomic::{AtomicBool, Ordering};

static GONE: AtomicBool = AtomicBool::new(false);

/// Write to stdout (see the module).
pub fn out(args: std::fmt::Arguments<'_>) {
    if GONE.load(Ordering::Relaxed) {
        return;
    }
    let mut stdout = std::io::stdout().lock();
    if let Err(e) = stdout.write_fmt(args).and_then(|()| stdout.flush()) {
        GONE.store(true, Ordering::Relaxed);
        if e.kind() != ErrorKind::BrokenPipe {
            eprintln!("strapnav: cannot write to stdout: {e}");
        }
    }
}

/// `println!` that never panics on a closed stdout.
macro_rules! say {
    ($($t:tt)*) => { $crate::say::out(format_args!("{}\n", format_args!($($t)*))) };
}

/// `print!` that never panics on a closed stdout.
macro_rules! say_raw {
    ($($t:tt)*) => { $crate::say::out(format_args!($($t)*)) };
}

pub(crate) use {say, say_raw};
