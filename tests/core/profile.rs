//! Command profiles (MODEL.md §8): KNOTS, RAMP, bump and step, their derivatives and bounds,
//! TOML round trips and validation errors.

use crate::common;
use common::*;
use flightbench::config::{parse_toml, ConfigError, Validator};
use flightbench::sim::profile::{Profile, StepDuringTransition, Transition};
use serde::{Deserialize, Serialize};

/// alpha_d of scenario (a), MODEL.md §8.1 [deg].
fn alpha_a() -> Profile {
    Profile::knots(&[
        (0.0, 7.5),
        (3.0, 7.5),
        (6.0, 20.0),
        (10.0, 20.0),
        (13.0, 0.0),
        (16.0, 0.0),
        (19.0, 12.0),
        (22.0, 12.0),
        (25.0, 7.5),
    ])
}

fn herbst_roll() -> Profile {
    Profile::Bump {
        t0_s: 6.0,
        duration_s: 4.0,
        peak: 45.0,
    }
}

#[test]
fn scenario_a_knots_hold_values_and_ramp_midpoints() {
    let p = alpha_a();
    // Holds, including before the first and after the last knot.
    for (t, y) in [
        (-1.0, 7.5),
        (0.0, 7.5),
        (2.0, 7.5),
        (3.0, 7.5),
        (6.0, 20.0),
        (8.0, 20.0),
        (10.0, 20.0),
        (13.0, 0.0),
        (15.0, 0.0),
        (19.0, 12.0),
        (21.0, 12.0),
        (25.0, 7.5),
        (30.0, 7.5),
    ] {
        assert_eq!(p.value(t), y, "alpha_d({t})");
        assert_eq!(p.derivative(t), 0.0, "alpha_d_dot({t})");
    }
    // Ramp midpoints are exactly the mean of the end values (SS(1/2) = 1/2).
    for (t, y) in [(4.5, 13.75), (11.5, 10.0), (17.5, 6.0), (23.5, 9.75)] {
        assert_eq!(p.value(t), y, "alpha_d({t})");
    }
    // Quarter point of the first ramp: SS(1/4) = 5/32.
    assert_close(
        "alpha_d(3.75)",
        p.value(3.75),
        7.5 + 12.5 * 5.0 / 32.0,
        1e-14,
    );
    // Monotone inside a ramp.
    assert!(p.value(4.0) < p.value(4.5) && p.value(4.5) < p.value(5.0));
    assert!(p.value(11.0) > p.value(12.0));
}

#[test]
fn scenario_a_knots_are_c1_and_derivative_is_analytic() {
    let p = alpha_a();
    // Central differences are O(eps²) inside a ramp but only O(a_max eps) at a knot, where the
    // acceleration jumps (the profile is C1, not C2).
    let eps = 1e-7;
    let tol = p.max_abs_accel() * eps + 1e-7;
    for i in 0..=300 {
        let t = -0.5 + 0.1 * i as f64;
        let fd = (p.value(t + eps) - p.value(t - eps)) / (2.0 * eps);
        assert_close(&format!("d/dt alpha_d at {t}"), p.derivative(t), fd, tol);
    }
    let eps = 1e-6;
    // At every knot: value continuous and one-sided slopes both → 0 (C1).
    for t in [0.0, 3.0, 6.0, 10.0, 13.0, 16.0, 19.0, 22.0, 25.0] {
        let left = (p.value(t) - p.value(t - eps)) / eps;
        let right = (p.value(t + eps) - p.value(t)) / eps;
        assert!(
            left.abs() < 1e-4 && right.abs() < 1e-4,
            "slopes at {t}: {left}, {right}"
        );
        assert!((p.value(t + eps) - p.value(t - eps)).abs() < 1e-9);
    }
}

#[test]
fn scenario_a_meets_the_design_rule_rates() {
    // MODEL.md §8.1: peak alpha_d rate ≤ 10°/s, acceleration ≤ 13.3°/s².
    let p = alpha_a();
    assert_close("max rate", p.max_abs_rate(), 10.0, 1e-12);
    assert_close("max accel", p.max_abs_accel(), 6.0 * 20.0 / 9.0, 1e-12);
    // The analytic maximum is attained at the mid-point of the 20 → 0 ramp.
    assert_close("rate at 11.5 s", p.derivative(11.5), -10.0, 1e-12);
    // And it bounds a dense sampling.
    let sampled = (0..30_000)
        .map(|i| p.derivative(i as f64 * 1e-3).abs())
        .fold(0.0, f64::max);
    assert!(sampled <= p.max_abs_rate() + 1e-12);
    assert!(sampled >= p.max_abs_rate() - 1e-9);
    assert_eq!(p.value_range(), (0.0, 20.0));
    assert_eq!(p.max_abs_value(), 20.0);
}

/// Composite Simpson rule on [a, b] with n (even) intervals.
fn simpson(f: impl Fn(f64) -> f64, a: f64, b: f64, n: usize) -> f64 {
    let h = (b - a) / n as f64;
    let mut s = f(a) + f(b);
    for i in 1..n {
        let w = if i % 2 == 1 { 4.0 } else { 2.0 };
        s += w * f(a + i as f64 * h);
    }
    s * h / 3.0
}

#[test]
fn herbst_bump_integral_is_90_degrees() {
    let p = herbst_roll();
    // The bump is C1 with a C∞ interior: Simpson on a grid aligned with [6, 10] is exact to
    // rounding; the wider interval checks that it is zero outside.
    let roll = simpson(|t| p.value(t), 4.0, 12.0, 8_000);
    assert_close("integral of ps_d", roll, 45.0 * 4.0 / 2.0, 1e-9);
    assert_close("peak", p.value(8.0), 45.0, 1e-12);
    assert_eq!(p.value(5.999), 0.0);
    assert_eq!(p.value(10.001), 0.0);
    assert_close(
        "max rate",
        p.max_abs_rate(),
        std::f64::consts::PI * 45.0 / 4.0,
        1e-12,
    );
    assert_close("rate at 7 s", p.derivative(7.0), p.max_abs_rate(), 1e-12);
    let eps = 1e-7;
    let tol = p.max_abs_accel() * eps + 1e-7;
    for i in 0..=100 {
        let t = 5.5 + 0.05 * i as f64;
        let fd = (p.value(t + eps) - p.value(t - eps)) / (2.0 * eps);
        assert_close(&format!("bump rate at {t}"), p.derivative(t), fd, tol);
    }
    // The fast roll of §8.3: the same 90° in t_r = 180/P.
    let fast = Profile::Bump {
        t0_s: 6.0,
        duration_s: 180.0 / 95.0,
        peak: 95.0,
    };
    assert_close(
        "fast roll",
        simpson(|t| fast.value(t), 6.0, 6.0 + 180.0 / 95.0, 8_000),
        90.0,
        1e-9,
    );
}

#[test]
fn ramp_and_sum_compose() {
    // Herbst thrust, MODEL.md §8.2: RAMP(T_trim → 45 kN over [0.5, 2]), hold,
    // RAMP(45 → 15 kN over [13, 16]), as a sum of two ramps.
    let t_trim = 7667.34;
    let p = Profile::sum(vec![
        Profile::Ramp {
            t0_s: 0.5,
            t1_s: 2.0,
            from: t_trim,
            to: 45e3,
        },
        Profile::Ramp {
            t0_s: 13.0,
            t1_s: 16.0,
            from: 0.0,
            to: -30e3,
        },
    ]);
    assert_eq!(p.value(0.0), t_trim);
    assert_eq!(p.value(5.0), 45e3);
    assert_eq!(p.value(14.5), 30e3);
    assert_eq!(p.value(20.0), 15e3);
    assert_eq!(p.derivative(1.25), 1.5 * (45e3 - t_trim) / 1.5);
    assert_eq!(
        p.transitions(),
        vec![
            Transition {
                start_s: 0.5,
                end_s: 2.0
            },
            Transition {
                start_s: 13.0,
                end_s: 16.0
            }
        ]
    );
    // Range of a sum is the sum of ranges (a bound): here [t_trim − 30 kN, 45 kN].
    assert_eq!(p.value_range(), (t_trim - 30e3, 45e3));
}

#[test]
fn step_inside_a_ramp_is_detected() {
    let base = alpha_a();
    let with_step = |t_s: f64| {
        Profile::sum(vec![
            base.clone(),
            Profile::Step {
                t_s,
                before: 0.0,
                after: 2.0,
            },
        ])
    };
    assert_eq!(
        with_step(5.0).step_during_transition(),
        Some(StepDuringTransition {
            step_s: 5.0,
            transition: Transition {
                start_s: 3.0,
                end_s: 6.0
            }
        })
    );
    // At a ramp's end, or during a hold: fine.
    assert_eq!(with_step(6.0).step_during_transition(), None);
    assert_eq!(with_step(8.0).step_during_transition(), None);
    // A step with no jump is not a step.
    let no_jump = Profile::sum(vec![
        base.clone(),
        Profile::Step {
            t_s: 5.0,
            before: 1.0,
            after: 1.0,
        },
    ]);
    assert_eq!(no_jump.step_during_transition(), None);
    assert_eq!(no_jump.max_abs_rate(), base.max_abs_rate());
    let v = Validator::new("scenario.toml");
    assert_eq!(
        with_step(5.0).validate_no_step_during_transition(&v, "commands.alpha_deg"),
        Err(ConfigError::Invalid {
            file: "scenario.toml".into(),
            field: "commands.alpha_deg.t_s".into(),
            value: "5".into(),
            reason: "step lies inside the transition over [3, 6] s of the same profile".into(),
        })
    );
    // The step takes its new value at t_s and the rate bound reports the jump.
    let p = with_step(8.0);
    assert_eq!(p.value(8.0) - p.value(7.999_999), 2.0);
    assert_eq!(p.max_abs_rate(), f64::INFINITY);
}

#[derive(Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Commands {
    alpha_deg: Profile,
    beta_deg: Profile,
    ps_dps: Profile,
    thrust_n: Profile,
}

const COMMANDS_TOML: &str = r#"
alpha_deg = { kind = "knots", knots = [[0, 7.5], [1, 7.5], [3, 70], [13, 70], [17, 20]] }
beta_deg = { kind = "constant", value = 0 }
ps_dps = { kind = "bump", t0_s = 6, duration_s = 4, peak = 45 }

[thrust_n]
kind = "sum"
terms = [
  { kind = "ramp", t0_s = 0.5, t1_s = 2, from = 7667.34, to = 45000 },
  { kind = "step", t_s = 20, before = 0, after = -1000.5 },
]
"#;

fn commands() -> Commands {
    Commands {
        alpha_deg: Profile::knots(&[
            (0.0, 7.5),
            (1.0, 7.5),
            (3.0, 70.0),
            (13.0, 70.0),
            (17.0, 20.0),
        ]),
        beta_deg: Profile::constant(0.0),
        ps_dps: herbst_roll(),
        thrust_n: Profile::sum(vec![
            Profile::Ramp {
                t0_s: 0.5,
                t1_s: 2.0,
                from: 7667.34,
                to: 45e3,
            },
            Profile::Step {
                t_s: 20.0,
                before: 0.0,
                after: -1000.5,
            },
        ]),
    }
}

#[test]
fn toml_round_trip() {
    let parsed: Commands = parse_toml("herbst.toml", COMMANDS_TOML).unwrap();
    assert_eq!(parsed, commands());
    let text = toml::to_string(&parsed).unwrap();
    let again: Commands = parse_toml("again.toml", &text).unwrap();
    assert_eq!(again, parsed, "re-serialised:\n{text}");
    // The values survive too (not only the structure).
    assert_eq!(again.alpha_deg.value(2.0), (7.5 + 70.0) / 2.0);
    assert_eq!(again.thrust_n.value(25.0), 45e3 - 1000.5);
    let v = Validator::new("herbst.toml");
    for (name, p) in [
        ("alpha_deg", &again.alpha_deg),
        ("beta_deg", &again.beta_deg),
        ("ps_dps", &again.ps_dps),
        ("thrust_n", &again.thrust_n),
    ] {
        p.validate(&v, name).unwrap();
    }
}

#[test]
fn unknown_kind_and_unknown_field_are_rejected_with_their_names() {
    let bad_field =
        "alpha_deg = { kind = \"bump\", t0_s = 6, duration_s = 4, peak = 45, width = 1 }\n\
                     beta_deg = { kind = \"constant\", value = 0 }\n\
                     ps_dps = { kind = \"constant\", value = 0 }\n\
                     thrust_n = { kind = \"constant\", value = 7000 }\n";
    match parse_toml::<Commands>("s.toml", bad_field) {
        Err(ConfigError::Parse { field, message, .. }) => {
            assert_eq!(field, "alpha_deg.width", "{message}");
        }
        other => panic!("expected a parse error, got {other:?}"),
    }
    let bad_kind = bad_field.replace(
        "kind = \"bump\", t0_s = 6, duration_s = 4, peak = 45, width = 1",
        "kind = \"sine\", value = 1",
    );
    match parse_toml::<Commands>("s.toml", &bad_kind) {
        Err(ConfigError::Parse { message, line, .. }) => {
            assert!(message.contains("sine"), "{message}");
            assert_eq!(line, 1);
        }
        other => panic!("expected a parse error, got {other:?}"),
    }
}

/// Assert that validation fails with exactly this field, value and (a part of the) reason.
#[track_caller]
fn assert_invalid(p: &Profile, field: &str, value: &str, reason_part: &str) {
    let v = Validator::new("scenario.toml");
    match p.validate(&v, "commands.alpha_deg") {
        Err(ConfigError::Invalid {
            file,
            field: f,
            value: val,
            reason,
        }) => {
            assert_eq!(file, "scenario.toml");
            assert_eq!(f, field, "{reason}");
            assert_eq!(val, value, "{reason}");
            assert!(reason.contains(reason_part), "{reason}");
            // The message a user sees carries all three.
            let msg = ConfigError::Invalid {
                file,
                field: f,
                value: val,
                reason,
            }
            .to_string();
            assert!(msg.contains(field) && msg.contains(value), "{msg}");
        }
        other => panic!("expected an Invalid error for {field}, got {other:?}"),
    }
}

#[test]
fn every_validation_error_names_field_and_value() {
    assert_invalid(
        &Profile::knots(&[(0.0, 7.5), (3.0, 7.5), (3.0, 20.0)]),
        "commands.alpha_deg.knots[2][0]",
        "3",
        "strictly increasing (previous knot time 3)",
    );
    assert_invalid(
        &Profile::knots(&[(0.0, 7.5), (3.0, 7.5), (2.0, 20.0)]),
        "commands.alpha_deg.knots[2][0]",
        "2",
        "strictly increasing",
    );
    assert_invalid(
        &Profile::knots(&[(0.0, 7.5), (3.0, f64::NAN)]),
        "commands.alpha_deg.knots[1][1]",
        "NaN",
        "finite",
    );
    assert_invalid(
        &Profile::knots(&[(f64::INFINITY, 7.5)]),
        "commands.alpha_deg.knots[0][0]",
        "inf",
        "finite",
    );
    assert_invalid(
        &Profile::Knots { knots: vec![] },
        "commands.alpha_deg.knots",
        "[]",
        "at least one knot",
    );
    assert_invalid(
        &Profile::Bump {
            t0_s: 6.0,
            duration_s: 0.0,
            peak: 45.0,
        },
        "commands.alpha_deg.duration_s",
        "0",
        "> 0",
    );
    assert_invalid(
        &Profile::Bump {
            t0_s: 6.0,
            duration_s: -4.0,
            peak: 45.0,
        },
        "commands.alpha_deg.duration_s",
        "-4",
        "> 0",
    );
    assert_invalid(
        &Profile::Bump {
            t0_s: 6.0,
            duration_s: 4.0,
            peak: f64::NAN,
        },
        "commands.alpha_deg.peak",
        "NaN",
        "finite",
    );
    assert_invalid(
        &Profile::Ramp {
            t0_s: 3.0,
            t1_s: 3.0,
            from: 0.0,
            to: 1.0,
        },
        "commands.alpha_deg.t1_s",
        "3",
        "must be > t0_s = 3",
    );
    assert_invalid(
        &Profile::Ramp {
            t0_s: 0.0,
            t1_s: 3.0,
            from: f64::NEG_INFINITY,
            to: 1.0,
        },
        "commands.alpha_deg.from",
        "-inf",
        "finite",
    );
    assert_invalid(
        &Profile::Step {
            t_s: f64::NAN,
            before: 0.0,
            after: 1.0,
        },
        "commands.alpha_deg.t_s",
        "NaN",
        "finite",
    );
    assert_invalid(
        &Profile::constant(f64::INFINITY),
        "commands.alpha_deg.value",
        "inf",
        "finite",
    );
    assert_invalid(
        &Profile::sum(vec![]),
        "commands.alpha_deg.terms",
        "[]",
        "at least one term",
    );
    // Errors inside a sum carry the term's index.
    assert_invalid(
        &Profile::sum(vec![
            alpha_a(),
            Profile::Bump {
                t0_s: 6.0,
                duration_s: 0.0,
                peak: 1.0,
            },
        ]),
        "commands.alpha_deg.terms[1].duration_s",
        "0",
        "> 0",
    );
    // And the valid profiles of MODEL.md §8 pass.
    let v = Validator::new("scenario.toml");
    alpha_a().validate(&v, "a").unwrap();
    herbst_roll().validate(&v, "b").unwrap();
}
