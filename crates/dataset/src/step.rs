//! The `dexfly.Step` protobuf message of the step channel: the Rust type (prost derive), its
//! descriptor built in code (no protoc at build time) and the `.proto` text for other tools.
//! Vectors are flat in `dexfly_core::Layout` order so a reader needs no per-task schema.

use std::collections::BTreeMap;

use prost::Message;
use prost_types::field_descriptor_proto::{Label, Type};
use prost_types::{DescriptorProto, FieldDescriptorProto, FileDescriptorProto, FileDescriptorSet};

use dexfly_core::layout::ARM_ACTION;
use dexfly_core::{Action, ArmAction, Layout, Observation, Pose, Step};

/// Fully qualified protobuf name of the step message (the MCAP schema name).
pub const STEP_SCHEMA_NAME: &str = "dexfly.Step";

/// The step message as a `.proto` file (`src/step.proto`, the reviewed text of the wire format:
/// a format change is a visible diff of that file). The descriptor embedded in every file is
/// built from `FIELDS`, and a unit test keeps the two equal.
pub const STEP_PROTO: &str = include_str!("step.proto");

/// Metadata of the step channel.
pub(crate) fn step_channel_metadata(layout: &Layout) -> BTreeMap<String, String> {
    // Names travel with the data so other tools can label the flat vectors; the reader checks them
    // against Layout::of(task) to catch a file written with another layout.
    let json = |v: Vec<String>| serde_json::to_string(&v).unwrap_or_default();
    BTreeMap::from([
        ("task".to_owned(), layout.task.as_str().to_owned()),
        ("obs_names".to_owned(), json(layout.obs_names())),
        ("action_names".to_owned(), json(layout.action_names())),
    ])
}

/// Wire form of [`Step`]. Field numbers are part of the file format: never reuse one.
#[derive(Clone, PartialEq, Message)]
pub(crate) struct StepMsg {
    #[prost(uint32, tag = "1")]
    pub index: u32,
    #[prost(float, tag = "2")]
    pub t: f32,
    #[prost(float, repeated, tag = "3")]
    pub obs: Vec<f32>,
    #[prost(float, repeated, tag = "4")]
    pub action: Vec<f32>,
    #[prost(float, tag = "5")]
    pub reward: f32,
    #[prost(bool, tag = "6")]
    pub success: bool,
    #[prost(float, repeated, tag = "7")]
    pub frames: Vec<f32>,
}

/// (name, number, type, repeated) of every field, in declaration order.
const FIELDS: [(&str, i32, Type, bool); 7] = [
    ("index", 1, Type::Uint32, false),
    ("t", 2, Type::Float, false),
    ("obs", 3, Type::Float, true),
    ("action", 4, Type::Float, true),
    ("reward", 5, Type::Float, false),
    ("success", 6, Type::Bool, false),
    ("frames", 7, Type::Float, true),
];

pub(crate) fn descriptor_set() -> FileDescriptorSet {
    let field = FIELDS
        .iter()
        .map(|&(name, number, ty, repeated)| FieldDescriptorProto {
            name: Some(name.to_owned()),
            number: Some(number),
            label: Some(if repeated {
                Label::Repeated
            } else {
                Label::Optional
            } as i32),
            r#type: Some(ty as i32),
            json_name: Some(name.to_owned()),
            ..Default::default()
        })
        .collect();
    FileDescriptorSet {
        file: vec![FileDescriptorProto {
            name: Some("dexfly/step.proto".to_owned()),
            package: Some("dexfly".to_owned()),
            message_type: vec![DescriptorProto {
                name: Some("Step".to_owned()),
                field,
                ..Default::default()
            }],
            syntax: Some("proto3".to_owned()),
            ..Default::default()
        }],
    }
}

/// Serialized [`FileDescriptorSet`]: the MCAP schema data of the step channel.
pub(crate) fn descriptor_bytes() -> Vec<u8> {
    descriptor_set().encode_to_vec()
}

impl StepMsg {
    pub(crate) fn from_step(index: u32, step: &Step) -> StepMsg {
        let mut frames = Vec::with_capacity(step.frames.len() * 7);
        for p in &step.frames {
            frames.extend_from_slice(&p.to_array());
        }
        StepMsg {
            index,
            t: step.t,
            obs: step.obs.to_vec(),
            action: step.action.to_vec(),
            reward: step.reward,
            success: step.success,
            frames,
        }
    }

    /// Inverse of [`StepMsg::from_step`]; `None` if the vector sizes do not match `layout` (the
    /// validator reports those as typed errors first).
    pub(crate) fn into_step(self, layout: &Layout) -> Option<Step> {
        let obs = Observation::from_slice(layout, &self.obs)?;
        if self.action.len() != layout.action_dim() || !self.frames.len().is_multiple_of(7) {
            return None;
        }
        // Not `Action::from_slice`: it re-normalises quaternions, and a file must round-trip
        // bit for bit.
        let arms = layout
            .arms
            .iter()
            .map(|a| {
                ArmAction::from_slice(&self.action[a.action_offset..a.action_offset + ARM_ACTION])
            })
            .collect();
        let frames = self.frames.chunks_exact(7).map(Pose::from_slice).collect();
        Some(Step {
            t: self.t,
            obs,
            action: Action { arms },
            reward: self.reward,
            success: self.success,
            frames,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Renders the descriptor in the `.proto` syntax, comments dropped.
    fn render(set: &FileDescriptorSet) -> String {
        let f = &set.file[0];
        let mut out = format!("syntax = \"{}\";\npackage {};\n", f.syntax(), f.package());
        for m in &f.message_type {
            out.push_str(&format!("message {} {{\n", m.name()));
            for fd in &m.field {
                let ty = match fd.r#type() {
                    Type::Uint32 => "uint32",
                    Type::Float => "float",
                    Type::Bool => "bool",
                    other => panic!("unexpected type {other:?}"),
                };
                let rep = if fd.label() == Label::Repeated {
                    "repeated "
                } else {
                    ""
                };
                out.push_str(&format!("{rep}{ty} {} = {};\n", fd.name(), fd.number()));
            }
            out.push_str("}\n");
        }
        out
    }

    fn strip_comments(proto: &str) -> String {
        proto
            .lines()
            .map(str::trim)
            .filter(|l| !l.is_empty() && !l.starts_with("//"))
            .map(|l| format!("{l}\n"))
            .collect()
    }

    #[test]
    fn descriptor_matches_proto_text() {
        assert_eq!(render(&descriptor_set()), strip_comments(STEP_PROTO));
    }

    #[test]
    fn descriptor_decodes_and_message_round_trips() {
        let set = FileDescriptorSet::decode(descriptor_bytes().as_slice()).unwrap();
        assert_eq!(set, descriptor_set());
        let msg = StepMsg {
            index: 3,
            t: 0.25,
            obs: vec![1.0, -2.5],
            action: vec![0.5],
            reward: 1.5,
            success: true,
            frames: vec![0.0; 7],
        };
        assert_eq!(
            StepMsg::decode(msg.encode_to_vec().as_slice()).unwrap(),
            msg
        );
    }
}
