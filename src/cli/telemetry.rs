//! `flightbench inspect` and `flightbench export`: reading MCAP files back.

use flightbench::telemetry::export::{write_csv, MessagePath};
use flightbench::telemetry::read::{read_file, Inspection};
use flightbench::telemetry::TelemetryError;
use std::path::PathBuf;

#[derive(Debug, clap::Args)]
pub struct InspectArgs {
    /// MCAP file written by `flightbench run --mcap`.
    pub path: PathBuf,
}

#[derive(Debug, clap::Args)]
pub struct ExportArgs {
    /// MCAP file written by `flightbench run --mcap`.
    pub path: PathBuf,
    /// Comma-separated message paths (Foxglove syntax), e.g.
    /// `/plant/state.alpha_deg,/control/estimator.theta2_hat[1]`.
    #[arg(long, value_name = "PATHS", value_delimiter = ',', required = true)]
    pub paths: Vec<String>,
    /// CSV file to write (`-` for standard output).
    #[arg(long, value_name = "OUT")]
    pub csv: PathBuf,
}

/// Validate every CRC, decode every message with its embedded schema, print the summary.
pub fn inspect(args: &InspectArgs) -> anyhow::Result<i32> {
    let file = read_file(&args.path)?;
    let decoded = file.decode_all()?;
    let text = Inspection {
        file: &file,
        decoded,
    }
    .to_string();
    write_stdout(text.as_bytes())?;
    Ok(0)
}

/// Write to standard output; a closed pipe (`inspect … | head`) ends the output quietly.
fn write_stdout(bytes: &[u8]) -> Result<(), TelemetryError> {
    use std::io::Write as _;
    let mut out = std::io::stdout().lock();
    match out.write_all(bytes).and_then(|()| out.flush()) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => Err(TelemetryError::Io {
            path: PathBuf::from("<stdout>"),
            source: e,
        }),
        _ => Ok(()),
    }
}

/// Chosen message paths to CSV; nothing is written unless every path resolves.
pub fn export(args: &ExportArgs) -> anyhow::Result<i32> {
    let paths = args
        .paths
        .iter()
        .filter(|p| !p.trim().is_empty())
        .map(|p| MessagePath::parse(p))
        .collect::<Result<Vec<_>, _>>()?;
    if paths.is_empty() {
        anyhow::bail!("--paths names no message path");
    }
    let file = read_file(&args.path)?;
    let mut csv = Vec::new();
    let rows = write_csv(&file, &paths, &mut csv)?;
    if args.csv.as_os_str() == "-" {
        write_stdout(&csv)?;
    } else {
        if let Some(parent) = args.csv.parent().filter(|p| !p.as_os_str().is_empty()) {
            std::fs::create_dir_all(parent).map_err(|e| TelemetryError::Io {
                path: parent.to_path_buf(),
                source: e,
            })?;
        }
        std::fs::write(&args.csv, &csv).map_err(|e| TelemetryError::Io {
            path: args.csv.clone(),
            source: e,
        })?;
        eprintln!(
            "wrote {}: {rows} rows × {} paths",
            args.csv.display(),
            paths.len()
        );
    }
    Ok(0)
}
