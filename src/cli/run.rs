//! `flightbench run` and `flightbench list`.

use flightbench::metrics::MetricReport;
use flightbench::signals::Interrupt;
use flightbench::sim::runner::{run_scenario, run_scenario_until, RunResult};
use flightbench::sim::scenario::Scenario;
use flightbench::telemetry::{McapOptions, McapSink, Provenance, RunEnd};
use std::path::{Path, PathBuf};

#[derive(Debug, clap::Args)]
pub struct RunArgs {
    /// Built-in scenario name (see `flightbench list`) or scenario TOML file.
    pub scenario: String,
    /// Override a scenario value, e.g. `--set controller.a2=[6.3,6.3,6.3]` (TOML value syntax;
    /// repeatable).
    #[arg(long = "set", value_name = "PATH=VALUE")]
    pub overrides: Vec<String>,
    /// Print one JSON object (`scenario`, `status`, `metrics`, `wall_s`) instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Log every channel of the run to this MCAP file (parent directories are created). It is
    /// written as `PATH.PID.partial` and takes its name when complete; a failed file is
    /// removed, and only a killed process leaves the partial file (see `flightbench recover`).
    #[arg(long, value_name = "PATH")]
    pub mcap: Option<PathBuf>,
    /// Replace an existing MCAP file.
    #[arg(long, requires = "mcap")]
    pub force: bool,
    /// Log the per-step topics at every K-th step only (and the last), for a smaller file;
    /// metrics and events stay those of every step. Default 1: every channel at every step.
    #[arg(long, value_name = "K", requires = "mcap", default_value_t = 1,
          value_parser = clap::value_parser!(u64).range(1..))]
    pub mcap_every: u64,
}

pub fn list() -> anyhow::Result<i32> {
    let names = Scenario::builtin_names();
    let width = names.iter().map(|n| n.len()).max().unwrap_or(0);
    for name in names {
        let sc = Scenario::load(name, &[])?;
        println!("{name:<width$}  {}", sc.spec.description);
    }
    Ok(0)
}

pub fn show_scenario(name: &str, overrides: &[String]) -> anyhow::Result<i32> {
    let sc = Scenario::load(name, overrides)?;
    print!("{}", sc.resolved_toml);
    Ok(0)
}

pub fn run(args: &RunArgs) -> anyhow::Result<i32> {
    let sc = Scenario::load(&args.scenario, &args.overrides)?;
    let (result, signal_code) = match &args.mcap {
        Some(path) => run_logged(&sc, &args.scenario, path, args.force, args.mcap_every)?,
        None => (run_scenario(&sc, &mut [])?, None),
    };
    if args.json {
        let mut v = json_view(&result);
        v["airframe"] = serde_json::Value::String(sc.airframe.name.clone());
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        print_table(&result, &sc.airframe.name);
    }
    Ok(signal_code.unwrap_or(if result.is_ok() { 0 } else { 1 }))
}

/// Run with every channel logged to `path`. Ctrl-C ends the run early as an interrupted run;
/// the file is finished in every case and names how the run ended. The second value is the exit
/// code of a run stopped by a signal (128 + its number).
fn run_logged(
    sc: &Scenario,
    scenario_arg: &str,
    path: &Path,
    force: bool,
    every: u64,
) -> anyhow::Result<(RunResult, Option<i32>)> {
    // Never over the scenario file itself, a campaign's file or (without --force) any file.
    let inputs: Vec<&Path> = Some(Path::new(scenario_arg))
        .filter(|p| p.is_file())
        .into_iter()
        .collect();
    flightbench::clobber::check(path, &inputs, force)?;
    let provenance = Provenance::of_scenario(sc);
    let options = McapOptions {
        log_every_steps: every,
        ..McapOptions::default()
    };
    // Logging stays on this thread: handing the frames to a writer thread
    // (`McapSink::in_background`) measured slower on a loaded 2-core host
    // (`benches/telemetry.rs`: 125 vs 93 ms for 30 s of Herbst; the writer thread alone does
    // about 4× the simulation's work, so it cannot overlap much).
    let mut sink = McapSink::create(path, force, sc, &provenance, options)?;
    // SIGINT and SIGTERM end the run early as an interrupted run (a second one forces the exit);
    // without handlers (they could not be installed) a signal simply ends the process.
    let interrupt = Interrupt::install().unwrap_or_else(|_| Interrupt::manual());
    let result = run_scenario_until(sc, &mut [&mut sink], Some(interrupt.flag()));
    let end = match &result {
        Ok(r) => RunEnd::of(r),
        Err(e) => RunEnd::Failed(e.to_string()),
    };
    let summary = sink.finish_file(&end)?; // the error names the file
    let result = result?;
    let size = std::fs::metadata(path).map(|m| m.len()).unwrap_or(0);
    eprintln!(
        "wrote {}: {} samples, {} messages on {} topics, {} chunks, {:.2} MB",
        path.display(),
        summary.samples,
        summary.message_count,
        summary.messages.len(),
        summary.chunk_count,
        size as f64 / 1e6
    );
    if let Some(sig) = interrupt.signal() {
        eprintln!(
            "stopped by {} after {} steps; the file is complete up to there",
            Interrupt::name(sig),
            result.steps
        );
    }
    Ok((result, interrupt.exit_code()))
}

/// The JSON contract of `run --json`: `scenario`, `status`, `metrics`, `wall_s` (+ details).
pub fn json_view(r: &RunResult) -> serde_json::Value {
    serde_json::json!({
        "scenario": r.scenario,
        "status": r.status,
        "divergence": r.divergence,
        "metrics": r.metrics,
        "steps": r.steps,
        "wall_s": r.wall_s,
    })
}

/// Fixed-point for readable magnitudes, scientific beyond (a diverged run's numbers can be huge).
fn num(v: f64, prec: usize) -> String {
    if v.is_finite() && v.abs() < 1e7 {
        format!("{v:.prec$}")
    } else {
        format!("{v:.3e}")
    }
}

fn opt(v: Option<f64>) -> String {
    v.map_or_else(|| String::from("never"), |t| format!("{t:.3}"))
}

pub fn print_table(r: &RunResult, airframe: &str) {
    let m: &MetricReport = &r.metrics;
    println!("scenario {}  status {}", r.scenario, r.status);
    println!("  airframe {airframe}");
    println!(
        "  rmse_deg               {:>10.4}   (alpha {:.4} deg, beta {:.4} deg, ps {:.4} deg/s)",
        m.rmse_deg, m.rmse_alpha_deg, m.rmse_beta_deg, m.rmse_ps_dps
    );
    println!(
        "  max_error_deg          {:>10.4}   (max alpha error {:.4} deg)",
        m.max_error_deg, m.max_alpha_error_deg
    );
    println!(
        "  ec_j                   {:>10}   (with u_d: {})",
        num(m.ec_j, 1),
        num(m.ec_ud_j, 1)
    );
    println!(
        "  max |de|, |dz|, |dy|   {:>7.3} {:>7.3} {:>7.3} deg",
        m.max_de_deg, m.max_dz_deg, m.max_dy_deg
    );
    println!(
        "  manifold_time_s        {:>10}   (W1 {}, W2 {}, D1 {}, D2 {})",
        opt(m.manifold_time_s),
        opt(m.manifold_time_w1_s),
        opt(m.manifold_time_w2_s),
        opt(m.manifold_time_d1_s),
        opt(m.manifold_time_d2_s)
    );
    println!(
        "  track change {:.1} deg, max alpha {:.2} deg, Vt {:.1}–{:.1} m/s, max Qbar {:.0} Pa",
        m.track_change_deg, m.max_alpha_deg, m.min_vt_m_s, m.max_vt_m_s, m.max_qbar_pa
    );
    if m.time_outside_tables_s > 0.0 {
        println!(
            "  outside the aerodynamic tables for {:.3} s (clamped at the edge; see the /log events)",
            m.time_outside_tables_s
        );
    }
    println!("  actuator  mag_sat  rate_sat  episodes  longest_s  max_cmd_gap_deg");
    for (name, a) in m.actuators.entries() {
        println!(
            "  {name:<8} {:>8.4} {:>9.4} {:>9} {:>10.3} {:>16}",
            a.mag_sat_fraction,
            a.rate_sat_fraction,
            a.sat_episodes,
            a.longest_sat_s,
            num(a.max_cmd_gap_deg, 3)
        );
    }
    println!("  {} steps in {:.1} ms wall", r.steps, r.wall_s * 1e3);
}
