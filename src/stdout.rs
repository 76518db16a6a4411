//! The program's standard output, where a closed pipe is no error: `springcut run | head -1`
//! closes it after one line. The rest of the output is then dropped quietly and the work goes
//! on to its end, its files written (`println!` would panic there, exit status 101).

use std::io::Write;
use std::sync::atomic::{AtomicBool, Ordering};

/// Set once a write failed: nothing more is written.
static GONE: AtomicBool = AtomicBool::new(false);

/// Writes `text` to stdout ([`outln!`](crate::outln) for a line). A reader that went away
/// (broken pipe) silences the rest; any other failure (a full disk) is said once on stderr.
pub fn write(text: std::fmt::Arguments<'_>) {
    if GONE.load(Ordering::Relaxed) {
        return;
    }
    let mut out = std::io::stdout().lock();
    if let Err(e) = out.write_fmt(text).and_then(|()| out.flush()) {
        GONE.store(true, Ordering::Relaxed);
        if e.kind() != std::io::ErrorKind::BrokenPipe {
            eprintln!("springcut: cannot write to stdout ({e}); the rest of the output is dropped");
        }
    }
}

/// Drops everything written from now on: a distributed run's ranks but rank 0
/// (`crate::cluster`), so that each line is printed once.
pub fn silence() {
    GONE.store(true, Ordering::Relaxed);
}

/// `println!` through [`write()`]: a closed stdout drops the line instead of panicking.
#[macro_export]
macro_rules! outln {
    ($($arg:tt)*) => {
        $crate::stdout::write(format_args!("{}\n", format_args!($($arg)*)))
    };
}
