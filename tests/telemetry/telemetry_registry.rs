//! The signal registry against the schemas: the `.proto` files of `schemas/`, compiled as
//! `build.rs` compiles them, hold every registry signal once with the registry's type and
//! nothing else; a copy with one field renamed and one retyped is rejected, naming both. The
//! registry also agrees with the layout the simulation uses (offsets, names, paths, topics).

use flightbench::control::layout;
use flightbench::model::plant::{idx, N_PLANT, STATE_NAMES};
use flightbench::registry::{self, Slot, Topic, N_STATES};
use flightbench::sim::closed_loop::N_CLOSED;
use flightbench::telemetry::schema_check::check_schemas;
use flightbench::telemetry::topics;
use prost_reflect::DescriptorPool;
use std::path::{Path, PathBuf};

const SCHEMA_FILES: [&str; 4] = [
    "flightbench/v1/common.proto",
    "flightbench/v1/plant.proto",
    "flightbench/v1/control.proto",
    "flightbench/v1/metrics.proto",
];

fn compile(root: &Path) -> DescriptorPool {
    let mut c = protox::Compiler::new([root]).expect("include path");
    c.open_files(SCHEMA_FILES).expect("schemas compile");
    c.descriptor_pool()
}

fn schemas_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("schemas")
}

#[test]
fn the_schemas_hold_every_registry_signal_once_with_its_type_and_nothing_else() {
    let pool = compile(&schemas_dir());
    if let Err(problems) = check_schemas(&pool) {
        panic!(
            "schemas disagree with the registry:\n{}",
            problems.join("\n")
        );
    }
    // The descriptor sets embedded in every file are those schemas.
    for &t in Topic::ALL.iter().filter(|t| t.is_ours()) {
        let embedded = DescriptorPool::decode(topics::descriptor_set(t).as_ref()).unwrap();
        let a = embedded.get_message_by_name(t.schema_name()).unwrap();
        let b = pool.get_message_by_name(t.schema_name()).unwrap();
        assert_eq!(a.descriptor_proto(), b.descriptor_proto(), "{}", t.name());
    }
}

/// Fields removed from the schemas because they were another form of logged signals, with
/// their old numbers: both stay reserved, so neither can come back with another meaning.
const REMOVED: [(&str, &str, i32); 8] = [
    ("flightbench.v1.PlantAero", "gravity_force_n", 40),
    ("flightbench.v1.Manifold", "w1_eta_tilde_rad_s", 7),
    ("flightbench.v1.Manifold", "w2_eta_tilde_rad_s2", 8),
    ("flightbench.v1.Manifold", "d1_theta1_tilde_rad_s", 9),
    ("flightbench.v1.Manifold", "d2_theta2_tilde_rad_s2", 10),
    ("flightbench.v1.Manifold", "eta_tilde", 11),
    ("flightbench.v1.Manifold", "theta1_tilde", 12),
    ("flightbench.v1.Manifold", "theta2_tilde", 13),
];

#[test]
fn removed_fields_keep_their_names_and_numbers_reserved() {
    let pool = compile(&schemas_dir());
    for (message, name, number) in REMOVED {
        let msg = pool.get_message_by_name(message).unwrap();
        let proto = msg.descriptor_proto();
        assert!(
            proto.reserved_name.iter().any(|n| n == name),
            "{message}: `{name}` is not reserved"
        );
        // Reserved ranges are [start, end).
        assert!(
            proto
                .reserved_range
                .iter()
                .any(|r| r.start() <= number && number < r.end()),
            "{message}: number {number} of `{name}` is not reserved"
        );
        assert!(msg.get_field_by_name(name).is_none(), "{message}.{name}");
        assert!(
            msg.get_field(number as u32).is_none(),
            "{message} = {number}"
        );
    }
}

#[test]
fn a_renamed_and_a_retyped_field_are_caught() {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("registry_mismatch");
    let v1 = dir.join("flightbench/v1");
    std::fs::create_dir_all(&v1).unwrap();
    for f in SCHEMA_FILES {
        std::fs::copy(schemas_dir().join(f), dir.join(f)).unwrap();
    }
    // The fixture: control.proto with `e1_rad` renamed and `xi2_rad_s` stored as float,
    // made from the schema itself so that it follows every other change of it.
    let control = std::fs::read_to_string(v1.join("control.proto")).unwrap();
    let mismatch = replace_once(
        &control,
        "repeated float e1_rad = 3;",
        "repeated float e1_err_rad = 3;",
    );
    let mismatch = replace_once(
        &mismatch,
        "repeated double xi2_rad_s = 2;",
        "repeated float xi2_rad_s = 2;",
    );
    std::fs::write(v1.join("control.proto"), mismatch).unwrap();
    let problems = check_schemas(&compile(&dir)).expect_err("a wrong schema must be rejected");
    let text = problems.join("\n");
    assert!(
        text.contains("/control/backstepping.e1_rad: in the registry, not in"),
        "{text}"
    );
    assert!(
        text.contains("/control/backstepping.e1_err_rad: field `e1_err_rad`"),
        "{text}"
    );
    assert!(
        text.contains(
            "/control/backstepping.xi2_rad_s: registry says double, the schema has float"
        ),
        "{text}"
    );
    assert_eq!(problems.len(), 3, "{text}");
}

#[test]
fn the_layout_names_paths_and_topics_come_from_the_registry() {
    assert_eq!(N_STATES, N_CLOSED);
    assert_eq!(N_PLANT + layout::N_CTRL, N_STATES);
    assert_eq!(idx::DELTA, Slot::Delta.offset());
    // One name per state, the same in the plant, the controller and the registry.
    let names = registry::state_names();
    assert_eq!(&names[..N_PLANT], &STATE_NAMES[..]);
    assert_eq!(&names[N_PLANT..], &layout::state_names()[..]);
    assert_eq!(STATE_NAMES[idx::H], "altitude_m");
    // The state paths end in the field of the registry's slot.
    let paths = topics::state_vector_paths();
    assert_eq!(paths[idx::H], "/plant/state.altitude_m");
    assert_eq!(paths[idx::DELTA + 3], "/plant/actuators.dyl.position_rad");
    assert_eq!(
        paths[Slot::UcDot.offset() + 6],
        "/plant/actuators.dzr.u_c_dot_rad_s"
    );
    assert_eq!(paths[Slot::PsR.offset()], "/reference.ps_r_rad_s");
    // The file's channels are the topic enum, in order.
    let all = topics::all();
    assert_eq!(all.len(), Topic::ALL.len());
    for (info, t) in all.iter().zip(Topic::ALL) {
        assert_eq!(info.topic, t.name());
        assert_eq!(info.schema_name, t.schema_name());
        assert_eq!(info.every_step, t.every_step());
    }
}

/// `text` with `from` (which must occur exactly once) replaced by `to`.
fn replace_once(text: &str, from: &str, to: &str) -> String {
    assert_eq!(
        text.matches(from).count(),
        1,
        "`{from}` once in control.proto"
    );
    text.replacen(from, to, 1)
}
