use clap::Parser;

mod cli;

fn main() -> std::process::ExitCode {
    let args = cli::Cli::parse();
    match cli::run(args) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            let message = error_message(&e);
            cli::progress::report_failure(&message);
            eprintln!("error: {message}");
            std::process::ExitCode::FAILURE
        }
    }
}

/// The error and its causes joined by ": " (see [`mouthpiece::error_chain`]).
fn error_message(e: &anyhow::Error) -> String {
    mouthpiece::error_chain(e.as_ref())
}
