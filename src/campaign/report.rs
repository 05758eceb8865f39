//! `report.html`: one self-contained page (inline SVG and CSS, a few lines of inline script, no
//! network access) with the campaign's counts and pass-rate statement, statistics per key
//! metric, histograms and empirical CDFs of the key metrics, scatter plots of each key metric
//! against each dispersed parameter (failed runs in red), the worst-run table and saturation
//! statistics per actuator.
//!
//! Every plot is an `<svg class="plot">` whose data marks carry `class="mark"`; the inline
//! script counts the plots whose marks have a non-empty bounding box and writes the count to
//! `body[data-plots-rendered]` (and `data-plots-total`), which a headless-browser test reads.

use super::metric::Metric;
use super::record::{RunRecord, RunStatus};
use super::spec::CampaignSpec;
use super::stats::Describe;
use super::summary::Summary;
use std::fmt::Write;

/// Most passing and most failed runs drawn per scatter plot (each thinned evenly by index beyond
/// this).
pub const MAX_SCATTER_POINTS: usize = 1500;

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

fn fmt_num(v: Option<f64>) -> String {
    match v {
        None => "–".into(),
        Some(0.0) => "0".into(),
        Some(x) if x.abs() >= 1e5 || x.abs() < 1e-3 => format!("{x:.3e}"),
        Some(x) => format!("{x:.4}"),
    }
}

/// A linear axis mapping `[lo, hi]` onto `[a, b]` pixels.
#[derive(Clone, Copy)]
struct Axis {
    lo: f64,
    hi: f64,
    a: f64,
    b: f64,
}

impl Axis {
    fn new(lo: f64, hi: f64, a: f64, b: f64) -> Self {
        let (lo, hi) = if hi > lo {
            (lo, hi)
        } else {
            let pad = if lo == 0.0 { 1.0 } else { lo.abs() * 0.05 };
            (lo - pad, hi + pad)
        };
        Self { lo, hi, a, b }
    }
    fn px(&self, v: f64) -> f64 {
        self.a + (v - self.lo) / (self.hi - self.lo) * (self.b - self.a)
    }
}

const W: f64 = 340.0;
const H: f64 = 210.0;
const ML: f64 = 52.0;
const MR: f64 = 10.0;
const MT: f64 = 24.0;
const MB: f64 = 36.0;

fn frame(out: &mut String, title: &str, xlabel: &str, x: Axis, y: Axis, ylabel: &str) {
    let _ = write!(
        out,
        r#"<text x="{:.1}" y="15" class="t">{}</text><line x1="{ML}" y1="{:.1}" x2="{:.1}" y2="{:.1}" class="ax"/><line x1="{ML}" y1="{MT}" x2="{ML}" y2="{:.1}" class="ax"/>"#,
        W / 2.0,
        esc(title),
        H - MB,
        W - MR,
        H - MB,
        H - MB
    );
    for (v, anchor) in [(x.lo, "start"), (x.hi, "end")] {
        let _ = write!(
            out,
            r#"<text x="{:.1}" y="{:.1}" class="l" text-anchor="{anchor}">{}</text>"#,
            x.px(v),
            H - MB + 13.0,
            fmt_num(Some(v))
        );
    }
    for v in [y.lo, y.hi] {
        let _ = write!(
            out,
            r#"<text x="{:.1}" y="{:.1}" class="l" text-anchor="end">{}</text>"#,
            ML - 3.0,
            y.px(v) + 4.0,
            fmt_num(Some(v))
        );
    }
    let _ = write!(
        out,
        r#"<text x="{:.1}" y="{:.1}" class="l">{}</text><text x="12" y="{:.1}" class="l" transform="rotate(-90 12 {:.1})">{}</text>"#,
        (ML + W - MR) / 2.0,
        H - 6.0,
        esc(xlabel),
        (MT + H - MB) / 2.0,
        (MT + H - MB) / 2.0,
        esc(ylabel)
    );
}

fn open_svg(kind: &str, name: &str) -> String {
    format!(
        r#"<svg class="plot" data-kind="{kind}" data-name="{}" viewBox="0 0 {W} {H}" width="{W}" height="{H}" role="img">"#,
        esc(name)
    )
}

fn empty_plot(out: &mut String, kind: &str, name: &str, title: &str) {
    out.push_str(&open_svg(kind, name));
    let _ = write!(
        out,
        r#"<text x="{:.1}" y="15" class="t">{}</text><text x="{:.1}" y="{:.1}" class="l mark" text-anchor="middle">no finite values</text></svg>"#,
        W / 2.0,
        esc(title),
        W / 2.0,
        H / 2.0
    );
}

/// Histogram (30 equal bins between the minimum and maximum).
fn histogram(out: &mut String, name: &str, values: &[f64], never: usize) {
    let title = if never > 0 {
        format!("{name} ({never} never)")
    } else {
        name.to_string()
    };
    if values.is_empty() {
        return empty_plot(out, "hist", name, &title);
    }
    let lo = values.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let nb = 30usize;
    let x = Axis::new(lo, hi, ML, W - MR);
    let width = (x.hi - x.lo) / nb as f64;
    let mut counts = vec![0usize; nb];
    for v in values {
        let k = (((v - x.lo) / width) as usize).min(nb - 1);
        counts[k] += 1;
    }
    let cmax = counts.iter().copied().max().unwrap_or(1).max(1);
    let y = Axis::new(0.0, cmax as f64, H - MB, MT);
    out.push_str(&open_svg("hist", name));
    frame(out, &title, name, x, y, "runs");
    for (k, c) in counts.iter().enumerate() {
        if *c == 0 {
            continue;
        }
        let x0 = x.px(x.lo + k as f64 * width);
        let x1 = x.px(x.lo + (k + 1) as f64 * width);
        let y0 = y.px(*c as f64);
        let _ = write!(
            out,
            r#"<rect class="mark bar" x="{x0:.2}" y="{y0:.2}" width="{:.2}" height="{:.2}"><title>{}–{}: {c}</title></rect>"#,
            (x1 - x0 - 0.5).max(0.5),
            (H - MB - y0).max(0.5),
            fmt_num(Some(x.lo + k as f64 * width)),
            fmt_num(Some(x.lo + (k + 1) as f64 * width)),
        );
    }
    out.push_str("</svg>");
}

/// Empirical CDF as a step line.
fn cdf(out: &mut String, name: &str, values: &[f64]) {
    let title = format!("CDF of {name}");
    if values.is_empty() {
        return empty_plot(out, "cdf", name, &title);
    }
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let n = v.len() as f64;
    let x = Axis::new(v[0], v[v.len() - 1], ML, W - MR);
    let y = Axis::new(0.0, 1.0, H - MB, MT);
    out.push_str(&open_svg("cdf", name));
    frame(out, &title, name, x, y, "fraction of runs");
    let mut d = format!("M{:.2},{:.2}", x.px(v[0]), y.px(0.0));
    // Thin very long CDFs to ~2000 vertices without changing their shape visibly.
    let step = (v.len() / 2000).max(1);
    for (i, val) in v.iter().enumerate() {
        if i % step != 0 && i + 1 != v.len() {
            continue;
        }
        let _ = write!(
            d,
            " L{:.2},{:.2} L{:.2},{:.2}",
            x.px(*val),
            y.px(i as f64 / n),
            x.px(*val),
            y.px((i + 1) as f64 / n)
        );
    }
    let _ = write!(
        out,
        r#"<path class="mark line" d="{d}"/><line class="ref" x1="{ML}" x2="{:.1}" y1="{:.2}" y2="{:.2}"/></svg>"#,
        W - MR,
        y.px(0.95),
        y.px(0.95)
    );
}

/// Scatter of a metric against a dispersed value; failed runs drawn in red.
fn scatter(out: &mut String, xname: &str, yname: &str, pts: &[(f64, f64, bool)]) {
    let title = format!("{yname} vs {xname}");
    let name = format!("{yname}|{xname}");
    let finite: Vec<&(f64, f64, bool)> = pts
        .iter()
        .filter(|p| p.0.is_finite() && p.1.is_finite())
        .collect();
    if finite.is_empty() {
        return empty_plot(out, "scatter", &name, &title);
    }
    let (mut xl, mut xh, mut yl, mut yh) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for p in &finite {
        xl = xl.min(p.0);
        xh = xh.max(p.0);
        yl = yl.min(p.1);
        yh = yh.max(p.1);
    }
    let x = Axis::new(xl, xh, ML + 3.0, W - MR - 3.0);
    let y = Axis::new(yl, yh, H - MB - 3.0, MT + 3.0);
    out.push_str(&open_svg("scatter", &name));
    frame(out, &title, xname, x, y, yname);
    // One path of dots per class (a few bytes per run, so large campaigns stay light):
    // passing runs in blue, failed runs in red on top (runs.csv and the worst-run table name
    // them).
    for (passed, class) in [(true, "pt"), (false, "bad")] {
        let mut dots = String::new();
        for p in finite.iter().filter(|p| p.2 == passed) {
            let _ = write!(dots, "M{:.1} {:.1}h.01", x.px(p.0), y.px(p.1));
        }
        if !dots.is_empty() {
            let _ = write!(out, r#"<path class="mark {class}" d="{dots}"/>"#);
        }
    }
    out.push_str("</svg>");
}

/// At most `cap` of `items`, evenly thinned by position (first kept).
fn thin<T: Copy>(items: &[T], cap: usize) -> Vec<T> {
    let step = items.len().div_ceil(cap.max(1)).max(1);
    items.iter().step_by(step).copied().collect()
}

const STYLE: &str = r#"
body{font:14px/1.4 system-ui,sans-serif;margin:1.5em;color:#222;background:#fff}
h1{font-size:1.5em}h2{font-size:1.2em;margin-top:1.6em;border-bottom:1px solid #ccc}
table{border-collapse:collapse;font-size:12px}td,th{border:1px solid #ddd;padding:2px 6px;text-align:right}
th{background:#f3f3f3}td.s{text-align:left}
.grid{display:flex;flex-wrap:wrap;gap:8px}
svg.plot{border:1px solid #e4e4e4;background:#fcfcfc}
.t{font-size:12px;text-anchor:middle;font-weight:600}.l{font-size:10px;fill:#444}
.ax{stroke:#888;stroke-width:1}.bar{fill:#4a78c2}.line{fill:none;stroke:#4a78c2;stroke-width:1.5}
.ref{stroke:#c77;stroke-dasharray:3 3}.pt{fill:none;stroke:#4a78c2;stroke-opacity:.6;stroke-width:4.5;stroke-linecap:round}.bad{fill:none;stroke:#d62728;stroke-width:5;stroke-linecap:round}
.ok{color:#1a7f37}.fail{color:#c62828}code{font-size:12px}
"#;

const SCRIPT: &str = r#"
(function(){
  var plots = document.querySelectorAll('svg.plot');
  var ok = 0;
  plots.forEach(function(svg){
    var marks = svg.querySelectorAll('.mark');
    var drawn = false;
    marks.forEach(function(m){ var b = m.getBBox(); if (b.width > 0 || b.height > 0) { drawn = true; } });
    if (drawn) { ok++; } else { svg.setAttribute('data-empty', 'true'); }
  });
  document.body.setAttribute('data-plots-total', String(plots.length));
  document.body.setAttribute('data-plots-rendered', String(ok));
  var s = document.getElementById('render-status');
  if (s) { s.textContent = ok + ' of ' + plots.length + ' plots rendered'; }
})();
"#;

fn stats_row(out: &mut String, name: &str, d: &Describe) {
    let _ = write!(
        out,
        "<tr><td class=s>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
        esc(name),
        d.count,
        d.never,
        fmt_num(d.mean),
        fmt_num(d.std),
        fmt_num(d.min),
        fmt_num(d.p5),
        fmt_num(d.p50),
        fmt_num(d.p95),
        fmt_num(d.p99),
        fmt_num(d.max),
    );
}

/// Render the report.
pub fn render(spec: &CampaignSpec, summary: &Summary, records: &[RunRecord]) -> String {
    let mut h = String::with_capacity(1 << 20);
    let _ = write!(
        h,
        "<!DOCTYPE html><html lang=en><head><meta charset=utf-8><title>Campaign {}</title><style>{STYLE}</style></head><body>",
        esc(&spec.name)
    );
    let _ = write!(
        h,
        "<h1>Campaign {}</h1><p>{}</p><p>Base scenario <code>{}</code>, seed {}, spec hash <code>{}</code>.</p>",
        esc(&spec.name),
        esc(&spec.description),
        esc(&spec.scenario),
        spec.seed,
        esc(&summary.spec_hash)
    );
    let cls = if summary.failed == 0 { "ok" } else { "fail" };
    let _ = write!(
        h,
        "<p class={cls}><b>{} of {} runs passed</b> ({:.2} %); completed {}, diverged {}, budget {}, invalid {}; {} of {} runs recorded.</p><p>{}</p><p id=render-status>plots not checked (script disabled)</p>",
        summary.passed,
        summary.runs,
        summary.pass_rate * 100.0,
        summary.completed,
        summary.diverged,
        summary.budget,
        summary.invalid,
        summary.runs,
        summary.runs_total,
        esc(&summary.demonstrated.statement)
    );
    if !summary.criteria.is_empty() {
        h.push_str("<h2>Pass criteria</h2><table><tr><th>criterion</th><th>failed runs</th></tr>");
        for c in &summary.criteria {
            let _ = write!(
                h,
                "<tr><td class=s>{}</td><td>{}</td></tr>",
                esc(&c.criterion),
                c.failed_runs
            );
        }
        h.push_str("</table>");
    }

    h.push_str("<h2>Key metrics (completed runs)</h2><table><tr><th>metric</th><th>n</th><th>never</th><th>mean</th><th>std</th><th>min</th><th>p5</th><th>p50</th><th>p95</th><th>p99</th><th>max</th></tr>");
    for m in &spec.report.metrics {
        if let Some(d) = summary.metrics.get(&m.name()) {
            stats_row(&mut h, &m.name(), d);
        }
    }
    h.push_str("</table>");

    let completed: Vec<&RunRecord> = records
        .iter()
        .filter(|r| r.status == RunStatus::Completed)
        .collect();
    let values = |m: &Metric| -> (Vec<f64>, usize) {
        let mut v = Vec::new();
        let mut never = 0;
        for r in &completed {
            match r.metric(m) {
                Some(x) if x.is_finite() => v.push(x),
                _ => never += 1,
            }
        }
        (v, never)
    };
    h.push_str("<h2>Distributions</h2><div class=grid>");
    for m in &spec.report.metrics {
        let (v, never) = values(m);
        histogram(&mut h, &m.name(), &v, never);
        cdf(&mut h, &m.name(), &v);
    }
    h.push_str("</div>");

    if !spec.dispersions.is_empty() {
        let passing: Vec<&RunRecord> = records.iter().filter(|r| r.passed).collect();
        let failing: Vec<&RunRecord> = records.iter().filter(|r| !r.passed).collect();
        let mut shown = thin(&passing, MAX_SCATTER_POINTS);
        let shown_failing = thin(&failing, MAX_SCATTER_POINTS);
        let _ = write!(
            h,
            "<h2>Metrics against dispersions</h2><p>{} of {} passing runs and {} of {} failed runs \
             shown (evenly thinned by index beyond {MAX_SCATTER_POINTS} each); failed runs in red.</p>",
            shown.len(),
            passing.len(),
            shown_failing.len(),
            failing.len()
        );
        shown.extend(shown_failing);
        for m in &spec.report.metrics {
            let _ = write!(h, "<h3>{}</h3><div class=grid>", esc(&m.name()));
            for (k, d) in spec.dispersions.iter().enumerate() {
                let pts: Vec<(f64, f64, bool)> = shown
                    .iter()
                    .filter_map(|r| {
                        let x = r.values.get(k).map(|(_, v)| *v)?;
                        let y = r.metric(m)?;
                        Some((x, y, r.passed))
                    })
                    .collect();
                scatter(&mut h, &d.target.path(), &m.name(), &pts);
            }
            h.push_str("</div>");
        }
    }

    let _ = write!(
        h,
        "<h2>Worst runs by {}</h2><table><tr><th>index</th><th>value</th><th>status</th><th>passed</th><th>reason / failed criteria</th><th>rerun</th></tr>",
        esc(&summary.worst_metric)
    );
    for w in &summary.worst {
        let why = if w.reason.is_empty() {
            w.failed_criteria.join("; ")
        } else {
            w.reason.clone()
        };
        let _ = write!(
            h,
            "<tr><td>{}</td><td>{}</td><td class=s>{}</td><td>{}</td><td class=s>{}</td><td class=s><code>{}</code></td></tr>",
            w.index,
            fmt_num(w.value),
            esc(&w.status),
            w.passed,
            esc(&why),
            esc(&w.rerun)
        );
    }
    h.push_str("</table>");

    h.push_str("<h2>Actuator saturation (completed runs)</h2><table><tr><th>actuator</th><th>runs at magnitude limit</th><th>runs at rate limit</th><th>mean magnitude fraction</th><th>mean rate fraction</th><th>p95 longest episode [s]</th><th>max longest episode [s]</th><th>max episodes</th></tr>");
    for (name, s) in &summary.saturation {
        let _ = write!(
            h,
            "<tr><td class=s>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
            esc(name),
            s.runs_at_magnitude_limit,
            s.runs_at_rate_limit,
            fmt_num(Some(s.mean_mag_sat_fraction)),
            fmt_num(Some(s.mean_rate_sat_fraction)),
            fmt_num(s.p95_longest_sat_s),
            fmt_num(s.max_longest_sat_s),
            s.max_sat_episodes
        );
    }
    h.push_str("</table>");
    h.push_str("<h2>All metrics (completed runs)</h2><table><tr><th>metric</th><th>n</th><th>never</th><th>mean</th><th>std</th><th>min</th><th>p5</th><th>p50</th><th>p95</th><th>p99</th><th>max</th></tr>");
    for m in Metric::all() {
        if let Some(d) = summary.metrics.get(&m.name()) {
            stats_row(&mut h, &m.name(), d);
        }
    }
    h.push_str("</table>");
    let _ = writeln!(h, "<script>{SCRIPT}</script></body></html>");
    h
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dots(svg: &str, class: &str) -> usize {
        let open = format!(r#"<path class="mark {class}" d=""#);
        svg.split(&open).nth(1).map_or(0, |rest| {
            rest.split('"').next().unwrap_or("").matches("h.01").count()
        })
    }

    #[test]
    fn thinning_keeps_the_first_item_and_respects_the_cap() {
        let items: Vec<usize> = (0..10_001).collect();
        for cap in [1, 7, 1500, 10_001, 20_000] {
            let t = thin(&items, cap);
            assert!(t.len() <= cap, "cap {cap}: {} kept", t.len());
            assert_eq!(t[0], 0);
            assert!(t.windows(2).all(|w| w[0] < w[1]));
            if cap >= items.len() {
                assert_eq!(t.len(), items.len());
            } else {
                assert!(t.len() * 2 > cap, "cap {cap}: only {} kept", t.len());
            }
        }
        assert!(thin::<u8>(&[], 5).is_empty());
    }

    #[test]
    fn scatter_draws_one_dot_per_finite_run_in_its_class() {
        let mut pts: Vec<(f64, f64, bool)> = (0..50)
            .map(|i| (i as f64, (i * i) as f64, i % 5 != 0))
            .collect();
        pts.push((f64::NAN, 1.0, true));
        pts.push((1.0, f64::INFINITY, false));
        let mut svg = String::new();
        scatter(&mut svg, "x", "y", &pts);
        assert_eq!(dots(&svg, "pt"), 40);
        assert_eq!(dots(&svg, "bad"), 10);
        assert!(svg.starts_with("<svg") && svg.ends_with("</svg>"));
        // Every dot lies inside the plot area.
        let d = svg
            .split(r#" d=""#)
            .nth(1)
            .unwrap()
            .split('"')
            .next()
            .unwrap();
        for seg in d.split('M').filter(|s| !s.is_empty()) {
            let xy: Vec<f64> = seg
                .trim_end_matches("h.01")
                .split(' ')
                .map(|v| v.parse().unwrap())
                .collect();
            assert!(
                (ML..=W - MR).contains(&xy[0]) && (MT..=H - MB).contains(&xy[1]),
                "{seg}"
            );
        }
        let mut none = String::new();
        scatter(&mut none, "x", "y", &[(f64::NAN, 0.0, true)]);
        assert!(none.contains("no finite values"));
    }
}
