//! The `delayref` command-line tool; see `delayref --help`.

use clap::Parser;

fn main() {
    let args = delayref_app::cli::normalize_numeric_args(std::env::args_os());
    let cli = delayref_app::cli::Cli::parse_from(args);
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    if let Err(e) = delayref_app::cli::run(cli, &mut out) {
        eprintln!("error: {e}");
        std::process::exit(e.exit_code());
    }
}
