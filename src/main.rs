use clap::Parser;

fn main() {
    // Behave like a Unix tool when the reader of stdout goes away (`velum ... | head`):
    // die quietly on SIGPIPE instead of panicking in println!.
    #[cfg(unix)]
    #[allow(unsafe_code)]
    // SAFETY: resetting a signal disposition to its default before any thread starts
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let cli = velum::cli::Cli::parse();
    // SIGTERM / SIGINT: a flag the long loops poll (a second signal exits at once),
    // for the commands that poll it; the others keep the default (they end at once;
    // their files are written atomically, so nothing is left half written)
    if velum::cli::polls_signals(&cli.command) {
        if let Err(e) = velum::cli::progress::install_signal_handlers() {
            eprintln!("warning: no SIGTERM/SIGINT handling ({e})");
        }
    }
    match velum::cli::dispatch(cli) {
        Ok(0) => {}
        Ok(code) => std::process::exit(code),
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(e.exit_code());
        }
    }
}
