//! Bad airframe and campaign input gives an error naming file, field and value — never a panic.

use flightbench::campaign::{Campaign, CampaignError, DEFAULT_SPEC_TOML};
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
        ConfigError::Parse { field, .. } => assert_eq!(field, "geometry.wing_sweep_deg"),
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

/// The nightly spec with `from` replaced by `to` (exactly once: the edit must take).
fn nightly_with(from: &str, to: &str) -> String {
    assert_eq!(DEFAULT_SPEC_TOML.matches(from).count(), 1, "`{from}`");
    DEFAULT_SPEC_TOML.replacen(from, to, 1)
}

/// 1-based line of the first occurrence of `needle` in `text`.
fn line_of(text: &str, needle: &str) -> usize {
    let pos = text
        .find(needle)
        .unwrap_or_else(|| panic!("`{needle}` not in text"));
    text[..pos].matches('\n').count() + 1
}

/// Load campaign spec text as file `name`; it must be refused with a parse error naming the
/// file, the full field path `field` and the value `value`, on the line holding `at`.
#[track_caller]
fn assert_spec_parse_error(name: &str, text: &str, field: &str, value: &str, at: &str) {
    let e = match Campaign::from_toml_str(name, text, None) {
        Err(CampaignError::Config(e)) => e,
        Err(other) => panic!("expected a spec parse error, got: {other}"),
        Ok(_) => panic!("{name}: the spec loaded"),
    };
    let msg = e.to_string();
    for part in [name, &format!("field `{field}`"), &format!("= {value}:")] {
        assert!(msg.contains(part), "`{part}` missing from: {msg}");
    }
    match e {
        ConfigError::Parse {
            file,
            line,
            field: f,
            value: v,
            ..
        } => {
            assert_eq!(file, name, "{msg}");
            assert_eq!(f, field, "{msg}");
            assert_eq!(v, value, "{msg}");
            assert_eq!(line, line_of(text, at), "{msg}");
        }
        other => panic!("expected a parse error, got: {other}"),
    }
}

#[test]
fn unknown_distribution_kind_names_the_dispersion_by_index() {
    let text = nightly_with(
        "kind = \"normal\", mean = -0.10, sigma = 0.03",
        "kind = \"gauss\", mean = -0.10, sigma = 0.03",
    );
    assert_spec_parse_error(
        "gauss.toml",
        &text,
        "dispersions[2].dist.kind",
        "\"gauss\"",
        "kind = \"gauss\"",
    );
}

#[test]
fn unknown_dispersion_target_names_the_dispersion_by_index() {
    let text = nightly_with(
        "target = \"uncertainty.d_cy\"",
        "target = \"uncertainty.d_cq\"",
    );
    assert_spec_parse_error(
        "target.toml",
        &text,
        "dispersions[1].target",
        "\"uncertainty.d_cq\"",
        "uncertainty.d_cq",
    );
}

#[test]
fn string_in_a_correlation_matrix_names_the_group_and_element() {
    let text = nightly_with(
        "matrix = [[1.0, -0.5], [-0.5, 1.0]]",
        "matrix = [[1.0, \"strong\"], [-0.5, 1.0]]",
    );
    assert_spec_parse_error(
        "matrix.toml",
        &text,
        "correlations[0].matrix[0][1]",
        "\"strong\"",
        "\"strong\"",
    );
}

#[test]
fn unknown_key_in_a_distribution_is_named_under_its_dispersion() {
    let text = nightly_with(
        "kind = \"normal\", mean = -0.01, sigma = 0.005",
        "kind = \"normal\", mean = -0.01, sigma = 0.005, sd = 1",
    );
    assert_spec_parse_error("sd.toml", &text, "dispersions[0].dist.sd", "1", "sd = 1");
}

#[test]
fn errors_in_sub_tables_of_an_array_element_name_the_element() {
    // A dispersion written with a `[dispersions.dist]` sub-table after the correlation group:
    // it is the last element of `dispersions`, wherever it stands in the file.
    let n = DEFAULT_SPEC_TOML.matches("[[dispersions]]").count();
    let block = |max: &str| {
        format!(
            "{DEFAULT_SPEC_TOML}\n[[dispersions]]\ntarget = \"plant.iz_scale\"\n\
             [dispersions.dist]\nkind = \"uniform\"\nmin = 0.9\nmax = {max}\n"
        )
    };
    // The well-formed block loads: the error below is the value, not the layout.
    Campaign::from_toml_str("sub.toml", &block("1.1"), None).unwrap();
    let text = block("\"big\"");
    assert_spec_parse_error(
        "sub.toml",
        &text,
        &format!("dispersions[{n}].dist.max"),
        "\"big\"",
        "max = \"big\"",
    );
    // The same mistake in a plain table and in a dotted key keeps its table path.
    let text = nightly_with("count = 10 }", "count = \"ten\" }");
    assert_spec_parse_error("worst.toml", &text, "worst.count", "\"ten\"", "\"ten\"");
    let text = nightly_with("p95_rel = 0.15", "p95_rel = \"high\"");
    assert_spec_parse_error(
        "verdict.toml",
        &text,
        "verdict.p95_rel",
        "\"high\"",
        "p95_rel = ",
    );
}
