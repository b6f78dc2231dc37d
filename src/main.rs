//! The `jostle` command line. Everything it does goes through the library;
//! this file only parses arguments, prints and sets the exit code.

mod cli;

use clap::Parser;

fn main() {
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or("warn")).init();
    let args = cli::Cli::parse();
    if let Err(e) = cli::dispatch(args) {
        eprintln!("jostle: error: {e}");
        std::process::exit(e.exit_code());
    }
}
