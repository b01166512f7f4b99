//! The `crackle` command: parse, run, and turn the result into an exit code
//! (0 success, 2 bad input, 130 interrupted by a signal with a checkpoint written, 1 anything
//! else).

mod cli;

use std::process::ExitCode;

fn main() -> ExitCode {
    match cli::main() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) if e.downcast_ref::<cli::StdoutClosed>().is_some() => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("crackle: error: {}", one_line(&format!("{e:#}")));
            let bad_input = e
                .downcast_ref::<crackle::Error>()
                .map(|e| e.is_bad_input())
                .or_else(|| e.downcast_ref::<crackle::ConfigError>().map(|_| true))
                .unwrap_or(false);
            let interrupted = matches!(
                e.downcast_ref::<crackle::Error>(),
                Some(crackle::Error::Interrupted(_))
            );
            ExitCode::from(if bad_input {
                2
            } else if interrupted {
                130
            } else {
                1
            })
        }
    }
}

fn one_line(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ")
}
