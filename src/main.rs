//! The `jostle` command line. Everything it does goes through the library;
//! this file only parses arguments, prints and sets the exit code.

mod cli;

use clap::{CommandFactory, FromArgMatches};

fn main() {
    restore_sigpipe();
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or("warn")).init();
    let matches = cli::Cli::command().get_matches();
    let args = cli::Cli::from_arg_matches(&matches).unwrap_or_else(|e| e.exit());
    if let Err(e) = cli::dispatch(args, &matches) {
        eprintln!("jostle: error: {e}");
        std::process::exit(e.exit_code());
    }
}

/// Rust ignores SIGPIPE, so a closed pipe (`jostle info F | head`) turns the
/// next `println!` into a panic with a backtrace; a command-line tool
/// should end quietly instead, as `cat` does.
#[cfg(unix)]
fn restore_sigpipe() {
    // SAFETY: `signal` with the valid constants SIGPIPE and SIG_DFL only sets
    // the signal's disposition; it runs first thing in `main`, before any
    // thread exists that could race on it, and no handler is installed.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

#[cfg(not(unix))]
fn restore_sigpipe() {}
