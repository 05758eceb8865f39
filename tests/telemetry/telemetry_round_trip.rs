//! Round trip through an MCAP file: a Herbst run is written with every channel, read back with
//! the `mcap` crate (CRC-validated) and decoded with the schemas embedded in the file; every
//! state of the closed-loop vector and a broad set of algebraic signals equal the in-memory
//! values bit for bit (the derived signals the schemas store as `float` equal the in-memory
//! value rounded to single precision, bit for bit), the signals the schemas do not repeat come
//! back from the logged ones as the schemas say, and the file is complete also when the run
//! diverges or is interrupted.

use flightbench::metrics::MomentEffectiveness;
use flightbench::model::atmosphere::G0;
use flightbench::sim::closed_loop::{Frame, N_CLOSED};
use flightbench::sim::runner::{run, RunOptions, RunResult};
use flightbench::sim::scenario::Scenario;
use flightbench::telemetry::convert::{enu_flu_quaternion, time_ns};
use flightbench::telemetry::export::{read_paths, MessagePath};
use flightbench::telemetry::read::{read_file, McapFile};
use flightbench::telemetry::topics::{self, N_STEP_TOPICS};
use flightbench::telemetry::{McapOptions, McapSink, Provenance, RunEnd, WriteSummary};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};

fn out_path(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join("telemetry_round_trip")
        .join(name)
}

struct Logged {
    scenario: Scenario,
    frames: Vec<Frame>,
    result: RunResult,
    summary: WriteSummary,
    file: McapFile,
}

/// Run `name` with `overrides`, logging to a file and recording every frame in memory; `stop_after`
/// interrupts the run after that many samples.
fn logged_run(
    name: &str,
    overrides: &[&str],
    file_name: &str,
    stop_after: Option<usize>,
) -> Logged {
    let overrides: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    let sc = Scenario::load(name, &overrides).expect("scenario");
    let path = out_path(file_name);
    let mut sink = McapSink::create(
        &path,
        true,
        &sc,
        &Provenance::of_scenario(&sc),
        McapOptions::default(),
    )
    .expect("create file");
    let stop = AtomicBool::new(false);
    let mut frames: Vec<Frame> = Vec::with_capacity(6001);
    let mut recorder = |f: &Frame| {
        frames.push(*f);
        if stop_after.is_some_and(|n| frames.len() >= n) {
            stop.store(true, Ordering::Relaxed);
        }
    };
    let result = run(
        &sc,
        &RunOptions::default().stop(&stop),
        &mut [&mut sink, &mut recorder],
    )
    .expect("run");
    let summary = sink.finish_file(&RunEnd::of(&result)).expect("finish");
    let file = read_file(&path).expect("read back");
    Logged {
        scenario: sc,
        frames,
        result,
        summary,
        file,
    }
}

fn paths(texts: &[String]) -> Vec<MessagePath> {
    texts
        .iter()
        .map(|t| MessagePath::parse(t).expect("path parses"))
        .collect()
}

/// Assert that `path` logs `expect(frame)` bit for bit at every sample.
fn assert_series_bit_exact(
    what: &str,
    series: &[(u64, Option<f64>)],
    frames: &[Frame],
    expect: impl Fn(&Frame) -> f64,
) {
    assert_eq!(series.len(), frames.len(), "{what}: one value per sample");
    for (k, ((t, v), f)) in series.iter().zip(frames).enumerate() {
        assert_eq!(*t, time_ns(f.t_s), "{what}: log time of sample {k}");
        let v = v.unwrap_or_else(|| panic!("{what}: no value at sample {k}"));
        let e = expect(f);
        // proto3 writes no field whose value equals zero, so −0.0 reads back as +0.0; every
        // other value must come back bit for bit.
        let zero = v == 0.0 && e == 0.0;
        assert!(
            v.to_bits() == e.to_bits() || zero,
            "{what} at t = {} s (sample {k}): file {v:e}, memory {e:e}",
            f.t_s
        );
    }
}

/// A value rounded to single precision, as a `float` field stores it.
fn single(x: f64) -> f64 {
    f64::from(x as f32)
}

/// The distance between the `f32` nearest `x` and the next one away from zero.
fn f32_spacing(x: f64) -> f64 {
    let f = (x as f32).abs();
    f64::from(f32::from_bits(f.to_bits() + 1)) - f64::from(f)
}

/// The last `/log` message's text and level.
fn last_log(file: &McapFile) -> (String, i32) {
    let last = file.messages.last().expect("messages");
    let log = file.channel_id(topics::LOG).unwrap();
    assert_eq!(last.channel_id, log, "the file ends with a /log record");
    let desc = file.descriptor(log).unwrap();
    let msg = file.decode(&desc, last).unwrap();
    let text = msg
        .get_field_by_name("message")
        .and_then(|v| v.as_str().map(str::to_string))
        .unwrap();
    let level = msg
        .get_field_by_name("level")
        .and_then(|v| v.as_enum_number())
        .unwrap();
    (text, level)
}

#[test]
fn herbst_run_round_trips_bit_for_bit() {
    let run = logged_run("herbst-case1", &[], "herbst-case1.mcap", None);
    let (frames, file, sc) = (&run.frames, &run.file, &run.scenario);
    let samples = frames.len() as u64;
    assert!(run.result.is_ok(), "{}", run.result.status);
    assert_eq!(run.result.steps, 6000);
    assert_eq!(samples, 6001, "t = 0 and after each of the 6000 steps");
    assert_eq!(run.summary.samples, samples);

    // Counts: every per-step topic holds one message per sample.
    let s = &file.statistics;
    assert_eq!(s.message_count, run.summary.message_count);
    let all = topics::all();
    assert_eq!(all.iter().filter(|t| t.every_step).count(), N_STEP_TOPICS);
    let mut per_step_total = 0;
    for t in &all {
        let id = file.channel_id(t.topic).expect("topic in file");
        let n = s.channel_message_counts.get(&id).copied().unwrap_or(0);
        if t.every_step {
            assert_eq!(n, samples, "{} messages", t.topic);
            per_step_total += n;
        } else {
            assert!(n > 0, "{} has messages", t.topic);
        }
        let schema = &file.schemas[&file.channels[&id].schema_id];
        assert_eq!(schema.name, t.schema_name);
        assert_eq!(schema.encoding, "protobuf");
        assert_eq!(file.channels[&id].message_encoding, "protobuf");
        // A complete descriptor set (all imports resolve) without source info.
        let pool = prost_reflect::DescriptorPool::decode(schema.data.as_slice()).unwrap();
        assert!(pool.get_message_by_name(&schema.name).is_some());
        for fd in pool.file_descriptor_protos() {
            assert!(fd.source_code_info.is_none(), "{}: source info", fd.name());
        }
    }
    assert_eq!(per_step_total, samples * N_STEP_TOPICS as u64);
    assert_eq!(file.decode_all().unwrap(), s.message_count);

    // Time: log_time = publish_time = simulation time in ns; end at 30 s.
    for m in &file.messages {
        assert_eq!(m.log_time, m.publish_time);
    }
    assert_eq!(s.message_start_time, 0);
    assert_eq!(s.message_end_time, 30_000_000_000);

    // Chunks: zstd, indexed.
    assert!(!file.chunk_indexes.is_empty());
    assert!(file.chunk_indexes.iter().all(|c| c.compression == "zstd"));
    assert!(file.message_index_count > 0);
    // The size target of the lean record (every channel, every step, states in double, derived
    // signals in float, zstd level 1 with a 4-byte minimum match: 8.88 MB; README, Telemetry).
    assert!(
        file.file_size <= 9_000_000,
        "file of the 30 s Herbst run: {} bytes",
        file.file_size
    );

    // Every state of the closed-loop vector, bit for bit.
    let state_paths = topics::state_vector_paths();
    assert_eq!(state_paths.len(), N_CLOSED);
    let series = read_paths(file, &paths(&state_paths)).unwrap();
    for (i, (p, sr)) in state_paths.iter().zip(&series).enumerate() {
        assert_series_bit_exact(&format!("state {i} `{p}`"), sr, frames, |f| f.state[i]);
    }

    // Algebraic signals of plant and controller, bit for bit.
    let af = sc.airframe.clone();
    let truth = sc.spec.uncertainty;
    let moments = move |f: &Frame, u: &[f64; 7]| {
        MomentEffectiveness::new(
            &af,
            f.plant.qs_n,
            f.scheduled.thrust_n,
            &f.plant.aero.control,
        )
        .moments(u)
    };
    type Get = Box<dyn Fn(&Frame) -> f64>;
    let m2 = moments.clone();
    let checks: Vec<(&str, Get)> = vec![
        (
            "/plant/state.alpha_deg",
            Box::new(|f| f.plant_state.alpha.to_degrees()),
        ),
        (
            "/plant/state.ps_deg_s",
            Box::new(|f| f.plant.omega_s[0].to_degrees()),
        ),
        (
            "/plant/state.rs_dot_rad_s2",
            Box::new(|f| f.plant.omega_s_dot[2]),
        ),
        ("/plant/state.mach", Box::new(|f| f.plant.mach)),
        ("/plant/state.qbar_pa", Box::new(|f| f.plant.qbar)),
        (
            "/plant/state.load_factor",
            Box::new(|f| f.plant.load_factor),
        ),
        (
            "/plant/state.gamma_deg",
            Box::new(|f| f.plant.gamma.to_degrees()),
        ),
        (
            "/plant/state.chi_deg",
            Box::new(|f| f.plant.chi.to_degrees()),
        ),
        ("/plant/aero.cm", Box::new(|f| f.plant.coeffs[4])),
        ("/plant/aero.cz_bar", Box::new(|f| f.plant.aero.bar.cz)),
        (
            "/plant/aero.cl_da_per_rad",
            Box::new(|f| f.plant.aero.control.cl_da),
        ),
        (
            "/plant/aero.true_eta_dot_per_s[3]",
            Box::new(|f| f.plant.dx.eta[3]),
        ),
        (
            "/plant/aero.true_theta2[1]",
            Box::new(move |_| truth.theta2()[1]),
        ),
        (
            "/plant/actuators.de.u_d_rad",
            Box::new(|f| f.control.u_d[1]),
        ),
        (
            "/plant/actuators.dyl.rate_deg_s",
            Box::new(|f| f.plant.dx.delta[3].to_degrees()),
        ),
        (
            "/plant/propulsion.thrust_per_engine_n",
            Box::new(|f| f.scheduled.thrust_n),
        ),
        (
            "/plant/propulsion.thrust_moment_nm[2]",
            Box::new(|f| f.plant.thrust_moment[2]),
        ),
        (
            "/reference.alpha_cmd_deg",
            Box::new(|f| f.scheduled.commands.alpha_d.to_degrees()),
        ),
        (
            "/reference.ps_cmd_deg_s",
            Box::new(|f| f.scheduled.commands.ps_d.to_degrees()),
        ),
        (
            "/reference.omega_bar_d_rad_s[1]",
            Box::new(|f| f.control.omega_bar_d[1]),
        ),
        ("/control/observer.z1_rad[0]", Box::new(|f| f.control.z1[0])),
        (
            "/control/observer.z2_rad_s[2]",
            Box::new(|f| f.control.z2[2]),
        ),
        (
            "/control/observer.eta_hat[3]",
            Box::new(|f| f.control.eta_hat[3]),
        ),
        (
            "/control/observer.eta_hat_used[4]",
            Box::new(|f| f.control.eta_hat_used[4]),
        ),
        (
            "/control/estimator.theta1_hat[2]",
            Box::new(|f| f.control.theta1_hat[2]),
        ),
        (
            "/control/estimator.theta2_hat[1]",
            Box::new(|f| f.control.theta2_hat[1]),
        ),
        (
            "/control/backstepping.e1_rad[0]",
            Box::new(|f| f.control.e1[0]),
        ),
        (
            "/control/backstepping.e2_rad_s[1]",
            Box::new(|f| f.control.e2[1]),
        ),
        (
            "/control/backstepping.eps2_rad_s[2]",
            Box::new(|f| f.control.eps2[2]),
        ),
        (
            "/control/backstepping.v_rad_s2[1]",
            Box::new(|f| f.control.v[1]),
        ),
        (
            "/control/backstepping.surface_weight",
            Box::new(|f| f.control.w_s),
        ),
        (
            "/control/backstepping.f2[0]",
            Box::new(|f| f.control.model.f2[0]),
        ),
        (
            "/control/backstepping.mc_nm",
            Box::new(move |f| moments(f, &f.control.u_c)[1]),
        ),
        (
            "/control/backstepping.moment_ud_nm[2]",
            Box::new(move |f| m2(f, &f.control.u_d)[2]),
        ),
        (
            "/control/manifold.r_d2_deg_s2",
            Box::new(|f| f.manifold.r_d2.to_degrees()),
        ),
        (
            "/control/manifold.r_w1_deg_s",
            Box::new(|f| f.manifold.r_w1.to_degrees()),
        ),
        ("/tf.translation.x", Box::new(|f| f.plant_state.east)),
        ("/tf.translation.z", Box::new(|f| f.plant_state.h)),
        (
            "/tf.rotation.w",
            Box::new(|f| enu_flu_quaternion(&f.plant_state.quat)[0]),
        ),
    ];
    let texts: Vec<String> = checks.iter().map(|(p, _)| p.to_string()).collect();
    let series = read_paths(file, &paths(&texts)).unwrap();
    // Every signal above is stored as `float` except the scenario's truth (a constant, double)
    // and the /tf pose (Foxglove's doubles, rounded to single precision).
    for ((p, get), sr) in checks.iter().zip(&series) {
        if p.starts_with("/plant/aero.true_theta") {
            assert_series_bit_exact(p, sr, frames, get);
        } else {
            assert_series_bit_exact(p, sr, frames, |f| single(get(f)));
        }
    }

    // Signals that are other forms of logged ones are not logged (control.proto, `Manifold`;
    // plant.proto, `PlantAero`) and come back from the file as the schemas say.
    // The estimation errors: the logged estimate minus the logged truth, exact up to the
    // estimate's storage as `float`.
    let pairs = [
        (
            "/control/observer.eta_hat_used[3]",
            "/plant/aero.true_eta[3]",
        ),
        (
            "/control/estimator.theta1_hat[0]",
            "/plant/aero.true_theta1[0]",
        ),
        (
            "/control/estimator.theta2_hat[1]",
            "/plant/aero.true_theta2[1]",
        ),
    ];
    let tilde: [fn(&Frame) -> f64; 3] = [
        |f| f.manifold.eta_tilde[3],
        |f| f.manifold.theta1_tilde[0],
        |f| f.manifold.theta2_tilde[1],
    ];
    for ((hat_path, truth_path), tilde) in pairs.into_iter().zip(tilde) {
        let s = read_paths(file, &paths(&[hat_path.into(), truth_path.into()])).unwrap();
        assert_eq!(s[0].len(), frames.len());
        assert_eq!(s[1].len(), frames.len());
        for (k, f) in frames.iter().enumerate() {
            let (hat, truth) = (s[0][k].1.unwrap(), s[1][k].1.unwrap());
            let (from_file, memory) = (hat - truth, tilde(f));
            // One f32 spacing of the estimate covers its rounding on storage, the f64 terms
            // the rounding of both subtractions.
            let allowed = (f32_spacing(hat) + 4.0 * f64::EPSILON * (hat.abs() + truth.abs()))
                .max(f64::MIN_POSITIVE);
            assert!(
                (from_file - memory).abs() <= allowed,
                "{hat_path} - {truth_path} at sample {k}: {from_file:e}, memory {memory:e}"
            );
        }
    }
    // The gravity force: m g0 times the direction cosines of the logged quaternion, m from the
    // airframe attachment; bit for bit (the same expression on the same doubles).
    let airframe_toml = file
        .attachments
        .iter()
        .find(|a| a.name == "airframe.toml")
        .unwrap();
    let airframe: toml::Table =
        toml::from_str(std::str::from_utf8(&airframe_toml.data).unwrap()).unwrap();
    let mass = airframe["mass"]["mass_kg"].as_float().unwrap() * sc.spec.plant.mass_scale;
    let quat = read_paths(
        file,
        &paths(&["q0", "q1", "q2", "q3"].map(|q| format!("/plant/state.{q}"))),
    )
    .unwrap();
    for (k, f) in frames.iter().enumerate() {
        let [q0, q1, q2, q3] = std::array::from_fn(|i| quat[i][k].1.unwrap());
        let from_file = [
            mass * G0 * (2.0 * (q1 * q3 - q0 * q2)),
            mass * G0 * (2.0 * (q2 * q3 + q0 * q1)),
            mass * G0 * (q0 * q0 - q1 * q1 - q2 * q2 + q3 * q3),
        ];
        for (i, v) in from_file.into_iter().enumerate() {
            let memory = f.plant.gravity_force[i];
            assert_eq!(
                v.to_bits(),
                memory.to_bits(),
                "gravity force [{i}] at sample {k}: {v:e}, memory {memory:e}"
            );
        }
    }

    // The running metrics end at the run's reported metrics.
    let ends = read_paths(
        file,
        &paths(&[
            "/metrics.rmse_deg".into(),
            "/metrics.ec_j".into(),
            "/metrics.samples".into(),
            "/metrics.dyl.episodes".into(),
        ]),
    )
    .unwrap();
    let last = |j: usize| ends[j].last().unwrap().1.unwrap();
    let m = &run.result.metrics;
    assert_eq!(last(0).to_bits(), single(m.rmse_deg).to_bits());
    assert_eq!(last(1).to_bits(), single(m.ec_j).to_bits());
    assert_eq!(last(2), samples as f64);
    assert_eq!(last(3), m.actuators.entries()[3].1.sat_episodes as f64);

    // Provenance and attachments.
    let prov = Provenance::of_scenario(sc);
    let (name, meta) = &file.metadata[0];
    assert_eq!(name, "flightbench.provenance");
    assert_eq!(meta["scenario"], "herbst-case1");
    assert_eq!(meta["config_sha256"], prov.config_hash());
    assert_eq!(meta["crate_version"], env!("CARGO_PKG_VERSION"));
    assert!(
        meta["controller"].starts_with("ncea"),
        "{}",
        meta["controller"]
    );
    let scenario_toml = file
        .attachments
        .iter()
        .find(|a| a.name == "scenario.toml")
        .unwrap();
    assert_eq!(scenario_toml.data, sc.resolved_toml.as_bytes());
    assert!(file.attachments.iter().any(|a| a.name == "airframe.toml"));

    // The file ends with a foxglove.Log record saying how the run ended.
    let (text, level) = last_log(file);
    assert!(text.starts_with("run completed"), "{text}");
    assert_eq!(level, 2, "INFO");
}

#[test]
fn a_diverging_run_leaves_a_complete_file_that_says_why() {
    let run = logged_run(
        "herbst-case1",
        &["controller.gamma1=1e6"],
        "diverged.mcap",
        None,
    );
    let d = run.result.divergence.as_ref().expect("must diverge");
    // Complete and indexed: read_file checks footer, statistics and chunk indexes.
    let file = &run.file;
    assert!(!file.chunk_indexes.is_empty());
    assert_eq!(file.decode_all().unwrap(), file.statistics.message_count);
    let (text, level) = last_log(file);
    assert!(text.contains("diverged at t = "), "{text}");
    assert!(text.contains(&format!("{:.3}", d.t_s)), "{text} vs {d}");
    assert_eq!(level, 4, "ERROR");
    // Every sample up to the divergence is there.
    let n = file
        .statistics
        .channel_message_counts
        .get(&file.channel_id(topics::PLANT_STATE).unwrap())
        .copied()
        .unwrap();
    assert_eq!(n, run.frames.len() as u64);
}

#[test]
fn an_interrupted_run_leaves_a_complete_file_that_says_why() {
    let run = logged_run("herbst-case1", &[], "interrupted.mcap", Some(400));
    assert!(run.result.interrupted);
    let file = &run.file;
    assert_eq!(file.decode_all().unwrap(), file.statistics.message_count);
    let (text, level) = last_log(file);
    assert!(text.contains("interrupted at t = "), "{text}");
    assert_eq!(level, 3, "WARNING");
    let n = file
        .statistics
        .channel_message_counts
        .get(&file.channel_id(topics::PLANT_STATE).unwrap())
        .copied()
        .unwrap();
    assert_eq!(n, 400);
    assert_eq!(run.summary.samples, 400);
}

#[test]
fn saturation_and_blend_out_events_are_logged() {
    // herbst-saturation: the yaw nozzles sit at their ±20° limit for a while; the Herbst
    // manoeuvre pitches above 55°, where the surfaces are blended out.
    let sc = Scenario::load("herbst-saturation", &[]).unwrap();
    let mut sink = McapSink::new(
        std::io::Cursor::new(Vec::new()),
        &sc,
        &Provenance::of_scenario(&sc),
        McapOptions::default(),
    )
    .unwrap();
    let result = run(&sc, &RunOptions::default(), &mut [&mut sink]).unwrap();
    let (_, out) = sink.finish_into_inner(&RunEnd::of(&result)).unwrap();
    let file = flightbench::telemetry::read::read_bytes(
        std::path::Path::new("herbst-saturation.mcap"),
        &out.into_inner(),
    )
    .unwrap();
    let log = file.channel_id(topics::LOG).unwrap();
    let desc = file.descriptor(log).unwrap();
    let texts: Vec<String> = file
        .messages_on(log)
        .map(|m| {
            file.decode(&desc, m)
                .unwrap()
                .get_field_by_name("message")
                .and_then(|v| v.as_str().map(str::to_string))
                .unwrap()
        })
        .collect();
    let has = |s: &str| texts.iter().any(|t| t.contains(s));
    assert!(has("saturation start: dyl"), "{texts:#?}");
    assert!(has("saturation end: dyl"), "{texts:#?}");
    assert!(has("surfaces blended out"), "{texts:#?}");
    assert!(has("manifold reached"), "{texts:#?}");
    let n_sat = result.metrics.actuators.entries()[3].1.sat_episodes as usize;
    let starts = texts
        .iter()
        .filter(|t| t.starts_with("saturation start: dyl"))
        .count();
    assert_eq!(
        starts, n_sat,
        "one start event per saturation episode of dyl"
    );
}

#[test]
fn an_existing_file_is_kept_unless_forced() {
    let sc = Scenario::load("herbst-case1", &[]).unwrap();
    let path = out_path("exists/kept.mcap");
    let _ = std::fs::remove_file(&path);
    std::fs::create_dir_all(path.parent().unwrap()).unwrap();
    std::fs::write(&path, b"precious").unwrap();
    let prov = Provenance::of_scenario(&sc);
    let e = McapSink::create(&path, false, &sc, &prov, McapOptions::default())
        .err()
        .expect("refuses");
    assert!(e.to_string().contains("--force"), "{e}");
    assert_eq!(std::fs::read(&path).unwrap(), b"precious");
    let sink = McapSink::create(&path, true, &sc, &prov, McapOptions::default()).unwrap();
    sink.finish_file(&RunEnd::Failed("nothing run".into()))
        .unwrap();
    let file = read_file(&path).unwrap();
    let (text, _) = last_log(&file);
    assert_eq!(text, "run failed: nothing run");
}

#[test]
fn the_foxglove_layout_names_only_paths_that_exist_in_a_run() {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/schemas/flightbench.layout.json"
    ))
    .unwrap();
    let layout: serde_json::Value = serde_json::from_str(&text).unwrap();
    let sc = Scenario::load("herbst-case1", &["duration_s=0.05".into()]).unwrap();
    let mut sink = McapSink::new(
        std::io::Cursor::new(Vec::new()),
        &sc,
        &Provenance::of_scenario(&sc),
        McapOptions::default(),
    )
    .unwrap();
    let result = run(&sc, &RunOptions::default(), &mut [&mut sink]).unwrap();
    let (_, out) = sink.finish_into_inner(&RunEnd::of(&result)).unwrap();
    let file = flightbench::telemetry::read::read_bytes(
        std::path::Path::new("short.mcap"),
        &out.into_inner(),
    )
    .unwrap();
    let panels = layout["configById"].as_object().unwrap();
    let mut n = 0;
    for (id, cfg) in panels {
        if let Some(paths) = cfg["paths"].as_array() {
            for p in paths {
                let path = MessagePath::parse(p["value"].as_str().unwrap()).unwrap();
                let series = flightbench::telemetry::export::read_path(&file, &path)
                    .unwrap_or_else(|e| panic!("{id}: {e}"));
                assert!(
                    series.iter().all(|(_, v)| v.is_some()),
                    "{id}: {}",
                    path.text
                );
                n += 1;
            }
        }
    }
    assert!(
        n >= 30,
        "plots of tracking, inputs with limits, eta, manifold, theta"
    );
    assert!(panels.keys().any(|k| k.starts_with("3D!")), "3D panel");
    assert_eq!(panels["3D!aircraft"]["followTf"], "aircraft");
    // Every panel of the mosaic has a configuration.
    fn leaves<'a>(v: &'a serde_json::Value, out: &mut Vec<&'a str>) {
        match v {
            serde_json::Value::String(s) => out.push(s),
            serde_json::Value::Object(o) => {
                leaves(&o["first"], out);
                leaves(&o["second"], out);
            }
            _ => panic!("bad mosaic node {v}"),
        }
    }
    let mut ids = Vec::new();
    leaves(&layout["layout"], &mut ids);
    ids.sort_unstable();
    let mut keys: Vec<&str> = panels.keys().map(String::as_str).collect();
    keys.sort_unstable();
    assert_eq!(ids, keys);
}

/// Run `name` with `overrides` once, logging to memory at every step and at every `every`-th
/// step side by side; returns both files and the frames.
fn full_and_decimated(
    name: &str,
    overrides: &[&str],
    every: u64,
) -> (McapFile, McapFile, Vec<Frame>) {
    use std::io::Cursor;
    let overrides: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    let sc = Scenario::load(name, &overrides).expect("scenario");
    let prov = Provenance::of_scenario(&sc);
    let sink = |log_every_steps| {
        let options = McapOptions::default().with_log_every_steps(log_every_steps);
        McapSink::new(Cursor::new(Vec::new()), &sc, &prov, options).expect("sink")
    };
    let (mut full, mut decimated) = (sink(1), sink(every));
    let mut frames = Vec::new();
    let mut recorder = |f: &Frame| frames.push(*f);
    let result = run(
        &sc,
        &RunOptions::default(),
        &mut [&mut full, &mut decimated, &mut recorder],
    )
    .expect("run");
    let end = RunEnd::of(&result);
    let read = |s: McapSink<Cursor<Vec<u8>>>, what: &str| {
        let (_, out) = s.finish_into_inner(&end).expect("finish");
        flightbench::telemetry::read::read_bytes(std::path::Path::new(what), &out.into_inner())
            .expect("read back")
    };
    (read(full, "full"), read(decimated, "decimated"), frames)
}

#[test]
fn a_decimated_log_holds_the_full_logs_messages_at_every_kth_step_and_the_last() {
    let every = 7;
    let (full, dec, frames) = full_and_decimated("herbst-case1", &[], every);
    let n = frames.len() as u64;
    assert_eq!(n, 6001);
    // k = 0, 7, …, 5999 and the last sample 6000, written when the run ends.
    let kept: Vec<u64> = (0..n).filter(|k| k % every == 0 || *k == n - 1).collect();
    assert_eq!(kept.len(), 858 + 1);
    for t in topics::all().iter().take(N_STEP_TOPICS) {
        let (cf, cd) = (
            full.channel_id(t.topic).unwrap(),
            dec.channel_id(t.topic).unwrap(),
        );
        let all: Vec<_> = full.messages_on(cf).collect();
        let some: Vec<_> = dec.messages_on(cd).collect();
        assert_eq!(all.len() as u64, n, "{}", t.topic);
        assert_eq!(some.len(), kept.len(), "{}", t.topic);
        for (m, &k) in some.iter().zip(&kept) {
            let f = all[k as usize];
            assert_eq!(m.log_time, f.log_time, "{} sample {k}", t.topic);
            // Bit for bit the same message, /metrics included: the running metrics are
            // computed at every step whatever is logged.
            assert_eq!(m.data, f.data, "{} sample {k}", t.topic);
        }
    }
    // The events are those of the full-rate run; only the closing line counts other samples.
    let logs = |f: &McapFile| -> Vec<(u64, Vec<u8>)> {
        let id = f.channel_id(topics::LOG).unwrap();
        f.messages_on(id)
            .map(|m| (m.log_time, m.data.clone()))
            .collect()
    };
    let (lf, ld) = (logs(&full), logs(&dec));
    assert!(lf.len() > 3, "events expected in Herbst case 1");
    assert_eq!(lf.len(), ld.len());
    assert_eq!(lf[..lf.len() - 1], ld[..ld.len() - 1]);
    let (text, _) = last_log(&dec);
    assert_eq!(text, format!("run completed: {} samples", kept.len()));
    // The rate is recorded in the provenance; a full-rate file has no such key.
    let key = flightbench::telemetry::provenance::LOG_EVERY_STEPS_KEY;
    let md = |f: &McapFile| f.metadata[0].1.get(key).cloned();
    assert_eq!(md(&dec).as_deref(), Some("7"));
    assert_eq!(md(&full), None);
    assert_eq!(dec.decode_all().unwrap(), dec.statistics.message_count);
}

#[test]
fn a_decimated_log_of_a_diverging_run_ends_with_the_last_sample() {
    let (full, dec, frames) = full_and_decimated("herbst-case1", &["controller.gamma1=1e6"], 50);
    let last = time_ns(frames.last().unwrap().t_s);
    for f in [&full, &dec] {
        let id = f.channel_id(topics::PLANT_STATE).unwrap();
        assert_eq!(f.messages_on(id).last().unwrap().log_time, last);
        let (text, level) = last_log(f);
        assert!(text.contains("diverged at t = "), "{text}");
        assert_eq!(level, 4, "ERROR");
    }
    assert!(
        frames.len() % 50 != 1,
        "the last sample must be off the 50-step grid here"
    );
}

#[test]
fn a_zero_log_rate_is_refused() {
    let sc = Scenario::load("herbst-case1", &[]).unwrap();
    let options = McapOptions::default().with_log_every_steps(0);
    let e = McapSink::new(
        std::io::Cursor::new(Vec::new()),
        &sc,
        &Provenance::of_scenario(&sc),
        options,
    )
    .err()
    .expect("refused");
    assert!(e.to_string().contains("`log_every_steps` = 0"), "{e}");
}

/// Compressing on a second thread (`run --mcap`) writes the very bytes that compressing on the
/// simulating thread writes (campaigns), whole file and summary included, also for a run that
/// diverges, with small chunks (many hand-overs, buffers reused) and without compression.
#[test]
fn chunks_compressed_on_a_second_thread_are_the_same_bytes() {
    use std::io::Cursor;
    for (name, overrides, chunk_size, compress) in [
        ("herbst-case1", vec![], 512 << 10, true),
        (
            "herbst-case1",
            vec!["controller.gamma1=1e6".to_string()],
            512 << 10,
            true,
        ),
        ("aoa-ncea", vec!["duration_s=3".to_string()], 4 << 10, true),
        (
            "aoa-ncea",
            vec!["duration_s=3".to_string()],
            64 << 10,
            false,
        ),
    ] {
        let sc = Scenario::load(name, &overrides).expect("scenario");
        let prov = Provenance::of_scenario(&sc);
        let options = McapOptions::default()
            .with_chunk_size(chunk_size)
            .with_compress(compress);
        assert!(
            options.compression_thread,
            "the default compresses on a second thread"
        );
        let write = |options: McapOptions| {
            let mut sink = McapSink::new(Cursor::new(Vec::new()), &sc, &prov, options).unwrap();
            let r = run(&sc, &RunOptions::default(), &mut [&mut sink]).expect("run");
            let (summary, out) = sink.finish_into_inner(&RunEnd::of(&r)).unwrap();
            (r, summary, out.into_inner())
        };
        let (r1, s1, a) = write(options);
        let (r2, s2, b) = write(options.single_threaded());
        assert_eq!(
            r1.divergence.is_some(),
            overrides.len() == 1 && name == "herbst-case1",
            "{name} {overrides:?}"
        );
        assert_eq!(r1.steps, r2.steps, "{name}");
        assert_eq!(s1, s2, "{name}");
        assert!(s1.samples > 10, "{name}: {} samples", s1.samples);
        assert!(a == b, "{name} {overrides:?}: the files differ");
        let p = out_path("second-thread.mcap");
        std::fs::write(&p, &a).unwrap();
        let f = read_file(&p).expect("read back");
        assert_eq!(f.statistics.message_count, s1.message_count, "{name}");
        assert_eq!(f.chunk_indexes.len() as u32, s1.chunk_count, "{name}");
        assert_eq!(f.decode_all().unwrap(), s1.message_count, "{name}");
        if chunk_size == 4 << 10 {
            assert!(s1.chunk_count > 100, "{name}: {} chunks", s1.chunk_count);
        }
    }
}

/// A second sink added to the writer receives every message of the file — same topics, log
/// times and encoded bytes, in the file's order (one set of channels, two sinks).
#[test]
fn a_channel_sink_receives_the_files_messages() {
    use flightbench::telemetry::topics::Topic;
    use flightbench::telemetry::{ChannelSink, TelemetryError};
    use std::sync::{Arc, Mutex};
    type Seen = Arc<Mutex<Vec<(Topic, u64, Vec<u8>)>>>;
    struct Collect(Seen);
    impl ChannelSink for Collect {
        fn message(&mut self, topic: Topic, ns: u64, data: &[u8]) -> Result<(), TelemetryError> {
            self.0.lock().unwrap().push((topic, ns, data.to_vec()));
            Ok(())
        }
    }
    let sc = Scenario::load("aoa-ncea", &[]).unwrap();
    let path = out_path("two-sinks.mcap");
    let seen: Seen = Arc::default();
    let mut sink = McapSink::create(
        &path,
        true,
        &sc,
        &Provenance::of_scenario(&sc),
        McapOptions::default(),
    )
    .unwrap();
    sink.add_channel_sink(Box::new(Collect(seen.clone())))
        .unwrap();
    let result = run(&sc, &RunOptions::default(), &mut [&mut sink]).unwrap();
    sink.finish_file(&RunEnd::of(&result)).unwrap();
    let file = read_file(&path).unwrap();
    let seen = seen.lock().unwrap();
    // Every message of the file, the aircraft scene written before the sink was added
    // included (it is sent to the sink when it is added).
    let from_file: Vec<(String, u64, &[u8])> = file
        .messages
        .iter()
        .map(|m| {
            let topic = file.channels[&m.channel_id].topic.clone();
            (topic, m.log_time, m.data.as_slice())
        })
        .collect();
    assert!(from_file.len() > 1000);
    assert_eq!(seen.len(), from_file.len());
    for ((t, ns, bytes), (ft, fns, fbytes)) in seen.iter().zip(&from_file) {
        assert_eq!((t.name(), *ns), (ft.as_str(), *fns));
        assert!(bytes.as_slice() == *fbytes, "{ft} at {fns} ns");
    }
}
