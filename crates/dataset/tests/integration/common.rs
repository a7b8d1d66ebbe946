//! Taking a good file apart and putting it back together with edits, using the mcap crate
//! directly: this is how files from outside (other writers, tampered uploads) look to the reader.

use std::collections::BTreeMap;
use std::io::Cursor;

use dexfly_core::{Task, Trajectory};
use dexfly_dataset::{META_RECORD_NAME, STEP_TOPIC, synthetic_trajectory, write_bytes};
use mcap::records::{MessageHeader, Metadata};
use mcap::{Compression, WriteOptions};

/// A step as the documented `dexfly.Step` wire format (`src/step.proto`) has it, decoded and
/// encoded here by hand with the field numbers read from that file, on purpose not through the
/// crate's own `StepMsg`: the round-trip test decodes written files with it, so a field number
/// changed in `StepMsg` alone (or in the .proto alone) fails there.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct WireStep {
    pub index: u32,
    pub t: f32,
    pub obs: Vec<f32>,
    pub action: Vec<f32>,
    pub reward: f32,
    pub success: bool,
    pub frames: Vec<f32>,
}

/// Field number of `name` in `src/step.proto` (`<type> <name> = <number>;`).
fn proto_tag(name: &str) -> u32 {
    let proto = include_str!("../../src/step.proto");
    proto
        .lines()
        .find_map(|l| {
            let (decl, number) = l.trim().strip_suffix(';')?.split_once(" = ")?;
            (decl.split_whitespace().last()? == name).then(|| number.trim().parse().unwrap())
        })
        .unwrap_or_else(|| panic!("step.proto declares no field {name}"))
}

impl WireStep {
    pub fn decode(mut buf: &[u8]) -> Result<WireStep, prost::DecodeError> {
        use prost::encoding::{
            DecodeContext, bool as pbool, decode_key, float, skip_field, uint32,
        };
        let mut s = WireStep::default();
        let ctx = DecodeContext::default();
        while !buf.is_empty() {
            let (tag, wire) = decode_key(&mut buf)?;
            let c = ctx.clone();
            match tag {
                t if t == proto_tag("index") => uint32::merge(wire, &mut s.index, &mut buf, c)?,
                t if t == proto_tag("t") => float::merge(wire, &mut s.t, &mut buf, c)?,
                t if t == proto_tag("obs") => float::merge_repeated(wire, &mut s.obs, &mut buf, c)?,
                t if t == proto_tag("action") => {
                    float::merge_repeated(wire, &mut s.action, &mut buf, c)?
                }
                t if t == proto_tag("reward") => float::merge(wire, &mut s.reward, &mut buf, c)?,
                t if t == proto_tag("success") => pbool::merge(wire, &mut s.success, &mut buf, c)?,
                t if t == proto_tag("frames") => {
                    float::merge_repeated(wire, &mut s.frames, &mut buf, c)?
                }
                _ => skip_field(wire, tag, &mut buf, c)?,
            }
        }
        Ok(s)
    }

    /// proto3 encoding: default scalars and empty lists are left out, lists are packed.
    pub fn encode_to_vec(&self) -> Vec<u8> {
        use prost::encoding::{bool as pbool, float, uint32};
        let mut buf = Vec::new();
        if self.index != 0 {
            uint32::encode(proto_tag("index"), &self.index, &mut buf);
        }
        if self.t != 0.0 {
            float::encode(proto_tag("t"), &self.t, &mut buf);
        }
        for (name, list) in [("obs", &self.obs), ("action", &self.action)] {
            float::encode_packed(proto_tag(name), list, &mut buf);
        }
        if self.reward != 0.0 {
            float::encode(proto_tag("reward"), &self.reward, &mut buf);
        }
        if self.success {
            pbool::encode(proto_tag("success"), &self.success, &mut buf);
        }
        float::encode_packed(proto_tag("frames"), &self.frames, &mut buf);
        buf
    }
}

#[derive(Debug, Clone)]
pub struct ChannelDef {
    pub topic: String,
    pub message_encoding: String,
    pub metadata: BTreeMap<String, String>,
    /// (name, encoding, data)
    pub schema: Option<(String, String, Vec<u8>)>,
}

#[derive(Debug, Clone)]
pub struct Msg {
    pub topic: String,
    pub log_time: u64,
    pub data: Vec<u8>,
}

#[derive(Debug, Clone)]
pub struct Parts {
    pub metadata: Vec<(String, BTreeMap<String, String>)>,
    pub channels: Vec<ChannelDef>,
    pub messages: Vec<Msg>,
}

#[derive(Debug, Clone, Copy)]
pub struct BuildOpts {
    pub compressed: bool,
    pub meta_last: bool,
    pub summary: bool,
}

impl Default for BuildOpts {
    fn default() -> Self {
        Self {
            compressed: true,
            meta_last: false,
            summary: true,
        }
    }
}

pub fn good_trajectory() -> Trajectory {
    synthetic_trajectory(Task::Grasp, 24)
}

pub fn good_bytes() -> Vec<u8> {
    write_bytes(&good_trajectory()).expect("synthetic trajectories are valid")
}

impl Parts {
    pub fn from_bytes(bytes: &[u8]) -> Parts {
        let summary = mcap::Summary::read(bytes)
            .unwrap()
            .expect("our files have a summary");
        let metadata = summary
            .metadata_indexes
            .iter()
            .map(|i| {
                let m = mcap::read::metadata(bytes, i).unwrap();
                (m.name, m.metadata)
            })
            .collect();
        let mut ids: Vec<_> = summary.channels.keys().copied().collect();
        ids.sort();
        let channels = ids
            .iter()
            .map(|id| {
                let c = &summary.channels[id];
                ChannelDef {
                    topic: c.topic.clone(),
                    message_encoding: c.message_encoding.clone(),
                    metadata: c.metadata.clone(),
                    schema: c
                        .schema
                        .as_ref()
                        .map(|s| (s.name.clone(), s.encoding.clone(), s.data.to_vec())),
                }
            })
            .collect();
        let messages = mcap::MessageStream::new(bytes)
            .unwrap()
            .map(|m| {
                let m = m.unwrap();
                Msg {
                    topic: m.channel.topic.clone(),
                    log_time: m.log_time,
                    data: m.data.to_vec(),
                }
            })
            .collect();
        Parts {
            metadata,
            channels,
            messages,
        }
    }

    pub fn good() -> Parts {
        Parts::from_bytes(&good_bytes())
    }

    pub fn steps(&self) -> Vec<WireStep> {
        self.messages
            .iter()
            .filter(|m| m.topic == STEP_TOPIC)
            .map(|m| WireStep::decode(m.data.as_slice()).unwrap())
            .collect()
    }

    /// Edits every step message in place (log times follow `t`).
    pub fn edit_steps(&mut self, mut f: impl FnMut(usize, &mut WireStep)) {
        let steps = self.messages.iter_mut().filter(|m| m.topic == STEP_TOPIC);
        for (i, m) in steps.enumerate() {
            let mut s = WireStep::decode(m.data.as_slice()).unwrap();
            f(i, &mut s);
            m.data = s.encode_to_vec();
            m.log_time = (f64::from(s.t.max(0.0)) * 1e9) as u64;
        }
    }

    pub fn meta_map(&mut self) -> &mut BTreeMap<String, String> {
        &mut self
            .metadata
            .iter_mut()
            .find(|(n, _)| n == META_RECORD_NAME)
            .unwrap()
            .1
    }

    /// Edits the `meta` JSON and the flat keys that mirror `key`.
    pub fn edit_meta_json(&mut self, f: impl FnOnce(&mut serde_json::Value)) {
        let map = self.meta_map();
        let mut v: serde_json::Value = serde_json::from_str(&map["meta"]).unwrap();
        f(&mut v);
        map.insert("meta".into(), v.to_string());
    }

    pub fn build(&self) -> Vec<u8> {
        self.build_with(BuildOpts::default())
    }

    pub fn build_with(&self, o: BuildOpts) -> Vec<u8> {
        let mut opts = WriteOptions::new()
            .compression(o.compressed.then_some(Compression::Zstd))
            // Uncompressed files are for mutation tests: no CRCs, so mutations reach the
            // parsers. (mcap 0.26 also writes a wrong data-section CRC for uncompressed chunks
            // without chunk CRCs; the Python reader rejects those files too.)
            .calculate_chunk_crcs(o.compressed)
            .calculate_data_section_crc(o.compressed);
        if !o.summary {
            opts = opts
                .emit_summary_records(false)
                .emit_summary_offsets(false)
                .emit_statistics(false)
                .emit_chunk_indexes(false)
                .emit_metadata_indexes(false)
                .emit_attachment_indexes(false)
                .repeat_channels(false)
                .repeat_schemas(false);
        }
        let mut w = opts.create(Cursor::new(Vec::new())).unwrap();
        let write_meta = |w: &mut mcap::Writer<_>| {
            for (name, metadata) in &self.metadata {
                w.write_metadata(&Metadata {
                    name: name.clone(),
                    metadata: metadata.clone(),
                })
                .unwrap();
            }
        };
        if !o.meta_last {
            write_meta(&mut w);
        }
        let mut ids = BTreeMap::new();
        for c in &self.channels {
            let schema_id = match &c.schema {
                Some((name, enc, data)) => w.add_schema(name, enc, data).unwrap(),
                None => 0,
            };
            let id = w
                .add_channel(schema_id, &c.topic, &c.message_encoding, &c.metadata)
                .unwrap();
            ids.insert(c.topic.clone(), id);
        }
        for (seq, m) in self.messages.iter().enumerate() {
            let header = MessageHeader {
                channel_id: ids[&m.topic],
                sequence: seq as u32,
                log_time: m.log_time,
                publish_time: m.log_time,
            };
            w.write_to_known_channel(&header, &m.data).unwrap();
        }
        if o.meta_last {
            write_meta(&mut w);
        }
        w.finish().unwrap();
        w.into_inner().into_inner()
    }
}
