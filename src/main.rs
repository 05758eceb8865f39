//! The `flightbench` binary: a thin layer over the library, and the one place that maps outcomes
//! to exit codes. Every subcommand (nested ones included) follows one contract:
//!
//! | Exit | Meaning | Examples |
//! |------|---------|----------|
//! | 0 | success (also `--help`, `--version`) | a run that flew, a check that passed |
//! | 1 | a failed check or regression; an I/O failure | a diverged run, no level trim at that angle of attack, a moved golden, a campaign regression, a damaged MCAP file, an output that cannot be written (a full disk, a path under a file) |
//! | 2 | bad input or usage | an unknown scenario, airframe or campaign name; a missing or malformed TOML, spec, airframe or table file, or an input that is not an MCAP file; a bad `--set` or flag value; a refused output path (an existing file without `--force`, an input of the command, a campaign's own file) |
//! | 130, 143 | interrupted by SIGINT, SIGTERM | a run or campaign stopped at a safe point |
//!
//! A command decides 0 or 1 for what it checked; an error it returns is classified here by
//! walking its [`anyhow::Error`] chain, outermost first, down to the first library error whose
//! type tells bad input from failure ([`Classify`]); an error no type classifies is a failure.
//! A clap usage error is 2.

mod cli;

use clap::Parser;
use std::error::Error as StdError;
use std::io::Write;
use std::path::{Path, PathBuf};

use flightbench_campaign::CampaignError;
use flightbench_core::config::ConfigError;
use flightbench_core::model::table::TableError;
use flightbench_core::model::TrimError;
use flightbench_core::sim::scenario::ScenarioError;
use flightbench_io::clobber::Clobber;
use flightbench_io::OutputError;
use flightbench_telemetry::golden::GoldenError;
use flightbench_telemetry::TelemetryError;

/// How an error ends the process.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Outcome {
    /// Bad input or usage: exit 2.
    BadInput,
    /// A failed check or an I/O failure: exit 1.
    Failed,
    /// Stopped by this signal at a safe point: exit 128 + signal.
    Interrupted(i32),
}

impl Outcome {
    fn code(self) -> i32 {
        match self {
            Outcome::BadInput => 2,
            Outcome::Failed => 1,
            Outcome::Interrupted(signal) => 128 + signal,
        }
    }
}

/// What the command was given to read: an error reading one of these is bad input.
struct Context {
    inputs: Vec<PathBuf>,
}

impl Context {
    fn is_input(&self, path: &Path) -> bool {
        self.inputs.iter().any(|p| p == path)
    }
}

/// A library error that knows whether it is bad input or a failure; `None` leaves the decision
/// to the errors further down the chain.
trait Classify {
    fn outcome(&self, cx: &Context) -> Option<Outcome>;
}

fn bad_input_if(bad: bool) -> Option<Outcome> {
    Some(if bad {
        Outcome::BadInput
    } else {
        Outcome::Failed
    })
}

impl Classify for cli::BadInput {
    fn outcome(&self, _: &Context) -> Option<Outcome> {
        Some(Outcome::BadInput)
    }
}

/// A configuration document (airframe, scenario, golden TOML) that cannot be read, does not
/// parse or holds a bad value.
impl Classify for ConfigError {
    fn outcome(&self, _: &Context) -> Option<Outcome> {
        Some(Outcome::BadInput)
    }
}

/// Every scenario error is about the scenario given: unknown, malformed, a `base` cycle, or an
/// initial condition that cannot be trimmed.
impl Classify for ScenarioError {
    fn outcome(&self, _: &Context) -> Option<Outcome> {
        Some(Outcome::BadInput)
    }
}

/// A table file of an airframe's aerodynamic data that cannot be read or is malformed.
impl Classify for TableError {
    fn outcome(&self, _: &Context) -> Option<Outcome> {
        Some(Outcome::BadInput)
    }
}

/// A request outside the trim's domain is a bad value; a trim that does not exist there (no
/// convergence, a deflection or thrust out of range) is the answer to the question asked.
impl Classify for TrimError {
    fn outcome(&self, _: &Context) -> Option<Outcome> {
        bad_input_if(matches!(self, TrimError::InvalidRequest { .. }))
    }
}

impl Classify for Clobber {
    fn outcome(&self, _: &Context) -> Option<Outcome> {
        Some(Outcome::BadInput)
    }
}

impl Classify for OutputError {
    fn outcome(&self, _: &Context) -> Option<Outcome> {
        bad_input_if(self.is_refusal())
    }
}

impl Classify for CampaignError {
    fn outcome(&self, _: &Context) -> Option<Outcome> {
        match self {
            CampaignError::Interrupted { signal, .. } => Some(Outcome::Interrupted(*signal)),
            e => bad_input_if(e.is_usage()),
        }
    }
}

impl Classify for GoldenError {
    fn outcome(&self, _: &Context) -> Option<Outcome> {
        bad_input_if(self.is_bad_input())
    }
}

impl Classify for TelemetryError {
    fn outcome(&self, cx: &Context) -> Option<Outcome> {
        use TelemetryError as T;
        match self {
            // Reading a file the command was given, or writing one.
            T::Io { path, .. } => bad_input_if(cx.is_input(path)),
            T::Removed { error, .. } => error.outcome(cx),
            T::Clobber(c) => c.outcome(cx),
            T::Output(o) => o.outcome(cx),
            // A refused output, an input that is no MCAP file at all, a bad message path or
            // option value.
            T::SpecialOutput { .. }
            | T::Empty { .. }
            | T::NotMcap { .. }
            | T::BadPath { .. }
            | T::UnknownTopic { .. }
            | T::UnknownField { .. }
            | T::NotNumeric { .. }
            | T::Option { .. } => Some(Outcome::BadInput),
            // A damaged MCAP file fails its check; writing, encoding, serving failed.
            _ => Some(Outcome::Failed),
        }
    }
}

/// The outcome of one error of a chain, if its type is one that classifies.
fn classify_one(e: &(dyn StdError + 'static), cx: &Context) -> Option<Outcome> {
    macro_rules! try_types {
        ($($t:ty),* $(,)?) => {
            $(
                if let Some(x) = e.downcast_ref::<$t>() {
                    return x.outcome(cx);
                }
            )*
        };
    }
    try_types!(
        cli::BadInput,
        CampaignError,
        GoldenError,
        TelemetryError,
        OutputError,
        Clobber,
        ScenarioError,
        ConfigError,
        TableError,
        TrimError,
    );
    if e.downcast_ref::<std::io::Error>().is_some() {
        return Some(Outcome::Failed);
    }
    None
}

/// The outcome of an error: the outermost error of its chain that classifies decides; an error
/// nothing classifies is a failure.
fn classify(e: &anyhow::Error, cx: &Context) -> Outcome {
    e.chain()
        .find_map(|cause| classify_one(cause, cx))
        .unwrap_or(Outcome::Failed)
}

/// The error and its causes, `: `-separated, each once: a library error that prints its source
/// in its own message (`{path}: {source}`) is not followed by that source again.
fn message(e: &anyhow::Error) -> String {
    let mut text = String::new();
    for cause in e.chain() {
        let part = cause.to_string();
        if text.is_empty() {
            text = part;
        } else if !text.contains(&part) {
            text.push_str(": ");
            text.push_str(&part);
        }
    }
    text
}

/// A panic of `print!` on a standard output that accepts no more bytes (a full disk,
/// `/dev/full`) is an I/O failure: a message and exit 1, not a panic report (exit 101). A closed
/// pipe keeps its quiet exit 0 ([`flightbench_io::signals::quiet_broken_pipe`]).
fn stdout_failure_is_an_error() {
    let previous = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        let payload = info
            .payload()
            .downcast_ref::<String>()
            .map(String::as_str)
            .or_else(|| info.payload().downcast_ref::<&str>().copied())
            .unwrap_or("");
        if let Some(reason) = payload.strip_prefix("failed printing to stdout: ") {
            if !reason.contains("Broken pipe") {
                eprintln!("error: cannot write standard output: {reason}");
                std::process::exit(Outcome::Failed.code());
            }
        }
        previous(info);
    }));
}

/// Flush standard output before exiting (the exit would drop an error): an output that cannot
/// be written fails the command.
fn flush_stdout(code: i32) -> i32 {
    match std::io::stdout().flush() {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => {
            eprintln!("error: cannot write standard output: {e}");
            if code == 0 {
                Outcome::Failed.code()
            } else {
                code
            }
        }
        _ => code,
    }
}

fn main() {
    flightbench_io::signals::quiet_broken_pipe();
    stdout_failure_is_an_error();
    let parsed = match cli::Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            // --help and --version are successes; everything else is a usage error (exit 2).
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            std::process::exit(flush_stdout(code));
        }
    };
    let cx = Context {
        inputs: cli::input_files(&parsed),
    };
    let code = match cli::run(parsed) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {}", message(&e));
            classify(&e, &cx).code()
        }
    };
    std::process::exit(flush_stdout(code));
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cx(inputs: &[&str]) -> Context {
        Context {
            inputs: inputs.iter().map(PathBuf::from).collect(),
        }
    }

    fn code(e: anyhow::Error, inputs: &[&str]) -> i32 {
        classify(&e, &cx(inputs)).code()
    }

    fn io(kind: std::io::ErrorKind) -> std::io::Error {
        std::io::Error::new(kind, "test")
    }

    #[test]
    fn library_errors_deep_in_the_chain_decide() {
        let config = ConfigError::Invalid {
            file: "a.toml".into(),
            field: "geometry.chord_m".into(),
            value: "-1".into(),
            reason: "must be > 0".into(),
        };
        assert_eq!(code(anyhow::Error::new(config.clone()), &[]), 2);
        let wrapped = anyhow::Error::new(CampaignError::Config(config)).context("loading");
        assert_eq!(code(wrapped, &[]), 2);
        let io_failure = anyhow::Error::new(io(std::io::ErrorKind::StorageFull)).context("x");
        assert_eq!(code(io_failure, &[]), 1);
        assert_eq!(code(anyhow::anyhow!("no type"), &[]), 1);
        assert_eq!(code(anyhow::Error::new(cli::BadInput::new("--x")), &[]), 2);
    }

    #[test]
    fn telemetry_io_is_bad_input_only_on_an_input_and_removed_files_keep_their_cause() {
        let read = || TelemetryError::io("in.mcap", io(std::io::ErrorKind::NotFound));
        assert_eq!(code(read().into(), &["in.mcap"]), 2);
        assert_eq!(code(read().into(), &["other.mcap"]), 1);
        let removed = |error| TelemetryError::Removed {
            partial: "out.mcap.partial".into(),
            error: Box::new(error),
        };
        let full = TelemetryError::io("out.mcap", io(std::io::ErrorKind::StorageFull));
        assert_eq!(code(removed(full).into(), &["in.mcap"]), 1);
        let exists = TelemetryError::Clobber(Clobber::Exists {
            output: "out.mcap".into(),
        });
        assert_eq!(code(removed(exists).into(), &[]), 2);
    }

    #[test]
    fn a_source_a_message_already_holds_is_printed_once() {
        let e = anyhow::Error::new(TelemetryError::io(
            "out/sub",
            io(std::io::ErrorKind::NotADirectory),
        ));
        assert_eq!(message(&e), "out/sub: test");
        let e = anyhow::Error::new(io(std::io::ErrorKind::NotFound)).context("reading spec.toml");
        assert_eq!(message(&e), "reading spec.toml: test");
    }

    #[test]
    fn refusals_usage_and_signals() {
        let clobber = Clobber::Exists {
            output: "o.csv".into(),
        };
        assert_eq!(code(clobber.clone().into(), &[]), 2);
        assert_eq!(code(OutputError::Refused(clobber).into(), &[]), 2);
        let write = OutputError::io(Path::new("o"), io(std::io::ErrorKind::StorageFull));
        assert_eq!(code(write.into(), &[]), 1);
        let stopped = CampaignError::Interrupted {
            signal: 15,
            what: String::new(),
        };
        assert_eq!(code(stopped.into(), &[]), 143);
        let io = CampaignError::Io {
            path: "d".into(),
            doing: None,
            source: std::io::Error::from(std::io::ErrorKind::StorageFull),
        };
        assert_eq!(code(io.into(), &[]), 1);
        let trim = TrimError::InvalidRequest {
            field: "alpha_deg",
            value: 90.0,
            reason: "",
        };
        assert_eq!(code(trim.into(), &[]), 2);
        let no_trim = TrimError::NotConverged {
            alpha_deg: -5.0,
            altitude_m: 0.0,
            iterations: 1,
            residual: 1.0,
        };
        assert_eq!(code(no_trim.into(), &[]), 1);
    }
}
