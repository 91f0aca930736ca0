//! The `delayref` command-line tool; see `delayref --help`.

use clap::Parser;

fn main() {
    let args = delayref::cli::normalize_numeric_args(std::env::args_os());
    let cli = delayref::cli::Cli::parse_from(args);
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    if let Err(e) = delayref::cli::run(cli, &mut out) {
        eprintln!("error: {e}");
        std::process::exit(2);
    }
}
