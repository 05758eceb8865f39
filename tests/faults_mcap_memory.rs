//! `inspect` and `export` stream: their peak memory does not grow with the file's length.
//!
//! In a test binary of its own: a child's peak RSS (from `wait4`) includes the memory of the
//! process that spawned it up to the `exec`, so the spawning process must stay small — no
//! other test loading files beside it.

#[path = "common/mod.rs"]
mod shared;
use shared::faults;

use faults::{bin, flightbench};
use std::path::{Path, PathBuf};
use std::process::Stdio;
use std::sync::OnceLock;

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// This binary's scratch directory, emptied once per process (a fixed name under the target
/// directory, so repeated runs do not pile up files).
fn dir() -> PathBuf {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join("faults-mcap-rss");
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    })
    .clone()
}

/// Peak resident memory [KiB] and exit code of the binary run with `args` (its own rusage,
/// from wait4).
// The child is reaped by wait4 (for its rusage), not by `Child::wait`.
#[allow(clippy::zombie_processes)]
fn peak_rss_kib(args: &[&str]) -> (i64, i32) {
    let child = bin()
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let pid = child.id() as libc::pid_t;
    let mut status = 0;
    // SAFETY: plain syscall on our own child; `usage` is a valid out-pointer.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    let r = unsafe { libc::wait4(pid, &mut status, 0, &mut usage) };
    assert_eq!(r, pid, "wait4: {}", std::io::Error::last_os_error());
    let code = if libc::WIFEXITED(status) {
        libc::WEXITSTATUS(status)
    } else {
        -1
    };
    (usage.ru_maxrss, code)
}

#[test]
fn inspect_and_export_memory_does_not_grow_with_the_file() {
    let d = dir();
    let mut files = Vec::new();
    for secs in [5, 50] {
        let path = d.join(format!("herbst-{secs}s.mcap"));
        let set = format!("duration_s={secs}");
        let (code, _, err) =
            flightbench(&["run", "herbst-case1", "--set", &set, "--mcap", s(&path)]);
        assert_eq!(code, Some(0), "{err}");
        files.push((path.clone(), std::fs::metadata(&path).unwrap().len()));
    }
    let growth = (files[1].1 - files[0].1) as f64 / 1024.0;
    for (what, mut args) in [
        ("inspect", vec!["inspect"]),
        (
            "export",
            vec![
                "export",
                "--force",
                "--paths",
                "/plant/state.alpha_deg,/control/estimator.theta2_hat[1],/metrics.rmse_deg",
            ],
        ),
    ] {
        let mut rss = Vec::new();
        for (k, (path, size)) in files.iter().enumerate() {
            let csv = d.join(format!("out-{k}.csv"));
            let mut a = args.clone();
            a.push(s(path));
            if what == "export" {
                a.extend(["--csv", s(&csv)]);
            }
            let (kib, code) = peak_rss_kib(&a);
            assert_eq!(code, 0, "{what} {}", path.display());
            println!(
                "{what}: {:>6.1} MB file -> peak RSS {:>6.1} MB",
                *size as f64 / 1e6,
                kib as f64 / 1024.0
            );
            rss.push(kib);
        }
        let rss_growth = (rss[1] - rss[0]) as f64;
        println!(
            "{what}: file grew by {:.1} MB, peak RSS by {:.2} MB ({:.1} % of the file growth)",
            growth / 1024.0,
            rss_growth / 1024.0,
            100.0 * rss_growth / growth
        );
        assert!(
            rss_growth < 0.1 * growth,
            "{what}: peak RSS grew by {rss_growth} KiB for {growth:.0} KiB more file"
        );
        args.clear();
    }
    std::fs::remove_dir_all(&d).unwrap();
}
