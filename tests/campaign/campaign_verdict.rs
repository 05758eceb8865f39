//! The verdict against a baseline: a campaign compared with itself passes, a campaign flown
//! with a deliberately degraded gain fails naming the metric, and the demonstrated pass rate
//! is the binomial (order-statistics) bound.

use crate::common::campaign as common;

use common::*;
use flightbench::campaign::compare::compare;
use flightbench::campaign::output::Shard;
use flightbench::campaign::run_campaign;
use flightbench::campaign::runner::{NoProgress, RunOptions};
use flightbench::campaign::stats::{demonstrated_pass_rate, runs_needed};
use flightbench::campaign::{Campaign, JsonRetainer};
use std::process::Command;

fn flightbench(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_flightbench"))
        .args(args)
        .output()
        .expect("binary runs")
}

#[test]
fn self_comparison_passes_and_a_degraded_gain_is_a_named_regression() {
    let base = fresh_dir("verdict/baseline");
    run_into(&short_campaign(40), &base, 2);
    let b = base.to_str().unwrap();

    let o = flightbench(&["campaign", "compare", b, "--baseline", b]);
    let md = String::from_utf8_lossy(&o.stdout).into_owned();
    assert_eq!(o.status.code(), Some(0), "{md}");
    assert!(md.contains("no regression"), "{md}");
    let v = compare(&base, &base).unwrap();
    assert!(!v.regression && v.same_spec && v.reasons.is_empty() && v.notes.is_empty());
    for m in &v.metrics {
        assert_eq!(m.p50_shift, Some(0.0), "{}", m.metric);
        assert_eq!(m.mann_whitney.unwrap().p_value, 1.0, "{}", m.metric);
    }

    // The same campaign with the inner-loop gain a1 cut from 3 to 0.5 (MODEL.md §7).
    let text = short_spec_toml(40, "").replacen(
        "set = [\"duration_s=8.0\"]",
        "set = [\"duration_s=8.0\", \"controller.a1=[0.5, 0.5]\"]",
        1,
    );
    let degraded = Campaign::from_toml_str("degraded.toml", &text, None).unwrap();
    let cur = fresh_dir("verdict/degraded");
    run_into(&degraded, &cur, 2);
    // A user-named output lies outside the campaign directories (their files are protected).
    let json_out = cur.with_file_name("degraded-verdict.json");
    let _ = std::fs::remove_file(&json_out);
    let o = flightbench(&[
        "campaign",
        "compare",
        cur.to_str().unwrap(),
        "--baseline",
        b,
        "--json-out",
        json_out.to_str().unwrap(),
    ]);
    let md = String::from_utf8_lossy(&o.stdout).into_owned();
    assert_eq!(o.status.code(), Some(1), "{md}");
    assert!(md.contains("REGRESSION"), "{md}");
    assert!(md.contains("rmse_deg: median worse by"), "{md}");
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json_out).unwrap()).unwrap();
    assert_eq!(v["regression"], true);
    assert_eq!(v["same_spec"], false);
    let rmse = v["metrics"]
        .as_array()
        .unwrap()
        .iter()
        .find(|m| m["metric"] == "rmse_deg")
        .unwrap();
    assert_eq!(rmse["regressed"], true);
    assert!(rmse["mann_whitney"]["p_value"].as_f64().unwrap() < 0.01);
    assert!(rmse["p50_shift"].as_f64().unwrap() > 0.10);

    // Bad directories are usage errors.
    let o = flightbench(&["campaign", "compare", "/nonexistent", "--baseline", b]);
    assert_eq!(o.status.code(), Some(2));
    // An output that cannot be written is an I/O failure: exit 1 under the one exit-code
    // contract (README, Exit codes), with the file named. Its parent is a regular file, so no
    // directory can be made for it (whoever runs this).
    let not_a_dir = cur.with_file_name("not-a-directory");
    std::fs::write(&not_a_dir, "a file").unwrap();
    let unwritable = not_a_dir.join("verdict.md");
    let o = flightbench(&[
        "campaign",
        "compare",
        b,
        "--baseline",
        b,
        "--markdown-out",
        unwritable.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains(&format!("{}: cannot write", not_a_dir.display())),
        "{err}"
    );
}

#[test]
fn compare_refuses_a_single_shard_or_an_unfinished_campaign() {
    let campaign = short_campaign(12);
    let whole = fresh_dir("verdict/whole");
    run_into(&campaign, &whole, 2);
    let shard = fresh_dir("verdict/shard");
    let opts = RunOptions::default()
        .threads(2)
        .shard(Shard { index: 1, count: 3 });
    run_campaign(&campaign, &shard, &opts, &mut NoProgress, &JsonRetainer).unwrap();
    let unfinished = fresh_dir("verdict/unfinished");
    let opts = RunOptions::default().threads(1).stop_after(5);
    let o = run_campaign(
        &campaign,
        &unfinished,
        &opts,
        &mut NoProgress,
        &JsonRetainer,
    )
    .unwrap();
    assert!(!o.complete);
    // Another seed draws other cases: the verdict says its tail checks include sampling noise.
    let text = short_spec_toml(12, "").replacen("seed = 20210601", "seed = 7", 1);
    let reseeded = fresh_dir("verdict/reseeded");
    run_into(
        &Campaign::from_toml_str("reseeded.toml", &text, None).unwrap(),
        &reseeded,
        2,
    );
    let v = compare(&reseeded, &whole).unwrap();
    assert!(!v.same_spec);
    assert_eq!(v.notes.len(), 1, "{:?}", v.notes);
    assert!(v.notes[0].contains("seed 7 vs 20210601"), "{:?}", v.notes);
    assert!(v
        .to_markdown()
        .contains("> Note: the campaigns drew different cases"));
    let w = whole.to_str().unwrap();
    for (dir, needle) in [
        (&shard, "holds shard 1/3 only; merge the shards"),
        (&unfinished, "the campaign is not complete"),
    ] {
        let d = dir.to_str().unwrap();
        for args in [[d, "--baseline", w], [w, "--baseline", d]] {
            let o = flightbench(&[&["campaign", "compare"][..], &args[..]].concat());
            let err = String::from_utf8_lossy(&o.stderr).into_owned();
            assert_eq!(o.status.code(), Some(2), "{err}");
            assert!(err.contains(&format!("{d}: {needle}")), "{err}");
        }
    }
}

/// `P(X >= k)` for `X ~ Binomial(n, p)`, term by term (independent of the library's code).
fn binomial_upper_tail(k: u64, n: u64, p: f64) -> f64 {
    let mut total = 0.0;
    for i in k..=n {
        let mut ln_c = 0.0;
        for j in 0..i {
            ln_c += ((n - j) as f64).ln() - ((j + 1) as f64).ln();
        }
        total += (ln_c + i as f64 * p.ln() + (n - i) as f64 * (1.0 - p).ln()).exp();
    }
    total
}

#[test]
fn demonstrated_pass_rate_is_the_binomial_bound() {
    // >= 99 % at 90 % confidence with no failure: 0.99^n <= 0.10 first at n = 230.
    assert_eq!(runs_needed(0.99, 0.90, 0), 230);
    assert!(0.99f64.powi(230) <= 0.10 && 0.99f64.powi(229) > 0.10);
    assert!(demonstrated_pass_rate(230, 230, 0.90) >= 0.99);
    assert!(demonstrated_pass_rate(229, 229, 0.90) < 0.99);
    // With failures: the bound p solves P(X >= passed | n, p) = 1 - confidence.
    for (passed, n, conf) in [(95u64, 100u64, 0.90), (480, 500, 0.95), (7, 10, 0.5)] {
        let p = demonstrated_pass_rate(passed, n, conf);
        let tail = binomial_upper_tail(passed, n, p);
        assert!(
            (tail - (1.0 - conf)).abs() < 1e-9,
            "{passed}/{n}: p {p}, tail {tail}"
        );
    }
    // One failure allowed: the least n with P(F <= 1 | n, 0.01) <= 0.10.
    let n = runs_needed(0.99, 0.90, 1);
    assert!(1.0 - binomial_upper_tail(2, n, 0.01) <= 0.10);
    assert!(1.0 - binomial_upper_tail(2, n - 1, 0.01) > 0.10);
    assert_eq!(n, 388);
}
