//! `flightbench paper`: Table 2 of the paper beside the bench, and its conclusions.

use flightbench::paper::{self, PAPER_TABLE_2};

#[derive(Debug, clap::Args)]
pub struct PaperArgs {
    /// Print one JSON object (runs, metrics, conclusions) instead of tables.
    #[arg(long)]
    pub json: bool,
}

const LABELS: [(&str, &str); 8] = [
    ("aoa-ncea", "NCEA"),
    ("aoa-cea1", "CEA case 1 (slow)"),
    ("aoa-cea2", "CEA case 2 (medium)"),
    ("aoa-cea3", "CEA case 3 (fast)"),
    ("herbst-case1", "case 1: full compensation"),
    ("herbst-case2", "case 2: no parameter comp."),
    ("herbst-case3", "case 3: no compensation"),
    ("herbst-saturation", "fast roll (saturation case)"),
];

fn label(name: &str) -> &str {
    LABELS
        .iter()
        .find(|(n, _)| *n == name)
        .map_or(name, |(_, l)| l)
}

pub fn run(args: &PaperArgs) -> anyhow::Result<i32> {
    let cmp = paper::compare()?;
    let code = if cmp.all_expected_hold() { 0 } else { 1 };
    if args.json {
        println!("{}", serde_json::to_string_pretty(&cmp)?);
        return Ok(code);
    }
    println!("Zhou et al. (2021), Table 2, beside flightbench.");
    println!("The bench flies a documented SURROGATE airframe (MODEL.md §4): the paper's wind-tunnel data");
    println!(
        "are not public, so its numbers are for reference; the comparison is of conclusions.\n"
    );
    println!("Scenario (a): AOA tracking (bench | paper)");
    println!(
        "  {:<22} {:>17} {:>17} {:>23} {:>15} {:>15}",
        "method", "RMSE [deg]", "max error [deg]", "EC [J]", "max|de| [deg]", "max|dz| [deg]"
    );
    for (name, p) in PAPER_TABLE_2 {
        let Some(r) = cmp.run(name) else { continue };
        let m = &r.result.metrics;
        println!(
            "  {:<22} {:>8.4} | {:<6.4} {:>8.3} | {:<6.2} {:>10.4e} | {:<10.3e} {:>6.2} | {:<6.2} {:>6.2} | {:<6.2}",
            label(name),
            m.rmse_deg,
            p.rmse_deg,
            m.max_error_deg,
            p.max_error_deg,
            m.ec_j,
            p.ec_j,
            m.max_de_deg,
            p.max_de_deg,
            m.max_dz_deg,
            p.max_dz_deg
        );
    }
    println!("\nScenario (b): Herbst manoeuvre (the paper gives no table; commands designed for the surrogate)");
    println!(
        "  {:<28} {:>10} {:>10} {:>11} {:>13} {:>12} {:>10}",
        "case", "RMSE [deg]", "max error", "EC [J]", "manifold [s]", "track [deg]", "max alpha"
    );
    for name in [
        "herbst-case1",
        "herbst-case2",
        "herbst-case3",
        "herbst-saturation",
    ] {
        let Some(r) = cmp.run(name) else { continue };
        let m = &r.result.metrics;
        println!(
            "  {:<28} {:>10.4} {:>10.3} {:>11.4e} {:>13} {:>12.1} {:>10.2}",
            label(name),
            m.rmse_deg,
            m.max_error_deg,
            m.ec_j,
            m.manifold_time_s
                .map_or_else(|| "never".into(), |t| format!("{t:.3}")),
            m.track_change_deg,
            m.max_alpha_deg
        );
    }
    println!("\nThe paper's conclusions on this bench:");
    for c in &cmp.conclusions {
        let mark = match (c.holds, c.expected) {
            (true, _) => "holds         ",
            (false, false) => "not reproduced",
            (false, true) => "FAILS         ",
        };
        println!("  [{mark}] {:>2}. {}", c.id, c.claim);
        println!("                       {}", c.evidence);
    }
    if code != 0 {
        eprintln!("error: a conclusion the bench is expected to reproduce does not hold");
    }
    Ok(code)
}
