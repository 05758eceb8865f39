//! The `flightbench` binary: a thin layer over the library. This is the one place that maps
//! outcomes to exit codes: 0 ok, 1 failure (or a campaign or golden regression, or a failed
//! write such as a full disk), 2 usage or bad input to a campaign (spec, arguments, mismatched
//! directories) or a golden file that is missing, malformed or inconsistent
//! ([`flightbench_telemetry::golden::GoldenError::is_bad_input`]).

mod cli;

use clap::Parser;

fn main() {
    flightbench_io::signals::quiet_broken_pipe();
    let parsed = match cli::Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            // --help and --version are successes; everything else is a usage error (exit 2).
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            std::process::exit(code);
        }
    };
    let code = match cli::run(parsed) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            let golden_input = e
                .downcast_ref::<flightbench_telemetry::golden::GoldenError>()
                .is_some_and(|g| g.is_bad_input());
            match e.downcast_ref::<flightbench_campaign::CampaignError>() {
                Some(c) if c.is_usage() => 2,
                _ if golden_input => 2,
                _ => 1,
            }
        }
    };
    std::process::exit(code);
}
