//! Bad airframe input gives an error naming file, field and value — never a panic.

use flightbench::config::ConfigError;
use flightbench::model::airframe::{Airframe, BUILTIN_AIRFRAME_TOML};
use std::path::PathBuf;

fn write_temp(name: &str, text: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("flightbench-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

fn load_err(name: &str, text: &str) -> (ConfigError, String) {
    let path = write_temp(name, text);
    let e = Airframe::from_file(&path).unwrap_err();
    let msg = e.to_string();
    assert!(
        msg.contains(&path.display().to_string()),
        "error must name the file: {msg}"
    );
    (e, msg)
}

#[test]
fn builtin_airframe_loads_from_file_identically() {
    let path = write_temp("builtin.toml", BUILTIN_AIRFRAME_TOML);
    let a = Airframe::from_file(&path).unwrap();
    let b = Airframe::builtin();
    assert_eq!(a.spec, b.spec);
    assert_eq!(a.inertia, b.inertia);
}

#[test]
fn malformed_toml_names_line_field_and_value() {
    let text = BUILTIN_AIRFRAME_TOML.replace("mass_kg = 9295.44", "mass_kg = 9295.44.1");
    let (e, msg) = load_err("malformed.toml", &text);
    assert!(matches!(e, ConfigError::Parse { .. }), "{msg}");
    assert!(
        msg.contains("mass.mass_kg") && msg.contains("9295.44.1"),
        "{msg}"
    );
}

#[test]
fn wrong_type_names_field_and_value() {
    let text = BUILTIN_AIRFRAME_TOML.replace("span_m = 9.144", "span_m = \"wide\"");
    let (_, msg) = load_err("wrong_type.toml", &text);
    assert!(
        msg.contains("geometry.span_m") && msg.contains("wide"),
        "{msg}"
    );
}

#[test]
fn unknown_field_is_rejected_by_name() {
    let text = BUILTIN_AIRFRAME_TOML.replace("[geometry]", "[geometry]\nwing_sweep_deg = 40.0");
    let (e, msg) = load_err("unknown.toml", &text);
    match e {
        ConfigError::Parse { field, .. } => assert_eq!(field, "wing_sweep_deg"),
        other => panic!("{other}"),
    }
    assert!(msg.contains("40.0"), "{msg}");
}

#[test]
fn negative_mass_is_rejected_with_value() {
    let text = BUILTIN_AIRFRAME_TOML.replace("mass_kg = 9295.44", "mass_kg = -9295.44");
    let (e, msg) = load_err("negative.toml", &text);
    match &e {
        ConfigError::Invalid { field, value, .. } => {
            assert_eq!(field, "mass.mass_kg");
            assert_eq!(value, "-9295.44");
        }
        other => panic!("{other}"),
    }
    assert!(msg.contains("must be > 0"), "{msg}");
}

#[test]
fn nan_is_rejected_with_field() {
    let text = BUILTIN_AIRFRAME_TOML.replace("iy_kg_m2 = 75673.6", "iy_kg_m2 = nan");
    let (e, msg) = load_err("nan.toml", &text);
    match &e {
        ConfigError::Invalid { field, value, .. } => {
            assert_eq!(field, "mass.iy_kg_m2");
            assert_eq!(value, "NaN");
        }
        other => panic!("{other}"),
    }
    assert!(msg.contains("finite"), "{msg}");
}

#[test]
fn non_physical_inertia_and_unordered_limits_are_rejected() {
    let text = BUILTIN_AIRFRAME_TOML.replace("ixz_kg_m2 = 1331.4", "ixz_kg_m2 = 40000.0");
    let (_, msg) = load_err("gamma.toml", &text);
    assert!(
        msg.contains("mass.ixz_kg_m2") && msg.contains("Gamma"),
        "{msg}"
    );
    let text = BUILTIN_AIRFRAME_TOML.replace("thrust_max_n = 55000.0", "thrust_max_n = 5000.0");
    let (_, msg) = load_err("thrust.toml", &text);
    assert!(
        msg.contains("propulsion.thrust_max_n") && msg.contains("5000"),
        "{msg}"
    );
    let text =
        BUILTIN_AIRFRAME_TOML.replacen("rate_limit_deg_s = 80.0", "rate_limit_deg_s = 0.0", 1);
    let (_, msg) = load_err("rate.toml", &text);
    assert!(msg.contains("actuators.da.rate_limit_deg_s"), "{msg}");
}

#[test]
fn missing_file_is_an_io_error_naming_it() {
    let e = Airframe::from_file(std::path::Path::new("/nonexistent/airframe.toml")).unwrap_err();
    assert!(matches!(e, ConfigError::Io { .. }));
    assert!(e.to_string().contains("/nonexistent/airframe.toml"));
}
