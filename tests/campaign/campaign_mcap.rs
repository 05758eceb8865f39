//! Retained runs as MCAP: the worst k runs of a campaign are flown again with the MCAP sink
//! attached (their metrics checked bit for bit against the journal), the files carry the
//! campaign seed and dispersed values, and `campaign rerun --mcap` writes the same telemetry.

use crate::common::campaign as common;

use common::*;
use flightbench::campaign::directory::read_journal;
use flightbench::campaign::retain::run_stem;
use flightbench::campaign::run_campaign;
use flightbench::campaign::runner::{NoProgress, RunOptions};
use flightbench::campaign::McapRetainer;
use flightbench::telemetry::read::read_file;
use std::process::Command;

#[test]
fn worst_runs_are_retained_as_mcap_and_rerun_writes_the_same_telemetry() {
    let c = short_campaign(12);
    let dir = fresh_dir("mcap/campaign");
    let opts = RunOptions::default().threads(2);
    let o = run_campaign(&c, &dir, &opts, &mut NoProgress, &McapRetainer).unwrap();
    assert!(o.complete);
    let records = read_journal(&dir, false).unwrap();
    // The 3 worst runs that flew (a run whose scenario cannot be built has no telemetry).
    let worst = worst_flown(&o.summary, 3);
    let mut mcaps: Vec<String> = std::fs::read_dir(dir.join("mcap"))
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".mcap"))
        .collect();
    mcaps.sort();
    let want: Vec<String> = worst
        .iter()
        .map(|&i| format!("{}.mcap", run_stem(i)))
        .collect();
    assert_eq!(want.len(), 3);
    assert_eq!(mcaps, want, "one MCAP per retained run");
    assert!(
        !std::fs::read_dir(dir.join("mcap"))
            .unwrap()
            .flatten()
            .any(|e| e.file_name().to_string_lossy().contains(".tmp-")),
        "no temporary files left"
    );

    let index = worst[0];
    let retained = dir.join("mcap").join(format!("{}.mcap", run_stem(index)));
    let file = read_file(&retained).unwrap();
    assert!(
        file.decode_all().unwrap() > 1000,
        "every channel of the run"
    );
    let meta: std::collections::BTreeMap<String, String> =
        file.metadata.iter().flat_map(|(_, m)| m.clone()).collect();
    assert_eq!(meta.get("seed").map(String::as_str), Some("20210601"));
    let rec = records.iter().find(|r| r.index == index).unwrap();
    let (t, v) = rec.values[0];
    let dispersion = meta.get("dispersion").unwrap();
    assert!(
        dispersion.contains(&format!("{}={v:?}", t.path())),
        "{dispersion}"
    );

    // campaign rerun DIR --index I --mcap PATH: the same telemetry, bit for bit.
    let again = dir.join("rerun.mcap");
    let rerun = || {
        Command::new(env!("CARGO_BIN_EXE_flightbench"))
            .args(["campaign", "rerun", dir.to_str().unwrap(), "--index"])
            .arg(index.to_string())
            .arg("--mcap")
            .arg(&again)
            .output()
            .unwrap()
    };
    let out = rerun();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{err}");
    assert!(err.contains("bit for bit"), "{err}");
    let a = read_file(&retained).unwrap();
    let b = read_file(&again).unwrap();
    assert_eq!(a.messages.len(), b.messages.len());
    assert!(
        a.messages
            .iter()
            .zip(&b.messages)
            .all(|(x, y)| x.log_time == y.log_time && x.data == y.data),
        "rerun telemetry differs from the retained run's"
    );
    // An existing file is not replaced.
    let out = rerun();
    assert_eq!(out.status.code(), Some(2));
}
