//! Fault-injection helpers shared by the fault tests: a small filesystem that fills up, and
//! the binary run with its output captured.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// A tmpfs of a fixed size, mounted for one test and unmounted when dropped: writes into it
/// fail with "No space left on device" once it is full. Mounting needs root (CI runs as
/// root); where it cannot mount, the test fails with the reason instead of passing unchecked.
pub struct SmallFs {
    pub dir: PathBuf,
}

impl SmallFs {
    pub fn mount(name: &str, bytes: u64) -> SmallFs {
        let dir =
            std::env::temp_dir().join(format!("flightbench-fullfs-{name}-{}", std::process::id()));
        let _ = Command::new("umount").arg(&dir).output();
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let out = Command::new("mount")
            .args(["-t", "tmpfs", "-o", &format!("size={bytes}")])
            .arg("tmpfs")
            .arg(&dir)
            .output()
            .expect("running mount");
        assert!(
            out.status.success(),
            "this full-disk test needs to mount a {bytes}-byte tmpfs at {} and could not \
             (run the tests as root, as CI does): {}",
            dir.display(),
            String::from_utf8_lossy(&out.stderr)
        );
        println!("mounted a {bytes}-byte tmpfs at {}", dir.display());
        SmallFs { dir }
    }

    /// Fill the filesystem to within `leave` bytes of full.
    pub fn fill_leaving(&self, leave: u64) {
        let free = self.free_bytes();
        if free > leave {
            std::fs::write(self.dir.join("ballast"), vec![0u8; (free - leave) as usize]).ok();
        }
    }

    /// Free bytes (from `df`).
    pub fn free_bytes(&self) -> u64 {
        let out = Command::new("df")
            .args(["--output=avail", "-B1"])
            .arg(&self.dir)
            .output()
            .expect("running df");
        String::from_utf8_lossy(&out.stdout)
            .lines()
            .nth(1)
            .and_then(|l| l.trim().parse().ok())
            .unwrap_or(0)
    }

    /// Names of the files now in `dir` (recursively, relative), sorted.
    pub fn files(&self, dir: &Path) -> Vec<String> {
        let mut v = Vec::new();
        fn walk(base: &Path, d: &Path, v: &mut Vec<String>) {
            if let Ok(rd) = std::fs::read_dir(d) {
                for e in rd.flatten() {
                    let p = e.path();
                    if p.is_dir() {
                        walk(base, &p, v);
                    } else if let Ok(rel) = p.strip_prefix(base) {
                        v.push(rel.display().to_string());
                    }
                }
            }
        }
        walk(dir, dir, &mut v);
        v.sort();
        v
    }
}

impl Drop for SmallFs {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg(&self.dir).output();
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

/// The flightbench binary of this build.
pub fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_flightbench"))
}

/// Run the binary with `args`; returns (exit code, stdout, stderr).
pub fn flightbench(args: &[&str]) -> (Option<i32>, String, String) {
    let out: Output = bin().args(args).output().expect("running flightbench");
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Stderr shows no panic or backtrace.
pub fn assert_no_panic(what: &str, stderr: &str) {
    assert!(
        !stderr.contains("panicked") && !stderr.contains("RUST_BACKTRACE"),
        "{what}: panicked:\n{stderr}"
    );
}

/// Every file of a directory with its bytes, sorted (to show that a refused command changed
/// nothing, or that two directories are equal).
pub fn snapshot(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut v = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else {
                v.push((p.clone(), std::fs::read(&p).unwrap()));
            }
        }
    }
    v.sort();
    v
}
