//! Black-box tests of the `flightbench` binary: outputs, JSON contract, exit codes.

use crate::common;

use common::bin::{flightbench, stderr, stdout};

#[test]
fn trim_json_reports_the_model_md_check_values() {
    let o = flightbench(&["trim", "--json"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert!((v["vt_m_s"].as_f64().unwrap() - 139.2398).abs() < 1e-4);
    assert!((v["thrust_per_engine_n"].as_f64().unwrap() - 7258.56).abs() < 1e-2);
    assert!((v["deflections_deg"]["de"].as_f64().unwrap() + 3.74).abs() < 1e-4);
    for key in [
        "vt_dot_m_s2",
        "alpha_dot_rad_s",
        "beta_dot_rad_s",
        "p_dot_rad_s2",
        "q_dot_rad_s2",
        "r_dot_rad_s2",
    ] {
        assert!(v["residuals"][key].as_f64().unwrap().abs() < 1e-9, "{key}");
    }
}

#[test]
fn trim_with_uncertainty_and_options() {
    let o = flightbench(&[
        "trim",
        "--json",
        "--d-cz",
        "-0.2",
        "--d-cm",
        "0.06",
        "--altitude-m",
        "5000",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert!((v["vt_m_s"].as_f64().unwrap() - 112.3488).abs() < 1e-4);
    let table = flightbench(&["trim", "--alpha-deg", "10"]);
    assert_eq!(table.status.code(), Some(0));
    assert!(stdout(&table).contains("thrust per engine"));
}

#[test]
fn show_airframe_prints_the_embedded_document() {
    let o = flightbench(&["show", "airframe"]);
    assert_eq!(o.status.code(), Some(0));
    assert_eq!(
        stdout(&o),
        flightbench::model::airframe::BUILTIN_AIRFRAME_TOML
    );
}

#[test]
fn show_states_lists_every_closed_loop_state_once_as_a_message_path() {
    let o = flightbench(&["show", "states"]);
    assert_eq!(o.status.code(), Some(0));
    let text = stdout(&o);
    let paths: Vec<&str> = text.lines().collect();
    assert_eq!(paths.len(), flightbench::sim::closed_loop::N_CLOSED);
    let unique: std::collections::BTreeSet<&str> = paths.iter().copied().collect();
    assert_eq!(unique.len(), paths.len(), "a state listed twice");
    assert!(
        paths.iter().all(|p| p.starts_with('/') && p.contains('.')),
        "{text}"
    );
    assert_eq!(paths[0], "/plant/state.vt_m_s");
}

#[test]
fn a_failing_trim_exits_1_with_a_message() {
    let o = flightbench(&["trim", "--alpha-deg", "-5"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("did not converge"), "{}", stderr(&o));
}

#[test]
fn usage_errors_exit_2_and_help_exits_0() {
    assert_eq!(
        flightbench(&["trim", "--no-such-flag"]).status.code(),
        Some(2)
    );
    assert_eq!(
        flightbench(&["trim", "--alpha-deg", "abc"]).status.code(),
        Some(2)
    );
    assert_eq!(flightbench(&[]).status.code(), Some(2));
    for args in [
        &["--help"][..],
        &["trim", "--help"],
        &["show", "--help"],
        &["demo", "--help"],
    ] {
        let o = flightbench(args);
        assert_eq!(o.status.code(), Some(0), "{args:?}");
        assert!(stdout(&o).contains("Usage"), "{args:?}");
    }
}

#[test]
fn bad_airframe_file_exits_2_naming_file_field_value() {
    let dir = std::env::temp_dir().join(format!("flightbench-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("bad.toml");
    let text = flightbench::model::airframe::BUILTIN_AIRFRAME_TOML
        .replace("chord_m = 3.45", "chord_m = -3.45");
    std::fs::write(&path, text).unwrap();
    let o = flightbench(&["trim", "--airframe", path.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let err = stderr(&o);
    assert!(
        err.contains("bad.toml") && err.contains("geometry.chord_m") && err.contains("-3.45"),
        "{err}"
    );
}

#[test]
fn demo_runs_open_loop_and_stays_near_trim() {
    let o = flightbench(&["demo", "--duration-s", "5"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let out = stdout(&o);
    assert!(out.contains("RK4 steps"), "{out}");
    // The last table row: the doublet's response has decayed towards trim alpha (7.5°).
    let last = out
        .lines()
        .rev()
        .find(|l| l.trim_start().starts_with("5.00"))
        .unwrap();
    let alpha: f64 = last.split_whitespace().nth(2).unwrap().parse().unwrap();
    assert!((alpha - 7.5).abs() < 1.0, "alpha {alpha}");
}
