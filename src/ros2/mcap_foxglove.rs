//! The Foxglove channels of a recording (`log --mcap` built with the `view` feature too):
//! the live view's `/scene`, `/intent`, `/stats`, `/log` and `/field`, with the same
//! schemas and the same content per frame, drawn by the same
//! [`Painter`](crate::services::view::painter::Painter), beside the ROS 2 channels of
//! [`super::mcap`] in one file. So a recorded run opens in Foxglove, with
//! `examples/foxglove/layout.json`, as the live view shows it.
//!
//! Why the SDK's schemas and encoding but this crate's MCAP writer, not the SDK's
//! `McapWriter`: the SDK's writer owns its file (it makes its own `mcap::Writer` and writes
//! every channel of a context into it), so its channels could not sit beside the ROS 2 ones
//! in the one file `log --mcap` writes; and it stamps a message when it is logged, where a
//! recording is stamped with the pipeline's own times. `foxglove::Encode` gives exactly what
//! the live server sends (the protobuf bytes and the FileDescriptorSet of each built-in
//! schema), and both crates use the same `mcap` 0.26, so one writer takes both.
//!
//! Times: a frame is drawn when a command's stamp reaches the next frame time, at the view's
//! frame rate in the pipeline's time, and every message of it is logged at that stamp (on
//! the epoch's time line, with the offset the ROS 2 channels use): not the wall time of
//! writing. `/stats` comes once a second of the same time.

use std::collections::BTreeMap;
use std::io::{Seek, Write};

use foxglove::Encode;
use ipc_types::Command;

use crate::runtime::Msg;

use crate::runtime::report::ServiceReport;
use crate::services::view::channels::{
    FIELD, INTENT, INTENT_SCHEMA, INTENT_SCHEMA_NAME, LOG, SCENE, STATS, STATS_SCHEMA,
    STATS_SCHEMA_NAME,
};
use crate::services::view::painter::{Painter, PainterOptions, Want};

/// What the Foxglove channels of a recording are drawn with.
#[derive(Debug, Clone)]
pub struct FoxgloveOptions {
    pub painter: PainterOptions,
    /// The actuator's command timeout: a longer silence of the commands is a safe stop.
    pub command_timeout_ms: u64,
}

/// Channel ids, by what they carry.
#[derive(Debug, Clone, Copy)]
struct Ids {
    scene: u16,
    intent: u16,
    stats: u16,
    log: u16,
    field: u16,
}

/// The Foxglove channels of one recording and the painter that draws them.
pub struct FoxgloveTrack {
    painter: Painter,
    ids: Ids,
    command_timeout_ms: u64,
    sequence: u32,
    buf: Vec<u8>,
    /// Messages the recorder's validation refused so far.
    refused: u64,
    /// Messages written on these channels.
    pub written: u64,
}

fn schema_of<T: Encode>() -> Result<foxglove::Schema, String> {
    T::get_schema().ok_or_else(|| "a Foxglove type without a schema".to_string())
}

impl FoxgloveTrack {
    /// Adds the channels to `w`. `offset_ns`: epoch − monotonic, the ROS 2 channels' offset.
    pub fn add<W: Write + Seek>(
        w: &mut mcap::Writer<W>,
        opts: FoxgloveOptions,
        offset_ns: i64,
    ) -> Result<Self, String> {
        let scene = schema_of::<foxglove::schemas::SceneUpdate>()?;
        let log = schema_of::<foxglove::schemas::Log>()?;
        let proto = foxglove::schemas::SceneUpdate::get_message_encoding();
        let none = BTreeMap::new();
        let mut channel = |schema: &foxglove::Schema, topic: &str, encoding: &str| {
            let s = w
                .add_schema(&schema.name, &schema.encoding, &schema.data)
                .map_err(|e| e.to_string())?;
            w.add_channel(s, topic, encoding, &none)
                .map_err(|e| e.to_string())
        };
        let intent =
            foxglove::Schema::new(INTENT_SCHEMA_NAME, "jsonschema", INTENT_SCHEMA.as_bytes());
        let stats = foxglove::Schema::new(STATS_SCHEMA_NAME, "jsonschema", STATS_SCHEMA.as_bytes());
        let ids = Ids {
            scene: channel(&scene, SCENE, &proto)?,
            intent: channel(&intent, INTENT, "json")?,
            stats: channel(&stats, STATS, "json")?,
            log: channel(&log, LOG, &foxglove::schemas::Log::get_message_encoding())?,
            field: channel(&scene, FIELD, &proto)?,
        };
        Ok(Self {
            painter: Painter::new(opts.painter, offset_ns),
            ids,
            command_timeout_ms: opts.command_timeout_ms,
            sequence: 0,
            buf: Vec::new(),
            refused: 0,
            written: 0,
        })
    }

    /// The actuator's command timeout the safe stops are counted against, ms.
    pub fn command_timeout_ms(&self) -> u64 {
        self.command_timeout_ms
    }

    /// The painter, to tell it what was read.
    pub fn painter(&mut self) -> &mut Painter {
        &mut self.painter
    }

    /// A message the recorder read at `now_ns`: told to the painter; a command draws the
    /// frame when one is due.
    pub fn on_message<W: Write + Seek>(
        &mut self,
        w: &mut mcap::Writer<W>,
        msg: &Msg,
        now_ns: u64,
    ) -> Result<(), String> {
        let p = &mut self.painter;
        match msg {
            Msg::Goals(g) => p.on_goals(g, now_ns),
            Msg::Pose(pose) => p.on_pose(pose),
            Msg::Intent(i) => p.on_intent(i),
            Msg::State(s) => p.on_state(s),
            Msg::Joints(j) => p.on_joints(j),
            Msg::Command(c) => return self.on_command(w, c),
            Msg::Obstacles(o) => p.on_obstacles(o, now_ns),
        }
        self.flush_notes(w)
    }

    /// No command for longer than the actuator's timeout, at `now_ns`.
    pub fn on_safe_stop<W: Write + Seek>(
        &mut self,
        w: &mut mcap::Writer<W>,
        now_ns: u64,
    ) -> Result<(), String> {
        self.painter.on_safe_stop(now_ns, self.command_timeout_ms);
        self.flush_notes(w)
    }

    fn write<W: Write + Seek>(
        &mut self,
        w: &mut mcap::Writer<W>,
        channel_id: u16,
        epoch_ns: u64,
        data: &[u8],
    ) -> Result<(), String> {
        self.sequence = self.sequence.wrapping_add(1);
        let header = mcap::records::MessageHeader {
            channel_id,
            sequence: self.sequence,
            log_time: epoch_ns,
            publish_time: epoch_ns,
        };
        w.write_to_known_channel(&header, data)
            .map_err(|e| e.to_string())?;
        self.written += 1;
        Ok(())
    }

    fn write_encoded<W: Write + Seek, T: Encode>(
        &mut self,
        w: &mut mcap::Writer<W>,
        channel_id: u16,
        epoch_ns: u64,
        msg: &T,
    ) -> Result<(), String> {
        let mut buf = std::mem::take(&mut self.buf);
        buf.clear();
        msg.encode(&mut buf).map_err(|e| e.to_string())?;
        let r = self.write(w, channel_id, epoch_ns, &buf);
        self.buf = buf;
        r
    }

    /// A command read: told to the painter, then the frame and the stats when due at its
    /// stamp.
    pub fn on_command<W: Write + Seek>(
        &mut self,
        w: &mut mcap::Writer<W>,
        c: &Command,
    ) -> Result<(), String> {
        self.painter.on_command(c);
        let t = c.stamp_ns;
        if self.painter.frame_due(t) {
            let f = self.painter.frame(t, Want::ALL);
            if let Some(field) = &f.field {
                self.write_encoded(w, self.ids.field, f.epoch_ns, field)?;
            }
            if let Some(json) = &f.intent {
                self.write(w, self.ids.intent, f.epoch_ns, json)?;
            }
            if let Some(scene) = &f.scene {
                self.write_encoded(w, self.ids.scene, f.epoch_ns, scene)?;
            }
        }
        if self.painter.stats_due(t) {
            if let Some(json) = self.painter.stats(t, self.refused, None) {
                let at = self.painter.epoch_ns(t);
                self.write(w, self.ids.stats, at, &json)?;
            }
        }
        self.flush_notes(w)
    }

    /// The recorder's report (what its validation refused), at `now_ns`.
    pub fn on_report<W: Write + Seek>(
        &mut self,
        w: &mut mcap::Writer<W>,
        report: &ServiceReport,
        now_ns: u64,
    ) -> Result<(), String> {
        self.refused = report.invalid;
        self.painter.on_report(report, now_ns);
        self.flush_notes(w)
    }

    /// Writes the `/log` lines the painter wrote, each at its own time.
    pub fn flush_notes<W: Write + Seek>(&mut self, w: &mut mcap::Writer<W>) -> Result<(), String> {
        for n in self.painter.take_notes() {
            let at = n.timestamp.map_or(0, |t| t.total_nanos());
            self.write_encoded(w, self.ids.log, at, &n)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::services::view::painter::ArmOptions;
    use ipc_types::{GoalSet, Intent};

    #[test]
    fn frames_are_logged_at_the_command_stamps_they_were_drawn_at() {
        let mut w = mcap::Writer::new(std::io::Cursor::new(Vec::new())).unwrap();
        let offset = 1_000_000_000_000;
        let opts = FoxgloveOptions {
            painter: PainterOptions {
                prefix: "p".into(),
                rate_hz: 10.0,
                path_seconds: 1.0,
                field: None,
                arm: ArmOptions::default(),
                obstacles: Vec::new(),
            },
            command_timeout_ms: 100,
        };
        let mut t = FoxgloveTrack::add(&mut w, opts, offset).unwrap();
        let g = GoalSet::from_positions(3, &[[0.0; 3], [1.0, 0.0, 0.0]]).unwrap();
        t.painter().on_goals(&g, 5);
        // Commands every 10 ms for 0.25 s: frames at 0, 100 and 200 ms of their stamps.
        let first = 1_000_000;
        for k in 0..25u64 {
            let stamp = first + k * 10_000_000;
            let mut i = Intent {
                seq: k,
                stamp_ns: stamp,
                goal_set_version: 3,
                count: 2,
                best: 1,
                ..Intent::default()
            };
            i.probabilities[..2].copy_from_slice(&[0.3, 0.7]);
            t.painter().on_intent(&i);
            let c = Command {
                seq: k,
                stamp_ns: stamp,
                ..Command::default()
            };
            t.on_command(&mut w, &c).unwrap();
        }
        w.finish().unwrap();
        let bytes = w.into_inner().into_inner();
        let mut by_topic: BTreeMap<String, Vec<(u64, Vec<u8>)>> = BTreeMap::new();
        for m in mcap::MessageStream::new(&bytes).unwrap() {
            let m = m.unwrap();
            let schema = m.channel.schema.as_ref().unwrap();
            match m.channel.topic.as_str() {
                SCENE => assert_eq!(schema.name, "foxglove.SceneUpdate"),
                INTENT => assert_eq!(schema.name, INTENT_SCHEMA_NAME),
                LOG => assert_eq!(schema.name, "foxglove.Log"),
                other => panic!("unexpected topic {other}"),
            }
            by_topic
                .entry(m.channel.topic.clone())
                .or_default()
                .push((m.log_time, m.data.to_vec()));
        }
        let at = |ms: u64| (first + ms * 1_000_000) as i64 + offset;
        let times =
            |topic: &str| -> Vec<i64> { by_topic[topic].iter().map(|(t, _)| *t as i64).collect() };
        assert_eq!(times(SCENE), [at(0), at(100), at(200)]);
        assert_eq!(times(INTENT), times(SCENE));
        // The scene decodes with the SDK's own type, its goals stamped alike.
        use foxglove::Decode;
        let (_, data) = &by_topic[SCENE][1];
        let s = <foxglove::schemas::SceneUpdate as Decode>::decode(data.as_slice()).unwrap();
        let goal = s.entities.iter().find(|e| e.id == "goal/1").unwrap();
        assert_eq!(goal.timestamp.unwrap().total_nanos() as i64, at(100));
        let intent: serde_json::Value = serde_json::from_slice(&by_topic[INTENT][1].1).unwrap();
        assert_eq!(intent["seq"], 10);
        assert_eq!(intent["best_goal_id"], 1);
        // The goal set's log line, at the time it was read.
        assert_eq!(times(LOG), [5 + offset]);
    }
}
