//! The `jostle` command line. Everything it does goes through the library;
//! this file only parses arguments, prints and sets the exit code.

mod cli;

use clap::{CommandFactory, FromArgMatches};

fn main() {
    set_signals();
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or("warn")).init();
    let matches = cli::Cli::command().get_matches();
    let args = cli::Cli::from_arg_matches(&matches).unwrap_or_else(|e| e.exit());
    if let Err(e) = cli::dispatch(args, &matches) {
        eprintln!("jostle: error: {e}");
        std::process::exit(e.exit_code());
    }
}

/// Signal dispositions for a command-line tool. Rust ignores SIGPIPE, so
/// a closed pipe (`jostle info F | head`) would turn the next `println!`
/// into a panic: back to the default, to end quietly as `cat` does. And
/// SIGXFSZ (a write past `ulimit -f`) would kill the process mid-file:
/// ignored, so the write fails with EFBIG and the run stops with a
/// message naming the file, its previous checkpoint intact.
#[cfg(unix)]
fn set_signals() {
    // SAFETY: `signal` with valid signal numbers and the constants SIG_DFL
    // and SIG_IGN only sets dispositions; it runs first thing in `main`,
    // before any thread exists that could race on it, and installs no
    // handler function.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
        libc::signal(libc::SIGXFSZ, libc::SIG_IGN);
    }
}

#[cfg(not(unix))]
fn set_signals() {}
