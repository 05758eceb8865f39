//! The schemas held to the signal registry: every registry signal is a field of its topic's
//! message with the right type, and every field of those messages is in the registry
//! (`tests/telemetry_registry.rs`, with a deliberately wrong schema that it rejects). The
//! registry itself is the core's ([`flightbench_core::registry`]); this half needs the
//! protobuf descriptors and so lives with the telemetry.

use flightbench_core::registry::{signals_of, Precision, Signal, Topic, ACTUATORS};
use prost_reflect::{DescriptorPool, FieldDescriptor, Kind, MessageDescriptor};

/// Check the schemas in `pool` against the registry: for every topic of ours, every registry
/// signal is a field of the topic's message with the registry's type and shape, and every
/// field of the message is a registry signal. Returns every disagreement, each naming the
/// message path and what differs.
pub fn check_schemas(pool: &DescriptorPool) -> Result<(), Vec<String>> {
    let mut problems = Vec::new();
    for &topic in Topic::ALL.iter().filter(|t| t.is_ours()) {
        let Some(msg) = pool.get_message_by_name(topic.schema_name()) else {
            problems.push(format!(
                "{}: message `{}` not in the schemas",
                topic.name(),
                topic.schema_name()
            ));
            continue;
        };
        // Leaf fields of the message, with per-actuator sub-messages folded to `{a}.field`.
        let mut leaves: Vec<(String, FieldDescriptor)> = Vec::new();
        collect_leaves(topic, &msg, &mut leaves, &mut problems);
        let expected: Vec<&Signal> = signals_of(topic).collect();
        for s in &expected {
            let matching: Vec<&FieldDescriptor> = leaves
                .iter()
                .filter(|(p, _)| p == s.field)
                .map(|(_, f)| f)
                .collect();
            let path = format!("{}.{}", topic.name(), s.field);
            match matching.as_slice() {
                [] => problems.push(format!(
                    "{path}: in the registry, not in `{}`",
                    msg.full_name()
                )),
                [f] => {
                    if let Some(why) = type_mismatch(s, f) {
                        problems.push(format!("{path}: {why}"));
                    }
                }
                _ => problems.push(format!("{path}: appears {} times", matching.len())),
            }
        }
        for (p, f) in &leaves {
            let n = expected.iter().filter(|s| s.field == p.as_str()).count();
            if n == 0 {
                problems.push(format!(
                    "{}.{p}: field `{}` of `{}` is not in the registry",
                    topic.name(),
                    f.name(),
                    f.parent_message().full_name()
                ));
            } else if n > 1 {
                problems.push(format!("{}.{p}: {n} registry entries", topic.name()));
            }
        }
    }
    if problems.is_empty() {
        Ok(())
    } else {
        Err(problems)
    }
}

fn collect_leaves(
    topic: Topic,
    msg: &MessageDescriptor,
    out: &mut Vec<(String, FieldDescriptor)>,
    problems: &mut Vec<String>,
) {
    let fields: Vec<FieldDescriptor> = msg.fields().collect();
    let subs: Vec<&FieldDescriptor> = fields
        .iter()
        .filter(|f| matches!(f.kind(), Kind::Message(_)))
        .collect();
    // A message's sub-messages must be exactly the seven actuators, in order, of one type.
    if !subs.is_empty() {
        let names: Vec<&str> = subs.iter().map(|f| f.name()).collect();
        if names != ACTUATORS {
            problems.push(format!(
                "{}: sub-messages {names:?} are not the actuators {ACTUATORS:?}",
                topic.name()
            ));
        }
        let types: std::collections::BTreeSet<String> = subs
            .iter()
            .filter_map(|f| match f.kind() {
                Kind::Message(m) => Some(m.full_name().to_string()),
                _ => None,
            })
            .collect();
        if types.len() > 1 {
            problems.push(format!(
                "{}: actuators of different types {types:?}",
                topic.name()
            ));
        }
        if let Some(Kind::Message(m)) = subs.first().map(|f| f.kind()) {
            for f in m.fields() {
                out.push((format!("{{a}}.{}", f.name()), f));
            }
        }
    }
    for f in fields {
        if !matches!(f.kind(), Kind::Message(_)) {
            out.push((f.name().to_string(), f));
        }
    }
}

fn type_mismatch(s: &Signal, f: &FieldDescriptor) -> Option<String> {
    let want = match s.precision {
        Precision::Double => Kind::Double,
        Precision::Float => Kind::Float,
        Precision::Bool => Kind::Bool,
        Precision::U32 => Kind::Uint32,
        Precision::U64 => Kind::Uint64,
    };
    if f.kind() != want {
        return Some(format!(
            "registry says {:?}, the schema has {:?}",
            want,
            f.kind()
        ));
    }
    if f.is_list() != s.len.is_some() {
        return Some(format!(
            "registry says {}, the schema field is {}",
            if s.len.is_some() {
                "repeated"
            } else {
                "scalar"
            },
            if f.is_list() { "repeated" } else { "scalar" }
        ));
    }
    None
}
