//! `report.html` in a real browser: headless Chromium loads the page from disk with the
//! network disabled, the page's own script reports how many plots rendered, the page logs no
//! console error or warning and throws nothing, and a screenshot is saved under `target/`.
//!
//! Chromium logs every console message as `INFO:CONSOLE` whatever its level, so its stderr
//! cannot tell `console.error` from `console.log`. Instead the page is loaded through a probe:
//! a copy of the HTML with a script at the start of `<head>`, before any of the page's own,
//! that records `console.error` / `console.warn` calls, uncaught errors (script, syntax and
//! resource errors) and unhandled promise rejections on the `<html>` element, where the dumped
//! DOM carries them back. A self-test feeds pages with each kind of problem through the probe.
//!
//! Needs Debian's `chromium` (installed by `.ci/run`); `FLIGHTBENCH_CHROMIUM` names another
//! binary. Without a browser the test fails with the command that installs one.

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

/// The browser. A machine without one fails the test with the command that installs it: a
/// test that passes without having looked at the page would be a lie.
fn chromium() -> PathBuf {
    match find_chromium() {
        Some(p) => p,
        None => panic!(
            "no chromium found (PATH or FLIGHTBENCH_CHROMIUM): install what the tests need with \
             `bash scripts/install-test-deps.sh` (Debian's `chromium`), then run the tests again"
        ),
    }
}

/// `name="value"` of the first `<tag …>` in the dumped DOM.
fn tag_attr(dom: &str, tag: &str, name: &str) -> Option<String> {
    let start = dom.find(&format!("<{tag}"))?;
    let tag = &dom[start..start + dom[start..].find('>')?];
    let key = format!(" {name}=\"");
    let i = tag.find(&key)? + key.len();
    Some(tag[i..i + tag[i..].find('"')?].to_string())
}

/// `name="value"` of the `<body>` tag in the dumped DOM.
fn body_attr(dom: &str, name: &str) -> Option<String> {
    tag_attr(dom, "body", name)
}

/// The console probe. It runs before any script of the page, wraps `console.error` and
/// `console.warn`, and listens (capturing, so failed resource loads count too) for uncaught
/// errors and unhandled rejections. Every problem is appended to a list kept on `<html>` as
/// `data-console-problems` = URI-encoded JSON array of strings; `data-console-probe="on"` shows
/// the probe ran at all.
const CONSOLE_PROBE: &str = r#"<script>
(function () {
  var root = document.documentElement;
  var problems = [];
  function text(x) {
    if (x instanceof Error) return x.name + ': ' + x.message;
    if (typeof x === 'string') return x;
    try { return JSON.stringify(x); } catch (e) { return String(x); }
  }
  function save() {
    root.setAttribute('data-console-problems', encodeURIComponent(JSON.stringify(problems)));
  }
  function record(kind, parts) {
    problems.push(kind + ': ' + Array.prototype.map.call(parts, text).join(' '));
    save();
  }
  ['error', 'warn'].forEach(function (level) {
    var original = console[level];
    console[level] = function () {
      record('console.' + level, arguments);
      return original.apply(console, arguments);
    };
  });
  window.addEventListener('error', function (e) {
    if (e.error !== undefined && e.error !== null) {
      record('uncaught', [e.error]);
    } else if (e.message) {
      record('uncaught', [e.message]);
    } else {
      var t = e.target || {};
      record('resource error', [t.src || t.href || String(t.tagName || 'unknown')]);
    }
  }, true);
  window.addEventListener('unhandledrejection', function (e) {
    record('unhandled rejection', [e.reason]);
  });
  save();
  root.setAttribute('data-console-probe', 'on');
})();
</script>"#;

/// The page with [`CONSOLE_PROBE`] inserted at the start of `<head>` (after a leading
/// `<meta charset>`, which must stay in the first bytes of the document).
fn with_console_probe(html: &str) -> String {
    let lower = html.to_ascii_lowercase();
    let mut at = match lower.find("<head") {
        Some(i) => i + lower[i..].find('>').map_or(0, |j| j + 1),
        // No <head>: before anything but a doctype; the parser opens the head for the script.
        None => lower
            .strip_prefix("<!doctype html>")
            .map_or(0, |_| "<!doctype html>".len()),
    };
    if lower[at..].starts_with("<meta charset") {
        at += lower[at..].find('>').map_or(0, |j| j + 1);
    }
    format!("{}{CONSOLE_PROBE}{}", &html[..at], &html[at..])
}

/// Undo `encodeURIComponent`.
fn percent_decode(s: &str) -> Result<String, String> {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%' {
            let hex = s
                .get(i + 1..i + 3)
                .ok_or(format!("truncated escape in `{s}`"))?;
            out.push(u8::from_str_radix(hex, 16).map_err(|e| format!("`%{hex}`: {e}"))?);
            i += 3;
        } else {
            out.push(b[i]);
            i += 1;
        }
    }
    String::from_utf8(out).map_err(|e| e.to_string())
}

/// A page loaded through the console probe.
struct Probed {
    /// The DOM after load (and the virtual time budget).
    dom: String,
    /// Chromium's stderr, for diagnostics.
    log: String,
    /// Console errors and warnings, uncaught errors and unhandled rejections, in order.
    problems: Vec<String>,
}

/// Write `html` with the console probe to `dir/name`, load it with the network disabled and
/// read back the DOM and the problems the probe recorded. Panics when the browser fails or the
/// probe did not run (the check would be vacuous).
fn load_probed(chromium: &Path, dir: &Path, name: &str, html: &str) -> Probed {
    std::fs::create_dir_all(dir).unwrap();
    let page = dir.join(name);
    std::fs::write(&page, with_console_probe(html)).unwrap();
    let url = format!("file://{}", page.canonicalize().unwrap().display());
    let profile = dir.join(format!("{name}.profile"));
    let _ = std::fs::remove_dir_all(&profile);
    let out = browser(chromium, &profile)
        .arg("--dump-dom")
        .arg(&url)
        .output()
        .expect("chromium starts");
    let dom = String::from_utf8_lossy(&out.stdout).into_owned();
    let log = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(out.status.success(), "chromium failed on {name}: {log}");
    assert_eq!(
        tag_attr(&dom, "html", "data-console-probe").as_deref(),
        Some("on"),
        "the console probe did not run in {name}: {log}"
    );
    let encoded = tag_attr(&dom, "html", "data-console-problems")
        .unwrap_or_else(|| panic!("{name}: no data-console-problems on <html>"));
    let json = percent_decode(&encoded).unwrap_or_else(|e| panic!("{name}: {e}"));
    let problems: Vec<String> =
        serde_json::from_str(&json).unwrap_or_else(|e| panic!("{name}: `{json}`: {e}"));
    Probed { dom, log, problems }
}

#[test]
fn console_probe_reports_errors_warnings_and_exceptions() {
    let chromium = chromium();
    let dir = fresh_dir("report/probe-self-test");
    let page = |body: &str| {
        format!(
            "<!DOCTYPE html><html lang=en><head><meta charset=utf-8><title>probe</title>\
             </head><body>{body}</body></html>"
        )
    };
    // A clean page (console.log is not a problem) reports nothing.
    let clean = load_probed(
        &chromium,
        &dir,
        "clean.html",
        &page("<script>console.log('all fine'); document.body.setAttribute('data-ran', 'yes');</script>"),
    );
    assert_eq!(clean.problems, Vec::<String>::new(), "{}", clean.log);
    assert_eq!(body_attr(&clean.dom, "data-ran").as_deref(), Some("yes"));
    // Each kind of problem, in its own script so that one throwing does not stop the next.
    let bad = load_probed(
        &chromium,
        &dir,
        "bad.html",
        &page(concat!(
            "<script>console.error('first-error', 42);</script>",
            "<script>console.warn('second-warning');</script>",
            "<script>throw new Error('thrown-in-page');</script>",
            "<script>function (</script>",
            "<script>Promise.reject(new Error('rejected-in-page'));</script>",
            "<script>setTimeout(function () { null.late; }, 50);</script>",
        )),
    );
    let expected: [&[&str]; 6] = [
        &["console.error", "first-error 42"],
        &["console.warn", "second-warning"],
        &["uncaught", "thrown-in-page"],
        &["uncaught", "SyntaxError"],
        &["unhandled rejection", "rejected-in-page"],
        &["uncaught", "TypeError"],
    ];
    assert_eq!(
        bad.problems.len(),
        expected.len(),
        "{:?}\n{}",
        bad.problems,
        bad.log
    );
    for parts in expected {
        assert!(
            bad.problems
                .iter()
                .any(|p| parts.iter().all(|part| p.contains(part))),
            "no problem with {parts:?} in {:?}",
            bad.problems
        );
    }
    // The probe also goes in ahead of a page's own head script, and without a <head> at all.
    let early = "<!DOCTYPE html><html><head><script>console.error('in-head');</script></head>\
                 <body></body></html>";
    let p = load_probed(&chromium, &dir, "early.html", early);
    assert_eq!(p.problems, vec!["console.error: in-head".to_string()]);
    let headless = "<!DOCTYPE html><script>console.warn('no-head');</script><p>text</p>";
    let p = load_probed(&chromium, &dir, "headless.html", headless);
    assert_eq!(p.problems, vec!["console.warn: no-head".to_string()]);
}

#[test]
fn report_renders_every_plot_without_console_errors() {
    let chromium = chromium();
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

    // The probed copy sits next to the report, so anything relative would resolve the same.
    let Probed { dom, log, problems } = load_probed(&chromium, &dir, "report.probed.html", &html);
    let total = body_attr(&dom, "data-plots-total");
    let rendered = body_attr(&dom, "data-plots-rendered");
    assert_eq!(
        total.as_deref(),
        Some(expected_plots.to_string().as_str()),
        "the report's script did not run: {log}"
    );
    assert_eq!(rendered, total, "plots with nothing drawn");
    assert!(!dom.contains("data-empty=\"true\""));
    assert!(
        problems.is_empty(),
        "the report logged console errors/warnings or threw: {problems:?}"
    );

    let profile = fresh_dir("report/profile");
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
