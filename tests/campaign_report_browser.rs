//! `report.html` in a real browser: headless Chromium loads the page from disk with the
//! network disabled, the page's own script reports how many plots rendered, the console shows
//! no error, and a screenshot is saved under `target/`.
//!
//! Needs Debian's `chromium` (installed by `.ci/run`); `FLIGHTBENCH_CHROMIUM` names another
//! binary. Without a browser the test is skipped locally, but fails when `CI` is set.

#[path = "common/campaign.rs"]
mod common;

use common::*;
use std::path::{Path, PathBuf};
use std::process::Command;

fn find_chromium() -> Option<PathBuf> {
    if let Ok(p) = std::env::var("FLIGHTBENCH_CHROMIUM") {
        return Some(PathBuf::from(p));
    }
    let path = std::env::var_os("PATH")?;
    for dir in std::env::split_paths(&path) {
        for name in [
            "chromium",
            "chromium-browser",
            "google-chrome",
            "google-chrome-stable",
        ] {
            let p = dir.join(name);
            if p.is_file() {
                return Some(p);
            }
        }
    }
    None
}

/// Common flags: headless, no network, no first-run noise, a throwaway profile.
fn browser(chromium: &Path, profile: &Path) -> Command {
    let mut c = Command::new(chromium);
    c.args([
        "--headless",
        "--disable-gpu",
        "--no-sandbox",
        "--no-first-run",
        "--no-default-browser-check",
        "--disable-extensions",
        "--disable-background-networking",
        "--proxy-server=127.0.0.1:9",
        "--proxy-bypass-list=<-loopback>",
        "--hide-scrollbars",
        "--enable-logging=stderr",
        "--v=0",
        "--virtual-time-budget=5000",
    ]);
    c.arg(format!("--user-data-dir={}", profile.display()));
    c
}

/// `name="value"` of the `<body>` tag in the dumped DOM.
fn body_attr(dom: &str, name: &str) -> Option<String> {
    let start = dom.find("<body")?;
    let tag = &dom[start..start + dom[start..].find('>')?];
    let key = format!("{name}=\"");
    let i = tag.find(&key)? + key.len();
    Some(tag[i..i + tag[i..].find('"')?].to_string())
}

#[test]
fn report_renders_every_plot_without_console_errors() {
    let Some(chromium) = find_chromium() else {
        if std::env::var_os("CI").is_some() {
            panic!("CI is set but no chromium was found: .ci/run installs Debian's `chromium`");
        }
        eprintln!("skipped: no chromium on PATH (set FLIGHTBENCH_CHROMIUM or install chromium)");
        return;
    };
    let dir = fresh_dir("report/campaign");
    // Some runs fail (an extreme unsteady gain) so failed points and worst runs are drawn.
    let text = short_spec_toml(16, "").replace(
        "target = \"unsteady.a_scale[3]\"\ndist = { kind = \"log_normal\", median = 1.0, sigma_ln = 0.10 }",
        "target = \"unsteady.a_scale[3]\"\ndist = { kind = \"choice\", values = [1.0, 5.0], weights = [3, 1] }",
    );
    let c = flightbench::campaign::Campaign::from_toml_str("report.toml", &text, None).unwrap();
    let o = run_into(&c, &dir, 2);
    assert!(
        o.summary.failed > 0 && o.summary.passed > 0,
        "want both outcomes"
    );
    let report = dir.join("report.html");
    let html = std::fs::read_to_string(&report).unwrap();
    for forbidden in ["http://", "https://", "<link", "src=\""] {
        assert!(!html.contains(forbidden), "report references `{forbidden}`");
    }
    let expected_plots = html.matches("<svg class=\"plot\"").count();
    assert!(expected_plots >= 10, "{expected_plots} plots");
    let url = format!("file://{}", report.canonicalize().unwrap().display());

    let profile = fresh_dir("report/profile");
    let out = browser(&chromium, &profile)
        .arg("--dump-dom")
        .arg(&url)
        .output()
        .expect("chromium starts");
    let dom = String::from_utf8_lossy(&out.stdout);
    let log = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "chromium failed: {log}");
    let total = body_attr(&dom, "data-plots-total");
    let rendered = body_attr(&dom, "data-plots-rendered");
    assert_eq!(
        total.as_deref(),
        Some(expected_plots.to_string().as_str()),
        "the report's script did not run: {log}"
    );
    assert_eq!(rendered, total, "plots with nothing drawn");
    assert!(!dom.contains("data-empty=\"true\""));
    let console_errors: Vec<&str> = log
        .lines()
        .filter(|l| l.contains("CONSOLE") || l.contains("Uncaught"))
        .filter(|l| l.contains("ERROR") || l.contains("Uncaught") || l.contains("error"))
        .collect();
    assert!(
        console_errors.is_empty(),
        "console errors: {console_errors:?}"
    );

    let shot = Path::new(env!("CARGO_TARGET_TMPDIR")).join("campaign-report.png");
    let _ = std::fs::remove_file(&shot);
    let out = browser(&chromium, &profile)
        .arg(format!("--screenshot={}", shot.display()))
        .arg("--window-size=1280,2400")
        .arg(&url)
        .output()
        .expect("chromium starts");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let png = std::fs::read(&shot).expect("screenshot written");
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    assert!(png.len() > 20_000, "screenshot of {} bytes", png.len());
    eprintln!("screenshot: {}", shot.display());
}
