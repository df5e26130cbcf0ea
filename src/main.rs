use clap::Parser;

fn main() -> std::process::ExitCode {
    let cli = shared_intent::cli::Cli::parse();
    match shared_intent::cli::dispatch(cli) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", error_chain(&e));
            std::process::ExitCode::FAILURE
        }
    }
}

/// The context chain on one line. Library errors often already say their cause in their own
/// message (`{path}: {source}`), so a cause whose text is already there is not repeated.
fn error_chain(e: &anyhow::Error) -> String {
    let mut msg = e.to_string();
    for cause in e.chain().skip(1) {
        let text = cause.to_string();
        if !msg.contains(&text) {
            msg.push_str(": ");
            msg.push_str(&text);
        }
    }
    msg
}
