//! Build script: compiles the telemetry schemas in the workspace's `schemas/` with the pure-Rust protobuf
//! compiler `protox` (no `protoc` binary needed), generates the Rust types with `prost-build`,
//! writes one binary FileDescriptorSet per message (its file and all imports, no source info)
//! for the MCAP schema records, and records the git revision when one is known.

use prost::Message as _;
use prost_types::{FileDescriptorProto, FileDescriptorSet};
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

const SCHEMA_FILES: [&str; 4] = [
    "flightbench/v1/common.proto",
    "flightbench/v1/plant.proto",
    "flightbench/v1/control.proto",
    "flightbench/v1/metrics.proto",
];

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out_dir = PathBuf::from(std::env::var("OUT_DIR")?);
    // The schemas live at the top of the workspace, beside the goldens that use them.
    let schemas = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR")?).join("../../schemas");
    println!("cargo:rerun-if-changed={}", schemas.display());
    let mut compiler = protox::Compiler::new([&schemas])?;
    compiler.include_imports(true);
    compiler.include_source_info(false);
    compiler.open_files(SCHEMA_FILES)?;
    let fds = compiler.file_descriptor_set();
    write_message_descriptor_sets(&fds, &out_dir)?;
    prost_build::Config::new()
        .out_dir(&out_dir)
        .compile_fds(fds)?;
    println!(
        "cargo:rustc-env=FLIGHTBENCH_GIT_REVISION={}",
        git_revision()
    );
    Ok(())
}

/// For every message `pkg.Name` of the schema files, write `pkg.Name.fds`: a FileDescriptorSet
/// with the message's file and its transitive imports, dependencies first.
fn write_message_descriptor_sets(
    fds: &FileDescriptorSet,
    out_dir: &Path,
) -> Result<(), Box<dyn std::error::Error>> {
    let by_name: BTreeMap<&str, &FileDescriptorProto> =
        fds.file.iter().map(|f| (f.name(), f)).collect();
    for file in &fds.file {
        let mut ordered = Vec::new();
        let mut seen = BTreeSet::new();
        collect_deps(file.name(), &by_name, &mut seen, &mut ordered)?;
        let mut set = FileDescriptorSet::default();
        for name in ordered {
            let mut f = by_name[name].clone();
            f.source_code_info = None;
            set.file.push(f);
        }
        let bytes = set.encode_to_vec();
        for msg in &file.message_type {
            let full = format!("{}.{}", file.package(), msg.name());
            std::fs::write(out_dir.join(format!("{full}.fds")), &bytes)?;
        }
    }
    Ok(())
}

fn collect_deps<'a>(
    name: &'a str,
    by_name: &BTreeMap<&'a str, &'a FileDescriptorProto>,
    seen: &mut BTreeSet<&'a str>,
    ordered: &mut Vec<&'a str>,
) -> Result<(), Box<dyn std::error::Error>> {
    if !seen.insert(name) {
        return Ok(());
    }
    let file = by_name
        .get(name)
        .ok_or_else(|| format!("schema import `{name}` not found"))?;
    for dep in &file.dependency {
        collect_deps(dep, by_name, seen, ordered)?;
    }
    ordered.push(name);
    Ok(())
}

/// `git rev-parse HEAD` when the source is a git checkout and git is installed, else
/// `"unknown"`; never fails the build.
fn git_revision() -> String {
    println!("cargo:rerun-if-env-changed=FLIGHTBENCH_GIT_REVISION");
    if let Ok(v) = std::env::var("FLIGHTBENCH_GIT_REVISION") {
        if !v.is_empty() {
            return v;
        }
    }
    // Re-run when HEAD moves (a missing path would re-run every build, so watch only files
    // that exist).
    let git = Path::new("../../.git");
    let head = git.join("HEAD");
    if head.is_file() {
        println!("cargo:rerun-if-changed={}", head.display());
        if let Ok(text) = std::fs::read_to_string(&head) {
            if let Some(r) = text.trim().strip_prefix("ref: ") {
                let ref_path = git.join(r);
                if ref_path.is_file() {
                    println!("cargo:rerun-if-changed={}", ref_path.display());
                }
            }
        }
    }
    std::process::Command::new("git")
        .args(["rev-parse", "HEAD"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .and_then(|o| String::from_utf8(o.stdout).ok())
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
        .unwrap_or_else(|| String::from("unknown"))
}
