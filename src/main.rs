use clap::Parser;

fn main() -> std::process::ExitCode {
    let cli = shared_intent::cli::Cli::parse();
    match shared_intent::cli::dispatch(cli) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
