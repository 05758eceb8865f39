//! Gridded aerodynamic tables and the TP-1538 F-16 build-up (MODEL.md §4.6): interpolation
//! against the CSV files themselves (read here with plain string splitting, independent of the
//! crate's parser), the build-up against a hand computation of the data README's formulas,
//! clamping and recording outside the grid, load errors that name file, row and column, and
//! allocation-free lookups.

use flightbench::model::aero::Trig;
use flightbench::model::table::{parse_table1, parse_table2, Exit};
use flightbench::model::tables::{
    GridExit, TableFile, TableInput, TableSet, TermAdjust, BUILTIN_TABLE_FILES,
};
use flightbench::model::Airframe;
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::hint::black_box;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

// ---------------------------------------------------------------------------------------------
// A counting allocator: counts allocations made by a thread while it is "armed" (other tests
// of this binary run on other threads at the same time and must not be counted).

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    static ARMED: Cell<bool> = const { Cell::new(false) };
}

fn note_allocation() {
    if ARMED.try_with(Cell::get).unwrap_or(false) {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
    }
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        note_allocation();
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        note_allocation();
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        note_allocation();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Allocations made by this thread while running `f`.
fn allocations_in<R>(f: impl FnOnce() -> R) -> (usize, R) {
    // Only this thread is armed, but the counter is shared: read it before and after, armed
    // in between, and make sure no other armed section runs concurrently (only one test arms).
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    ARMED.with(|a| a.set(true));
    let r = f();
    ARMED.with(|a| a.set(false));
    (ALLOCATIONS.load(Ordering::SeqCst) - before, r)
}

// ---------------------------------------------------------------------------------------------
// The CSV files, read and split by hand.

const DATA_DIR: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/crates/flightbench-core/src/model/data/f16-tp1538"
);

fn csv_text(name: &str) -> String {
    let p = Path::new(DATA_DIR).join(format!("{name}.csv"));
    std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// A 2-D table as written: column breakpoints, row breakpoints, values[row][column].
struct Csv2 {
    cols: Vec<f64>,
    rows: Vec<f64>,
    v: Vec<Vec<f64>>,
}

fn num(s: &str) -> f64 {
    s.trim()
        .parse()
        .unwrap_or_else(|_| panic!("not a number: {s:?}"))
}

fn csv2(name: &str) -> Csv2 {
    let text = csv_text(name);
    let mut lines = text.lines().filter(|l| !l.trim().is_empty());
    let header = lines.next().unwrap();
    let cols: Vec<f64> = header.split(',').skip(1).map(num).collect();
    let mut rows = Vec::new();
    let mut v = Vec::new();
    for l in lines {
        let cells: Vec<&str> = l.split(',').collect();
        assert_eq!(cells.len(), cols.len() + 1, "{name}: {l}");
        rows.push(num(cells[0]));
        v.push(cells[1..].iter().map(|c| num(c)).collect());
    }
    Csv2 { cols, rows, v }
}

/// A 1-D table as written: (breakpoints, values).
fn csv1(name: &str) -> (Vec<f64>, Vec<f64>) {
    let text = csv_text(name);
    let mut xs = Vec::new();
    let mut vs = Vec::new();
    for l in text.lines().skip(1).filter(|l| !l.trim().is_empty()) {
        let (x, v) = l.split_once(',').unwrap();
        xs.push(num(x));
        vs.push(num(v));
    }
    (xs, vs)
}

impl Csv2 {
    fn ri(&self, alpha: f64) -> usize {
        self.rows.iter().position(|&a| a == alpha).unwrap()
    }
    fn ci(&self, beta: f64) -> usize {
        self.cols.iter().position(|&b| b == beta).unwrap()
    }
    /// Value at grid node (alpha, beta), both breakpoints [deg].
    fn at(&self, alpha: f64, beta: f64) -> f64 {
        self.v[self.ri(alpha)][self.ci(beta)]
    }
}

fn csv1_at(t: &(Vec<f64>, Vec<f64>), x: f64) -> f64 {
    t.1[t.0.iter().position(|&a| a == x).unwrap()]
}

fn is_2d(name: &str) -> bool {
    csv_text(name).lines().next().unwrap().contains('\\')
}

#[track_caller]
fn close(what: &str, got: f64, want: f64, tol: f64) {
    assert!(
        (got - want).abs() <= tol,
        "{what}: got {got:.15e}, want {want:.15e} (off by {:.2e}, tolerance {tol:e})",
        (got - want).abs()
    );
}

// ---------------------------------------------------------------------------------------------
// Interpolation.

/// MODEL.md §4.6, [`flightbench::model::table`]: every 2-D table is exact at its nodes (bit for
/// bit the CSV value), bilinear inside a cell (the centre is the mean of the four corners) and
/// linear along a cell edge — for every 2-D table of the built-in set, against the CSV text.
#[test]
fn two_d_tables_are_exact_at_nodes_bilinear_in_cells_and_linear_on_edges() {
    let mut n2 = 0;
    for (name, text) in BUILTIN_TABLE_FILES {
        if !is_2d(name) {
            continue;
        }
        n2 += 1;
        let c = csv2(name);
        assert_eq!((c.rows.len(), c.cols.len()), (20, 19), "{name}");
        let t = parse_table2(name, text).unwrap();
        assert_eq!(t.rows.points(), &c.rows[..], "{name}");
        assert_eq!(t.cols.points(), &c.cols[..], "{name}");
        for (i, &a) in c.rows.iter().enumerate() {
            for (j, &b) in c.cols.iter().enumerate() {
                let (v, er, ec) = t.lookup(a, b);
                assert_eq!(
                    v.to_bits(),
                    c.v[i][j].to_bits(),
                    "{name} at alpha {a}, beta {b}: {v} vs CSV {}",
                    c.v[i][j]
                );
                assert_eq!((er, ec), (Exit::Inside, Exit::Inside), "{name}");
            }
        }
        for i in 0..c.rows.len() - 1 {
            for j in 0..c.cols.len() - 1 {
                let (a0, a1, b0, b1) = (c.rows[i], c.rows[i + 1], c.cols[j], c.cols[j + 1]);
                let (v00, v01, v10, v11) =
                    (c.v[i][j], c.v[i][j + 1], c.v[i + 1][j], c.v[i + 1][j + 1]);
                let mid = t.lookup(0.5 * (a0 + a1), 0.5 * (b0 + b1)).0;
                close(
                    &format!("{name} cell centre ({a0}..{a1}, {b0}..{b1})"),
                    mid,
                    0.25 * (v00 + v01 + v10 + v11),
                    1e-12,
                );
                for f in [0.25, 0.6] {
                    // Along the beta edge at alpha = a0, and along the alpha edge at beta = b0.
                    let e = t.lookup(a0, b0 + f * (b1 - b0)).0;
                    close(
                        &format!("{name} beta edge"),
                        e,
                        v00 + f * (v01 - v00),
                        1e-12,
                    );
                    let e = t.lookup(a0 + f * (a1 - a0), b0).0;
                    close(
                        &format!("{name} alpha edge"),
                        e,
                        v00 + f * (v10 - v00),
                        1e-12,
                    );
                }
                // An interior point that is not the centre: the bilinear formula.
                let (fa, fb) = (0.3, 0.7);
                let want =
                    (1.0 - fa) * ((1.0 - fb) * v00 + fb * v01) + fa * ((1.0 - fb) * v10 + fb * v11);
                let got = t.lookup(a0 + fa * (a1 - a0), b0 + fb * (b1 - b0)).0;
                close(&format!("{name} bilinear"), got, want, 1e-12);
            }
        }
    }
    assert_eq!(n2, 28, "2-D tables in the built-in set");
}

/// MODEL.md §4.6: every 1-D table (`cm_q`, the damping and extra terms, `eta_delta_h`) is exact
/// at its breakpoints and linear between them, against the CSV text.
#[test]
fn one_d_tables_are_exact_at_breakpoints_and_linear_between() {
    let mut n1 = 0;
    for (name, text) in BUILTIN_TABLE_FILES {
        if is_2d(name) {
            continue;
        }
        n1 += 1;
        let (xs, vs) = csv1(name);
        let t = parse_table1(name, text).unwrap();
        assert_eq!(t.axis.points(), &xs[..], "{name}");
        for (x, v) in xs.iter().zip(&vs) {
            let (got, e) = t.lookup(*x);
            assert_eq!(
                got.to_bits(),
                v.to_bits(),
                "{name} at {x}: {got} vs CSV {v}"
            );
            assert_eq!(e, Exit::Inside);
        }
        for k in 0..xs.len() - 1 {
            for f in [0.1, 0.5, 0.9] {
                let x = xs[k] + f * (xs[k + 1] - xs[k]);
                let want = vs[k] + f * (vs[k + 1] - vs[k]);
                close(&format!("{name} at {x}"), t.lookup(x).0, want, 1e-12);
            }
            // The slope is the segment's, at an interior point and one-sided at its start.
            let slope = (vs[k + 1] - vs[k]) / (xs[k + 1] - xs[k]);
            let mid = t.axis.locate(0.5 * (xs[k] + xs[k + 1]));
            close(&format!("{name} slope"), t.slope(&mid), slope, 1e-12);
            close(
                &format!("{name} slope at breakpoint {}", xs[k]),
                t.slope(&t.axis.locate(xs[k])),
                slope,
                1e-12,
            );
        }
    }
    assert_eq!(n1, 13, "1-D tables in the built-in set");
    // cm_q by name, with values read off the file: −6.020 at 10°, −6.700 at 15°.
    let cmq = parse_table1("cm_q", &csv_text("cm_q")).unwrap();
    assert_eq!(cmq.lookup(10.0).0, -6.02);
    close("cm_q(12.5)", cmq.lookup(12.5).0, -6.36, 1e-12);
}

/// The sign conventions the data README states (MODEL.md §4.6), read straight from the CSVs:
/// +δh pitches nose down at α = 0 (cm −0.060 → −0.253 from δh 0 to +25), +δa rolls left
/// (ΔCl_da = −0.048), +δr yaws nose left (ΔCn_dr = −0.045).
#[test]
fn data_readme_sign_conventions_hold_in_the_files() {
    close("cm_dh_0", csv2("cm_dh_0").at(0.0, 0.0), -0.060, 5e-4);
    close("cm_dh_p25", csv2("cm_dh_p25").at(0.0, 0.0), -0.253, 5e-4);
    let dcl = csv2("cl_da_20").at(0.0, 0.0) - csv2("cl_dh_0").at(0.0, 0.0);
    close("cl_da_20 - cl_dh_0", dcl, -0.048, 5e-4);
    let dcn = csv2("cn_dr_30").at(0.0, 0.0) - csv2("cn_dh_0").at(0.0, 0.0);
    close("cn_dr_30 - cn_dh_0", dcn, -0.045, 5e-4);
}

// ---------------------------------------------------------------------------------------------
// The build-up by hand.

const DEG: f64 = std::f64::consts::PI / 180.0;
const B: f64 = 9.144;
const CBAR: f64 = 3.45;

/// One build-up point. Angles in degrees; the 2-D tables are read at alpha = `alpha` or
/// interpolated halfway between `alpha` and `alpha_next`.
struct Point {
    alpha: f64,
    alpha_next: Option<f64>,
    beta: f64,
    dh: f64,
    da: f64,
    dr: f64,
    p: f64,
    q: f64,
    r: f64,
    vt: f64,
    dx: f64,
}

/// `(1 − f) a + f b`.
fn lin(a: f64, b: f64, f: f64) -> f64 {
    (1.0 - f) * a + f * b
}

/// The data README's build-up, by hand, from the CSV values: `[cx, cy, cz, cl, cm, cn]` and
/// the derivatives `∂/∂[da, dh, dr]` per rad.
fn hand(pt: &Point) -> ([f64; 6], [[f64; 3]; 6]) {
    let alpha_mid = match pt.alpha_next {
        Some(a1) => 0.5 * (pt.alpha + a1),
        None => pt.alpha,
    };
    // 2-D table at (alpha, beta): at the node, or the mean of two alpha rows.
    let t2 = |name: &str| {
        let c = csv2(name);
        match pt.alpha_next {
            Some(a1) => 0.5 * (c.at(pt.alpha, pt.beta) + c.at(a1, pt.beta)),
            None => c.at(pt.alpha, pt.beta),
        }
    };
    let t1 = |name: &str| {
        let t = csv1(name);
        match pt.alpha_next {
            Some(a1) => 0.5 * (csv1_at(&t, pt.alpha) + csv1_at(&t, a1)),
            None => csv1_at(&t, pt.alpha),
        }
    };
    assert!(alpha_mid.is_finite());
    // δh stacks: the bracketing layers and the fraction (value, slope per degree).
    let five = [
        (-25.0, "n25"),
        (-10.0, "n10"),
        (0.0, "0"),
        (10.0, "p10"),
        (25.0, "p25"),
    ];
    let three = [(-25.0, "n25"), (0.0, "0"), (25.0, "p25")];
    let stack = |c: &str, layers: &[(f64, &str)]| {
        let k = (0..layers.len() - 1)
            .rev()
            .find(|&k| layers[k].0 <= pt.dh)
            .unwrap();
        let (d0, n0) = layers[k];
        let (d1, n1) = layers[k + 1];
        let f = (pt.dh - d0) / (d1 - d0);
        let v0 = t2(&format!("{c}_dh_{n0}"));
        let v1 = t2(&format!("{c}_dh_{n1}"));
        (lin(v0, v1, f), (v1 - v0) / (d1 - d0))
    };
    let (cx_s, dcx) = stack("cx", &five);
    let (cz_s, dcz) = stack("cz", &five);
    let (cm_s, dcm) = stack("cm", &five);
    let (cl_s, dcl) = stack("cl", &three);
    let (cn_s, dcn) = stack("cn", &three);
    let eta_t = csv1("eta_delta_h");
    let k = (0..eta_t.0.len() - 1)
        .rev()
        .find(|&k| eta_t.0[k] <= pt.dh)
        .unwrap();
    let fe = (pt.dh - eta_t.0[k]) / (eta_t.0[k + 1] - eta_t.0[k]);
    let eta = lin(eta_t.1[k], eta_t.1[k + 1], fe);
    let deta = (eta_t.1[k + 1] - eta_t.1[k]) / (eta_t.0[k + 1] - eta_t.0[k]);

    let cy_s = t2("cy");
    let (cl0, cn0) = (t2("cl_dh_0"), t2("cn_dh_0"));
    // Increments per degree: the measured coefficient minus the base, over 20° or 30°.
    let cy_da = (t2("cy_da_20") - cy_s) / 20.0;
    let cl_da = (t2("cl_da_20") - cl0) / 20.0;
    let cn_da = (t2("cn_da_20") - cn0) / 20.0;
    let cy_dr = (t2("cy_dr_30") - cy_s) / 30.0;
    let cl_dr = (t2("cl_dr_30") - cl0) / 30.0;
    let cn_dr = (t2("cn_dr_30") - cn0) / 30.0;

    let c2v = CBAR / (2.0 * pt.vt);
    let b2v = B / (2.0 * pt.vt);
    let cx = cx_s + c2v * t1("cx_q") * pt.q;
    let cz = cz_s + c2v * t1("cz_q") * pt.q;
    let cy = cy_s + cy_da * pt.da + cy_dr * pt.dr + b2v * (t1("cy_r") * pt.r + t1("cy_p") * pt.p);
    let cl = cl_s
        + cl_da * pt.da
        + cl_dr * pt.dr
        + b2v * (t1("cl_r") * pt.r + t1("cl_p") * pt.p)
        + t1("delta_cl_beta") * pt.beta;
    let cm = cm_s * eta + cz * pt.dx + c2v * t1("cm_q") * pt.q + t1("delta_cm");
    let cn = cn_s
        + cn_da * pt.da
        + cn_dr * pt.dr
        + b2v * (t1("cn_r") * pt.r + t1("cn_p") * pt.p)
        + t1("delta_cn_beta") * pt.beta
        - cy * pt.dx * CBAR / B;
    let per_rad = 180.0 / std::f64::consts::PI;
    let arm = pt.dx * CBAR / B;
    let d = [
        [0.0, dcx, 0.0],
        [cy_da, 0.0, cy_dr],
        [0.0, dcz, 0.0],
        [cl_da, dcl, cl_dr],
        [0.0, dcm * eta + cm_s * deta + dcz * pt.dx, 0.0],
        [cn_da - cy_da * arm, dcn, cn_dr - cy_dr * arm],
    ]
    .map(|row| row.map(|v| v * per_rad));
    ([cx, cy, cz, cl, cm, cn], d)
}

fn input(pt: &Point) -> TableInput {
    let alpha = match pt.alpha_next {
        Some(a1) => 0.5 * (pt.alpha + a1),
        None => pt.alpha,
    };
    TableInput {
        alpha_rad: alpha * DEG,
        beta_rad: pt.beta * DEG,
        p: pt.p,
        q: pt.q,
        r: pt.r,
        vt: pt.vt,
        surfaces: [pt.da * DEG, pt.dh * DEG, pt.dr * DEG],
        b: B,
        cbar: CBAR,
        dx: pt.dx,
    }
}

/// MODEL.md §4.6 / data README build-up: at grid points chosen so the hand computation is
/// simple, `TableSet::evaluate` equals the README's formulas applied to the CSV values — δh
/// between layers (−5°: halfway −10..0, and 20/25 of −25..0 for Cl, Cn; +15°: 1/3 of 10..25 with
/// η 1 → 0.95; 0°: a layer, right-hand slope), alpha halfway between rows, the dx = 0.35 − 0.30
/// CG transfer into cm and cn, aileron/rudder increments over 20°/30°, damping at nonzero p, q,
/// r, ΔClβ/ΔCnβ times β in degrees — and the control derivatives likewise.
#[test]
fn build_up_equals_a_hand_computation_from_the_csv_values() {
    let set = TableSet::builtin().unwrap();
    let dx = 0.35 - 0.30;
    let points = [
        Point {
            alpha: 25.0,
            alpha_next: None,
            beta: -6.0,
            dh: -5.0,
            da: 7.0,
            dr: -12.0,
            p: 0.3,
            q: -0.2,
            r: 0.15,
            vt: 150.0,
            dx,
        },
        Point {
            alpha: 30.0,
            alpha_next: None,
            beta: 8.0,
            dh: 15.0,
            da: -20.0,
            dr: 30.0,
            p: -0.5,
            q: 0.4,
            r: -0.25,
            vt: 90.0,
            dx,
        },
        Point {
            alpha: 10.0,
            alpha_next: Some(15.0),
            beta: -2.0,
            dh: 0.0,
            da: 3.0,
            dr: 5.0,
            p: 0.8,
            q: 0.1,
            r: -0.6,
            vt: 120.0,
            dx,
        },
        Point {
            alpha: 15.0,
            alpha_next: None,
            beta: 20.0,
            dh: -17.5,
            da: -4.0,
            dr: -22.0,
            p: 0.05,
            q: -0.3,
            r: 0.4,
            vt: 200.0,
            dx: -0.02,
        },
    ];
    let names = ["cx", "cy", "cz", "cl", "cm", "cn"];
    for pt in &points {
        let (want, want_d) = hand(pt);
        let e = set.evaluate(&input(pt), &TermAdjust::default());
        assert!(e.exit.inside(), "{:?}", e.exit);
        for i in 0..6 {
            close(
                &format!(
                    "{} at alpha {} beta {} dh {}",
                    names[i], pt.alpha, pt.beta, pt.dh
                ),
                e.coeffs[i],
                want[i],
                1e-12,
            );
            for j in 0..3 {
                close(
                    &format!(
                        "d{}/d{} at alpha {} dh {}",
                        names[i],
                        ["da", "dh", "dr"][j],
                        pt.alpha,
                        pt.dh
                    ),
                    e.d_surfaces[i][j],
                    want_d[i][j],
                    1e-10,
                );
            }
        }
        // The hand computation is discriminating: every term it adds matters at these points.
        assert!(e.coeffs.iter().all(|c| *c != 0.0));
    }
    // ΔClβ enters per degree of β: at alpha 25°, beta −6° the term is 0.0003·(−6); with β in
    // radians cl would differ by 0.0003·6·(1 − π/180) ≈ 1.77e-3, far outside the tolerance.
    let e = set.evaluate(&input(&points[0]), &TermAdjust::default());
    let (want, _) = hand(&points[0]);
    let beta_in_rad = want[3] - 0.0003 * (-6.0) + 0.0003 * (-6.0 * DEG);
    assert!((e.coeffs[3] - beta_in_rad).abs() > 1e-3);
}

/// The airframe seam (MODEL.md §4.6) on the built-in F-16 passes the table build-up through
/// with the airframe's geometry and dx = x_cg_ref − x_cg = 0.35 − 0.30: `total` equals the hand
/// computation, `control` its derivatives, and `bar + control · δ = total`.
#[test]
fn airframe_seam_uses_the_build_up_with_the_airframe_cg() {
    let af = Airframe::load("f16-tp1538", None).unwrap();
    assert_eq!((af.b, af.cbar), (B, CBAR));
    let pt = Point {
        alpha: 20.0,
        alpha_next: None,
        beta: 4.0,
        dh: 5.0,
        da: -6.0,
        dr: 9.0,
        p: 0.2,
        q: 0.3,
        r: -0.1,
        vt: 110.0,
        dx: 0.35 - 0.30,
    };
    let (want, want_d) = hand(&pt);
    let tr = Trig::new(pt.alpha * DEG, pt.beta * DEG);
    let s = [pt.da * DEG, pt.dh * DEG, pt.dr * DEG];
    let ae = af.aerodynamics(&tr, pt.vt, pt.p, pt.q, pt.r, s);
    let rows = ae.control.rows();
    let bar = [
        ae.bar.cx, ae.bar.cy, ae.bar.cz, ae.bar.cl, ae.bar.cm, ae.bar.cn,
    ];
    for i in 0..6 {
        close(&format!("total[{i}]"), ae.total[i], want[i], 1e-12);
        let lin: f64 = (0..3).map(|j| rows[i][j] * s[j]).sum();
        close(
            &format!("bar[{i}] + control·δ"),
            bar[i] + lin,
            ae.total[i],
            1e-13,
        );
        for j in 0..3 {
            close(
                &format!("control[{i}][{j}]"),
                rows[i][j],
                want_d[i][j],
                1e-10,
            );
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Outside the grid.

fn eval_deg(
    set: &TableSet,
    alpha: f64,
    beta: f64,
    dh: f64,
) -> flightbench::model::tables::TableEval {
    set.evaluate(
        &TableInput {
            alpha_rad: alpha * DEG,
            beta_rad: beta * DEG,
            p: 0.1,
            q: 0.05,
            r: -0.1,
            vt: 100.0,
            surfaces: [3.0 * DEG, dh * DEG, -4.0 * DEG],
            b: B,
            cbar: CBAR,
            dx: 0.05,
        },
        &TermAdjust::default(),
    )
}

/// MODEL.md §4.6, data README "outside the breakpoints": a lookup beyond the grid uses the edge
/// value (no extrapolation) and records which edge was left — `Exit` from `Table2::lookup`,
/// `GridExit` bits from `TableSet::evaluate` — for alpha > 90°, alpha < −20°, |beta| > 30° and
/// δh beyond ±25°; at the edges themselves nothing is recorded.
#[test]
fn lookups_outside_the_grid_clamp_at_the_edge_and_are_recorded() {
    let t = parse_table2("cm_dh_0", &csv_text("cm_dh_0")).unwrap();
    let c = csv2("cm_dh_0");
    let (v, er, ec) = t.lookup(95.0, 4.0);
    assert_eq!((v, er, ec), (c.at(90.0, 4.0), Exit::Above, Exit::Inside));
    let (v, er, ec) = t.lookup(-35.0, -40.0);
    assert_eq!((v, er, ec), (c.at(-20.0, -30.0), Exit::Below, Exit::Below));
    let (v, er, ec) = t.lookup(10.0, 31.0);
    assert_eq!((v, er, ec), (c.at(10.0, 30.0), Exit::Inside, Exit::Above));
    // Halfway between rows but beyond the beta edge: linear in alpha along the edge column.
    let (v, _, ec) = t.lookup(12.5, -45.0);
    close(
        "edge column",
        v,
        0.5 * (c.at(10.0, -30.0) + c.at(15.0, -30.0)),
        1e-12,
    );
    assert_eq!(ec, Exit::Below);
    let (_, er, ec) = t.lookup(90.0, 30.0);
    assert_eq!((er, ec), (Exit::Inside, Exit::Inside));

    let set = TableSet::builtin().unwrap();
    assert_eq!(set.ranges(), [(-20.0, 90.0), (-30.0, 30.0), (-25.0, 25.0)]);
    let inside = eval_deg(&set, 90.0, 29.0, 25.0);
    assert!(inside.exit.inside(), "{}", inside.exit.describe());
    assert!(eval_deg(&set, -20.0, -29.0, -25.0).exit.inside());
    // (alpha, beta, dh) outside, the exit bits, and the edge point it clamps to.
    type Case = (f64, f64, f64, u8, (f64, f64, f64));
    let cases: [Case; 7] = [
        (95.0, 0.0, 0.0, GridExit::ALPHA_HIGH, (90.0, 0.0, 0.0)),
        (120.0, 5.0, -5.0, GridExit::ALPHA_HIGH, (90.0, 5.0, -5.0)),
        (-25.0, 0.0, 0.0, GridExit::ALPHA_LOW, (-20.0, 0.0, 0.0)),
        (10.0, 0.0, 30.0, GridExit::DH_HIGH, (10.0, 0.0, 25.0)),
        (10.0, 0.0, -40.0, GridExit::DH_LOW, (10.0, 0.0, -25.0)),
        (
            100.0,
            0.0,
            -26.0,
            GridExit::ALPHA_HIGH | GridExit::DH_LOW,
            (90.0, 0.0, -25.0),
        ),
        (
            -21.0,
            0.0,
            26.0,
            GridExit::ALPHA_LOW | GridExit::DH_HIGH,
            (-20.0, 0.0, 25.0),
        ),
    ];
    for (a, b, dh, bits, edge) in cases {
        let out = eval_deg(&set, a, b, dh);
        let at_edge = eval_deg(&set, edge.0, edge.1, edge.2);
        assert_eq!(
            out.exit,
            GridExit(bits),
            "alpha {a} beta {b} dh {dh}: {}",
            out.exit.describe()
        );
        assert!(at_edge.exit.inside());
        assert_eq!(
            out.coeffs, at_edge.coeffs,
            "alpha {a} beta {b} dh {dh}: clamped value"
        );
        if dh.abs() > 25.0 {
            // The value is held beyond the last layer: its δh slope is zero there, while the
            // aileron and rudder columns are those at the edge.
            for (row, edge_row) in out.d_surfaces.iter().zip(&at_edge.d_surfaces) {
                assert_eq!(row[1], 0.0, "dh {dh}: slope outside the stack");
                assert_eq!((row[0], row[2]), (edge_row[0], edge_row[2]));
            }
        } else {
            assert_eq!(out.d_surfaces, at_edge.d_surfaces);
        }
    }
    assert!(GridExit(GridExit::ALPHA_HIGH | GridExit::DH_LOW)
        .describe()
        .contains("alpha above the last breakpoint, dh below the first breakpoint"));
    // |beta| > 30°: every table lookup is clamped at ±30°, and so is the β of the ΔClβ(α)·β and
    // ΔCnβ(α)·β terms (alpha 30°: ΔCnβ = 0.001 per degree would otherwise extrapolate cn).
    for (beta, edge, bit) in [
        (35.0, 30.0, GridExit::BETA_HIGH),
        (-40.0, -30.0, GridExit::BETA_LOW),
    ] {
        let out = eval_deg(&set, 30.0, beta, 2.0);
        // The edge itself (29.999999999999996 after the radian round trip is inside).
        let at_edge = eval_deg(&set, 30.0, edge, 2.0);
        assert_eq!(out.exit, GridExit(bit), "beta {beta}");
        assert!(at_edge.exit.inside());
        for i in 0..6 {
            close(
                &format!("beta {beta}: coefficient {i}"),
                out.coeffs[i],
                at_edge.coeffs[i],
                1e-12,
            );
        }
        for (row, edge_row) in out.d_surfaces.iter().zip(&at_edge.d_surfaces) {
            for j in 0..3 {
                close(
                    &format!("beta {beta}: derivative"),
                    row[j],
                    edge_row[j],
                    1e-12,
                );
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Bad files.

/// A temporary directory holding a copy of the built-in tables; removed when dropped.
struct TableDir(PathBuf);

impl TableDir {
    fn new(tag: &str) -> Self {
        let d =
            std::env::temp_dir().join(format!("flightbench-tables-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        for (name, text) in BUILTIN_TABLE_FILES {
            std::fs::write(d.join(format!("{name}.csv")), text).unwrap();
        }
        Self(d)
    }
    fn path(&self, name: &str) -> PathBuf {
        self.0.join(name)
    }
    fn read(&self, name: &str) -> String {
        std::fs::read_to_string(self.path(name)).unwrap()
    }
    fn write(&self, name: &str, text: &str) {
        std::fs::write(self.path(name), text).unwrap();
    }
    /// Replace line `line` (1-based) of a file by `f(line)`.
    fn edit_line(&self, name: &str, line: usize, f: impl Fn(&str) -> String) {
        let text = self.read(name);
        let mut lines: Vec<String> = text.lines().map(String::from).collect();
        lines[line - 1] = f(&lines[line - 1]);
        self.write(name, &(lines.join("\n") + "\n"));
    }
    /// Replace cell `column` (1-based) of line `line` by `value`.
    fn set_cell(&self, name: &str, line: usize, column: usize, value: &str) {
        self.edit_line(name, line, |l| {
            let mut c: Vec<&str> = l.split(',').collect();
            c[column - 1] = value;
            c.join(",")
        });
    }
    fn dir(&self) -> &str {
        self.0.to_str().unwrap()
    }
    /// Load as a user does, `Airframe::load(dir)`, and return the error message.
    fn load_error(&self) -> String {
        match Airframe::load(self.dir(), None) {
            Ok(_) => panic!("{}: loaded although a table is broken", self.dir()),
            Err(e) => e.to_string(),
        }
    }
    /// Load through `TableSet::read_dir` + `TableSet::from_files`, and return the error.
    fn set_error(&self) -> String {
        let files = TableSet::read_dir(&self.0).unwrap();
        match TableSet::from_files("test set", files) {
            Ok(_) => panic!("{}: from_files accepted a broken table", self.dir()),
            Err(e) => e.to_string(),
        }
    }
}

impl Drop for TableDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

#[track_caller]
fn has(msg: &str, parts: &[&str]) {
    for p in parts {
        assert!(msg.contains(p), "error message lacks `{p}`:\n{msg}");
    }
}

/// A directory holding an unmodified copy of the 41 built-in CSVs loads through
/// `Airframe::load(dir)` (MODEL.md §4.6) into the same coefficients, derivatives and table
/// digest as the built-in `f16-tp1538`.
#[test]
fn directory_copy_of_the_builtin_tables_flies_the_same_aircraft() {
    let d = TableDir::new("copy");
    let from_dir = Airframe::load(d.dir(), None).unwrap();
    let builtin = Airframe::load("f16-tp1538", None).unwrap();
    assert_eq!(from_dir.aero_digest(), builtin.aero_digest());
    assert!(from_dir.aero_digest().is_some_and(|s| s.len() == 64));
    assert_eq!(
        (from_dir.mass_kg, from_dir.s, from_dir.b, from_dir.cbar),
        (builtin.mass_kg, builtin.s, builtin.b, builtin.cbar)
    );
    for (a, b, v, p, q, r, s) in [
        (7.5, 0.0, 131.0, 0.0, 0.0, 0.0, [0.0, -5.27, 0.0]),
        (23.0, -7.0, 90.0, 0.4, -0.2, 0.3, [4.0, 12.0, -9.0]),
        (65.0, 18.0, 60.0, -1.0, 0.5, 0.2, [-15.0, -22.0, 20.0]),
        (95.0, -33.0, 50.0, 0.1, 0.1, 0.1, [0.0, 26.0, 0.0]),
    ] {
        let tr = Trig::new(a * DEG, b * DEG);
        let s = s.map(|x: f64| x * DEG);
        let x = from_dir.aerodynamics(&tr, v, p, q, r, s);
        let y = builtin.aerodynamics(&tr, v, p, q, r, s);
        assert_eq!(x, y, "alpha {a} beta {b}");
    }
    // A changed value changes the digest (so it identifies the data, not the file names).
    d.set_cell("cm_q.csv", 5, 2, "-3.421");
    let changed = Airframe::load(d.dir(), None).unwrap();
    assert_ne!(changed.aero_digest(), builtin.aero_digest());
}

/// MODEL.md §4.6 / [`flightbench::model::table`]: a ragged row is an error naming the file, the
/// row and the column at the row's end (its last cell for a short row, the first surplus cell
/// for a long one), through `Airframe::load(dir)` and through `TableSet::from_files`.
#[test]
fn ragged_rows_name_file_row_and_column() {
    let d = TableDir::new("ragged");
    // Line 8 is alpha = 10°: drop its last value (19 cells for 20 columns).
    d.edit_line("cm_dh_0.csv", 8, |l| {
        l.rsplit_once(',').unwrap().0.to_string()
    });
    for msg in [d.load_error(), d.set_error()] {
        has(
            &msg,
            &[
                "cm_dh_0.csv",
                "row 8, column 19",
                "ragged row",
                "18 values for 19",
            ],
        );
    }
    let d = TableDir::new("ragged-long");
    d.edit_line("cz_dh_p10.csv", 3, |l| format!("{l},0.5"));
    has(
        &d.load_error(),
        &["cz_dh_p10.csv", "row 3, column 21", "20 values for 19"],
    );
    let d = TableDir::new("ragged-1d");
    d.edit_line("cl_r.csv", 4, |l| format!("{l},1"));
    has(
        &d.load_error(),
        &["cl_r.csv", "row 4, column 3", "expected 2 columns"],
    );
}

/// Breakpoints must be strictly increasing (MODEL.md §4.6): a decreasing alpha row breakpoint,
/// a decreasing beta column breakpoint and a duplicate alpha breakpoint of a 1-D table are each
/// reported at their cell.
#[test]
fn non_increasing_and_duplicate_breakpoints_name_their_cell() {
    let d = TableDir::new("decreasing-row");
    // alpha 5, 10, then 9 on line 9 (was 15).
    d.set_cell("cx_dh_0.csv", 9, 1, "9.0");
    for msg in [d.load_error(), d.set_error()] {
        has(
            &msg,
            &[
                "cx_dh_0.csv",
                "row 9, column 1",
                "strictly increasing",
                "9 after 10",
            ],
        );
    }
    let d = TableDir::new("decreasing-col");
    // beta −10, then −12 in column 7 of the header (was −8).
    d.set_cell("cn_dh_n25.csv", 1, 7, "-12.0");
    has(
        &d.load_error(),
        &["cn_dh_n25.csv", "row 1, column 7", "strictly increasing"],
    );
    let d = TableDir::new("duplicate");
    // cm_q: alpha 20 on line 10 and again on line 11 (was 25).
    d.set_cell("cm_q.csv", 11, 1, "20.0");
    for msg in [d.load_error(), d.set_error()] {
        has(
            &msg,
            &["cm_q.csv", "row 11, column 1", "duplicate breakpoint"],
        );
    }
}

/// Values must be finite numbers (MODEL.md §4.6): a NaN and a non-numeric cell are reported at
/// their row and column.
#[test]
fn nan_and_non_numeric_cells_name_their_cell() {
    let d = TableDir::new("nan");
    // cl_dh_p25, alpha 30° (line 12), beta 0° (column 11).
    d.set_cell("cl_dh_p25.csv", 12, 11, "NaN");
    for msg in [d.load_error(), d.set_error()] {
        has(
            &msg,
            &["cl_dh_p25.csv", "row 12, column 11", "not a finite number"],
        );
    }
    let d = TableDir::new("inf");
    d.set_cell("delta_cm.csv", 6, 2, "inf");
    has(
        &d.load_error(),
        &["delta_cm.csv", "row 6, column 2", "not a finite number"],
    );
    let d = TableDir::new("text");
    d.set_cell("cz_q.csv", 5, 2, "-29.5O");
    for msg in [d.load_error(), d.set_error()] {
        has(
            &msg,
            &["cz_q.csv", "row 5, column 2", "`-29.5O` is not a number"],
        );
    }
    let d = TableDir::new("empty-cell");
    d.set_cell("cy.csv", 21, 19, " ");
    has(
        &d.load_error(),
        &["cy.csv", "row 21, column 19", "empty cell"],
    );
}

/// The set's composition (MODEL.md §4.6): an unknown table name is refused naming the file and
/// listing the names the build-up reads; a missing required table names the table and the set;
/// a second δh = 0 layer under another spelling is a duplicate.
#[test]
fn unknown_missing_and_duplicate_tables_are_named() {
    let d = TableDir::new("unknown");
    d.write("cm_foo.csv", &csv_text("cm_q"));
    for msg in [d.load_error(), d.set_error()] {
        has(&msg, &["cm_foo.csv", "unknown table name `cm_foo`", "cm_q"]);
    }
    let d = TableDir::new("missing");
    std::fs::remove_file(d.path("cn_r.csv")).unwrap();
    let msg = d.load_error();
    has(&msg, &["missing table `cn_r`", d.dir()]);
    has(&d.set_error(), &["test set", "missing table `cn_r`"]);
    let d = TableDir::new("dup-layer");
    d.write("cm_dh_p0.csv", &csv_text("cm_dh_0"));
    has(
        &d.load_error(),
        &["cm_dh_", "duplicates another cm_dh layer at 0"],
    );
    let d = TableDir::new("one-layer");
    for n in ["cl_dh_n25", "cl_dh_p25"] {
        std::fs::remove_file(d.path(&format!("{n}.csv"))).unwrap();
    }
    has(&d.load_error(), &["cl_dh_<dh>", "1 found, at least 2"]);
    let d = TableDir::new("grid-mismatch");
    // A layer with one alpha row fewer than the other cx_dh layers.
    let text = d.read("cx_dh_p10.csv");
    let cut: Vec<&str> = text.lines().take(20).collect();
    d.write("cx_dh_p10.csv", &(cut.join("\n") + "\n"));
    has(
        &d.load_error(),
        &["cx_dh_p10.csv", "same alpha and beta breakpoints"],
    );
}

/// Axis names guard against transposed or mislabelled files (MODEL.md §4.6): a correctly
/// transposed `cy` (beta rows, alpha columns) and an `eta_delta_h` against alpha are refused at
/// row 1, column 1 of the file.
#[test]
fn transposed_and_mislabelled_headers_are_refused() {
    let d = TableDir::new("transposed");
    let c = csv2("cy");
    let mut t = String::from("beta_deg\\alpha_deg");
    for a in &c.rows {
        t += &format!(",{a:.1}");
    }
    t.push('\n');
    for (j, b) in c.cols.iter().enumerate() {
        t += &format!("{b:.1}");
        for i in 0..c.rows.len() {
            t += &format!(",{}", c.v[i][j]);
        }
        t.push('\n');
    }
    // The transposed file is a valid table by itself…
    let tt = parse_table2("cy.csv", &t).unwrap();
    assert_eq!(tt.lookup(4.0, 10.0).0, c.at(10.0, 4.0));
    d.write("cy.csv", &t);
    // …but not the one the build-up reads.
    for msg in [d.load_error(), d.set_error()] {
        has(
            &msg,
            &[
                "cy.csv",
                "row 1, column 1",
                "alpha_deg\\beta_deg",
                "beta_deg\\alpha_deg",
            ],
        );
    }
    let d = TableDir::new("mislabelled");
    d.edit_line("eta_delta_h.csv", 1, |_| String::from("alpha_deg,value"));
    has(
        &d.load_error(),
        &["eta_delta_h.csv", "row 1, column 1", "dh_deg", "alpha_deg"],
    );
    let d = TableDir::new("no-corner");
    d.edit_line("cn_da_20.csv", 1, |l| {
        l.replacen("alpha_deg\\beta_deg", "alpha_deg", 1)
    });
    has(
        &d.load_error(),
        &["cn_da_20.csv", "row 1, column 1", "corner cell"],
    );
}

/// An airframe TOML whose `[aerodynamics.files]` names a file that does not exist is refused
/// naming the field and the missing path; a TOML that points `tables` at a directory with a
/// broken file reports that file's row and column (MODEL.md §4.6).
#[test]
fn airframe_toml_with_a_missing_or_broken_table_file_is_refused() {
    let d = TableDir::new("toml");
    let toml = flightbench::model::airframe::F16_TP1538_TOML;
    assert!(toml.contains("tables = \"f16-tp1538\""));
    d.write(
        "missing.toml",
        &format!("{toml}\n[aerodynamics.files]\ncm_q = \"nowhere/cm_q_v2.csv\"\n"),
    );
    let p = d.path("missing.toml");
    let msg = Airframe::load(p.to_str().unwrap(), None)
        .unwrap_err()
        .to_string();
    has(
        &msg,
        &[
            "missing.toml",
            "aerodynamics.files.cm_q",
            "nowhere/cm_q_v2.csv",
            "no such table file",
        ],
    );
    // The same file naming an existing replacement loads, relative to the TOML.
    d.write("cm_q_v2.csv", &csv_text("cm_q").replace("-6.020", "-6.500"));
    d.write(
        "replaced.toml",
        &format!("{toml}\n[aerodynamics.files]\ncm_q = \"cm_q_v2.csv\"\n"),
    );
    let a = Airframe::load("replaced.toml", Some(&d.0)).unwrap();
    let builtin = Airframe::load("f16-tp1538", None).unwrap();
    assert_ne!(a.aero_digest(), builtin.aero_digest());
    let tr = Trig::new(10.0 * DEG, 0.0);
    let (x, y) = (
        a.aerodynamics(&tr, 100.0, 0.0, 1.0, 0.0, [0.0; 3]),
        builtin.aerodynamics(&tr, 100.0, 0.0, 1.0, 0.0, [0.0; 3]),
    );
    close(
        "cm difference from cm_q",
        x.total[4] - y.total[4],
        CBAR / 200.0 * -0.48,
        1e-12,
    );
    // `tables` pointing at a directory (relative to the TOML) with a broken file.
    std::fs::create_dir_all(d.path("sub")).unwrap();
    for (name, text) in BUILTIN_TABLE_FILES {
        std::fs::write(d.path("sub").join(format!("{name}.csv")), text).unwrap();
    }
    let broken = d.path("sub").join("cn_p.csv");
    let t = std::fs::read_to_string(&broken).unwrap();
    std::fs::write(&broken, t.replacen("\n10.0,", "\n10.0,,", 1)).unwrap();
    d.write(
        "dir.toml",
        &toml.replace("tables = \"f16-tp1538\"", "tables = \"sub\""),
    );
    let msg = Airframe::load("dir.toml", Some(&d.0))
        .unwrap_err()
        .to_string();
    has(
        &msg,
        &[
            "dir.toml",
            "cn_p.csv",
            "row 8, column 3",
            "expected 2 columns",
        ],
    );
}

/// The in-memory path `TableSet::from_files` validates the same way and never panics, even on
/// empty or header-only files.
#[test]
fn from_files_refuses_degenerate_files_without_panicking() {
    let files = |name: &str, text: &str| -> Vec<TableFile> {
        BUILTIN_TABLE_FILES
            .iter()
            .map(|(n, t)| TableFile {
                name: (*n).to_string(),
                file: format!("mem/{n}.csv"),
                text: if *n == name {
                    text.to_string()
                } else {
                    (*t).to_string()
                },
            })
            .collect()
    };
    assert!(TableSet::from_files("mem", files("", "")).is_ok());
    for (name, text, parts) in [
        ("cm_q", "", vec!["mem/cm_q.csv", "empty"]),
        (
            "cm_q",
            "alpha_deg,value\n",
            vec!["mem/cm_q.csv", "0 breakpoint(s)"],
        ),
        (
            "cm_q",
            "alpha_deg,value\n0,1\n",
            vec!["mem/cm_q.csv", "1 breakpoint(s)"],
        ),
        ("cy", "", vec!["mem/cy.csv", "empty"]),
        (
            "cy",
            "alpha_deg\\beta_deg,0\n0,1\n5,2\n",
            vec!["mem/cy.csv", "1 breakpoint(s)"],
        ),
        (
            "cy",
            "alpha_deg\\beta_deg,\n",
            vec!["mem/cy.csv", "row 1, column 2", "empty cell"],
        ),
        (
            "eta_delta_h",
            "dh_deg\n0\n",
            vec!["mem/eta_delta_h.csv", "row 1"],
        ),
        ("cx_dh_0", "\u{feff}", vec!["mem/cx_dh_0.csv"]),
    ] {
        let r = std::panic::catch_unwind(|| TableSet::from_files("mem", files(name, text)));
        let msg = match r {
            Ok(Err(e)) => e.to_string(),
            Ok(Ok(_)) => panic!("{name} = {text:?} accepted"),
            Err(_) => panic!("{name} = {text:?} panicked"),
        };
        has(&msg, &parts);
    }
}

// ---------------------------------------------------------------------------------------------
// Allocation.

/// [`flightbench::model::table`]: lookups allocate nothing — 10,000 evaluations of
/// `TableSet::evaluate` and of the airframe seam `Airframe::aerodynamics` (MODEL.md §4.6),
/// inside and outside the grid, make zero heap allocations.
#[test]
fn lookups_allocate_nothing() {
    let set = TableSet::builtin().unwrap();
    let af = Airframe::load("f16-tp1538", None).unwrap();
    let adj = TermAdjust::default();
    // The counter works (the test is not vacuous).
    let (n, v) = allocations_in(|| black_box(vec![1.0f64; 8]));
    assert!(n >= 1, "the counting allocator saw {n} allocations");
    drop(v);
    let (n, sum) = allocations_in(|| {
        let mut sum = 0.0;
        for k in 0..10_000 {
            let f = k as f64 / 10_000.0;
            let x = TableInput {
                alpha_rad: (-30.0 + 130.0 * f) * DEG,
                beta_rad: (-35.0 + 70.0 * ((7.0 * f) % 1.0)) * DEG,
                p: 0.3,
                q: -0.1,
                r: 0.2,
                vt: 60.0 + 100.0 * f,
                surfaces: [
                    (-20.0 + 40.0 * f) * DEG,
                    (-30.0 + 60.0 * ((3.0 * f) % 1.0)) * DEG,
                    (25.0 - 50.0 * f) * DEG,
                ],
                b: B,
                cbar: CBAR,
                dx: 0.05,
            };
            let e = set.evaluate(black_box(&x), &adj);
            let tr = Trig::new(x.alpha_rad, x.beta_rad);
            let a = af.aerodynamics(&tr, x.vt, x.p, x.q, x.r, x.surfaces);
            sum += black_box(e.coeffs[4] + a.total[4] + a.control.cm_de + e.exit.0 as f64);
        }
        sum
    });
    assert!(sum.is_finite());
    assert_eq!(n, 0, "{n} heap allocations in 10,000 table evaluations");
}

/// Files written by spreadsheets on Windows (CRLF line endings) load to the same coefficients as
/// the built-in set (MODEL.md §4.6); the digest differs, since it is over the file texts.
#[test]
fn crlf_line_endings_load_to_the_same_coefficients() {
    let d = TableDir::new("crlf");
    for (name, text) in BUILTIN_TABLE_FILES {
        d.write(&format!("{name}.csv"), &text.replace('\n', "\r\n"));
    }
    assert!(d.read("cy.csv").contains("\r\n"));
    let a = Airframe::load(d.dir(), None).unwrap();
    let b = Airframe::load("f16-tp1538", None).unwrap();
    assert_ne!(a.aero_digest(), b.aero_digest());
    for (alpha, beta) in [(7.5, 0.0), (33.0, -12.0), (88.0, 27.0)] {
        let tr = Trig::new(alpha * DEG, beta * DEG);
        let s = [2.0 * DEG, -7.0 * DEG, 5.0 * DEG];
        assert_eq!(
            a.aerodynamics(&tr, 100.0, 0.1, 0.2, 0.3, s),
            b.aerodynamics(&tr, 100.0, 0.1, 0.2, 0.3, s),
            "alpha {alpha} beta {beta}"
        );
    }
}

/// A CSV saved as "CSV UTF-8" by a spreadsheet starts with a byte-order mark (U+FEFF). The
/// table set should read it like the same file without the mark (MODEL.md §4.6: a user can fly
/// their own data). Today the mark becomes part of the axis name, and the file is refused with
/// "must be tabulated as `alpha_deg\beta_deg` …, found `alpha_deg\beta_deg`" — the two names
/// print identically.
#[test]
fn csv_with_a_utf8_byte_order_mark_loads() {
    let d = TableDir::new("bom");
    for name in ["cy", "cm_q"] {
        let text = d.read(&format!("{name}.csv"));
        d.write(&format!("{name}.csv"), &format!("\u{feff}{text}"));
    }
    let a = Airframe::load(d.dir(), None).unwrap_or_else(|e| panic!("{e}"));
    let b = Airframe::load("f16-tp1538", None).unwrap();
    let tr = Trig::new(20.0 * DEG, 5.0 * DEG);
    let s = [2.0 * DEG, -7.0 * DEG, 5.0 * DEG];
    assert_eq!(
        a.aerodynamics(&tr, 100.0, 0.1, 0.2, 0.3, s),
        b.aerodynamics(&tr, 100.0, 0.1, 0.2, 0.3, s)
    );
}

/// `TermAdjust` (the scenario's `[aero.scale]` / `[aero.offset]`, MODEL.md §4.6) acts on its own
/// build-up term only: an offset on the static `cl`, `cn` or `cy` term shifts that coefficient by
/// the offset at every aileron and rudder deflection, and leaves the control derivatives (the
/// aileron and rudder increments are their own terms `cl_da`, `cl_dr`, …) unchanged; a scale on
/// `cl` likewise leaves `∂cl/∂da` alone.
#[test]
fn term_adjustments_act_on_their_own_term_only() {
    use flightbench::model::tables::TERMS;
    let set = TableSet::builtin().unwrap();
    let k = |name: &str| TERMS.iter().position(|t| *t == name).unwrap();
    let nominal = TermAdjust::default();
    let x = |da: f64, dr: f64| TableInput {
        alpha_rad: 20.0 * DEG,
        beta_rad: 6.0 * DEG,
        p: 0.0,
        q: 0.0,
        r: 0.0,
        vt: 100.0,
        surfaces: [da * DEG, -3.0 * DEG, dr * DEG],
        b: B,
        cbar: CBAR,
        dx: 0.0,
    };
    for (term, coeff) in [("cl", 3), ("cn", 5), ("cy", 1)] {
        let mut adj = TermAdjust::default();
        adj.offset[k(term)] = 0.01;
        for (da, dr) in [(0.0, 0.0), (15.0, 0.0), (0.0, -20.0), (-10.0, 25.0)] {
            let a = set.evaluate(&x(da, dr), &nominal);
            let b = set.evaluate(&x(da, dr), &adj);
            close(
                &format!(
                    "offset 0.01 on `{term}` at da {da}, dr {dr}: shift of coefficient {coeff}"
                ),
                b.coeffs[coeff] - a.coeffs[coeff],
                0.01,
                1e-12,
            );
            for j in [0, 2] {
                close(
                    &format!("offset on `{term}`: d(coefficient {coeff})/d(surface {j})"),
                    b.d_surfaces[coeff][j],
                    a.d_surfaces[coeff][j],
                    1e-12,
                );
            }
        }
    }
    let mut adj = TermAdjust::default();
    adj.scale[k("cl")] = 1.2;
    let (a, b) = (
        set.evaluate(&x(5.0, 5.0), &nominal),
        set.evaluate(&x(5.0, 5.0), &adj),
    );
    close(
        "scale on `cl`: dcl/dda",
        b.d_surfaces[3][0],
        a.d_surfaces[3][0],
        1e-12,
    );
}
