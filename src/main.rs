// As in the library: `!(x > 0.0)` refuses NaN too; tuples of slices are named where used.
#![allow(clippy::neg_cmp_op_on_partial_ord, clippy::type_complexity)]
use clap::{CommandFactory, FromArgMatches};

mod cli;

fn main() -> std::process::ExitCode {
    end_quietly_when_stdout_closes();
    let matches = cli::Cli::command().get_matches();
    let args = cli::Cli::from_arg_matches(&matches).unwrap_or_else(|e| e.exit());
    // Ctrl-C or a kill leaves no temporary file behind.
    mouthpiece::output::clean_up_when_interrupted();
    let result = cli::run(args, &cli::command_path(&matches));
    if mouthpiece::output::interrupted() {
        // The interrupt's cleaner is removing what was being written and then ends the
        // process by the signal; whatever error the interrupt caused is not the news.
        loop {
            std::thread::park();
        }
    }
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        // The reader of our standard output went away (`mouthpiece stream … | head`): as
        // for any Unix filter, that is the end of the job, not an error to report.
        Err(e) if is_broken_pipe(&e) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            let message = error_message(&e);
            // With `--progress json` the failure is its JSON line alone.
            if !cli::progress::report_failure(&message) {
                eprintln!("error: {message}");
            }
            std::process::ExitCode::FAILURE
        }
    }
}

/// `mouthpiece version | head -1`: a `println!` to a pipe whose reader has gone panics in the
/// standard library; as for any Unix filter (and as `is_broken_pipe` does for the errors that
/// are returned), that ends the job quietly, with success.
fn end_quietly_when_stdout_closes() {
    let default = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        let payload = info.payload();
        let message = payload
            .downcast_ref::<String>()
            .map(String::as_str)
            .or_else(|| payload.downcast_ref::<&str>().copied())
            .unwrap_or("");
        if message.starts_with("failed printing to stdout") && message.contains("Broken pipe") {
            std::process::exit(0);
        }
        default(info)
    }));
}

/// Whether `e` comes from writing to a pipe whose reader has closed it.
fn is_broken_pipe(e: &anyhow::Error) -> bool {
    e.chain().any(|c| {
        c.downcast_ref::<std::io::Error>()
            .is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
    })
}

/// The error and its causes joined by ": " (see [`mouthpiece::error_chain`]).
fn error_message(e: &anyhow::Error) -> String {
    mouthpiece::error_chain(e.as_ref())
}
