use clap::Parser;

fn main() {
    let cli = velum::cli::Cli::parse();
    if let Err(e) = velum::commands::dispatch(cli) {
        eprintln!("error: {e}");
        std::process::exit(e.exit_code());
    }
}
