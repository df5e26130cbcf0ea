//! MCAP recordings of the pipeline as ROS 2 topics: what rosbag2 writes by default (its
//! `mcap` storage), so `ros2 bag info`, Foxglove and the Python `mcap`/`rosbags` readers open
//! them. Each message is CDR (little endian, with the 4-byte encapsulation header DDS puts
//! on the wire) with a `ros2msg` schema: the type's definition followed by those of the types
//! it uses, separated as rosbag2 does. And back: the hand poses of a recording as
//! demonstrations for `learn`, cut by the same segmenter as `record`.
//!
//! Stamps: the pipeline's CLOCK_MONOTONIC stamps become ROS time with the offset read once
//! when the recording starts (see [`shared_intent_ros2::time`]), so a file's timeline has no jumps even
//! if the system clock is stepped meanwhile; log times are the same clock at receipt.
//!
//! Built with the `view` feature too, the same file also carries the live view's Foxglove
//! channels (`/scene`, `/intent`, `/stats`, `/log`, `/field`: [`super::mcap_foxglove`]),
//! stamped with the pipeline's times on the same time line.

use std::collections::BTreeMap;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use byteorder::LittleEndian;
use glam::DVec3;
use ipc_types::{GoalSet, HandPose, Intent, Topic};
use serde::Serialize;
use shared_intent_ros2::ros2_client::dds::rustdds::cdr_encoding;

use crate::behavior::demos::forward_differences;
use crate::behavior::{DemoSet, Demonstration};
use crate::runtime::report::ServiceReport;
use crate::runtime::{Ctx, InputSpec, Msg, OutputSpec, Stage, StageError, WaitFor};
use crate::workflow::segment::{SegmentEvent, SegmentOptions, Segmenter};
use shared_intent_ros2::msgs::{Header, Pose, PoseArray, PoseStamped, Quaternion, Vector3};
use shared_intent_ros2::pairing::Pairing;
use shared_intent_ros2::time;
use shared_intent_ros2::{convert, markers};

const SEP: &str =
    "================================================================================\n";

const TIME: &str = "int32 sec\nuint32 nanosec\n";
const HEADER: &str = "builtin_interfaces/Time stamp\nstring frame_id\n";
const POINT: &str = "float64 x\nfloat64 y\nfloat64 z\n";
const QUATERNION: &str = "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n";
const POSE: &str = "geometry_msgs/Point position\ngeometry_msgs/Quaternion orientation\n";
/// `visualization_msgs/Marker`, Jazzy (the layout of the bridge's `msgs::Marker`).
const MARKER: &str = "std_msgs/Header header\nstring ns\nint32 id\nint32 type\nint32 action\n\
geometry_msgs/Pose pose\ngeometry_msgs/Vector3 scale\nstd_msgs/ColorRGBA color\n\
builtin_interfaces/Duration lifetime\nbool frame_locked\ngeometry_msgs/Point[] points\n\
std_msgs/ColorRGBA[] colors\nstring texture_resource\nsensor_msgs/CompressedImage texture\n\
visualization_msgs/UVCoordinate[] uv_coordinates\nstring text\nstring mesh_resource\n\
visualization_msgs/MeshFile mesh_file\nbool mesh_use_embedded_materials\n";

fn dep(name: &str, body: &str) -> String {
    format!("{SEP}MSG: {name}\n{body}")
}

/// The `ros2msg` schema of one of the recorded types: (schema name, text).
pub fn schema(ty: &str) -> Option<(&'static str, String)> {
    let header = || dep("std_msgs/Header", HEADER) + &dep("builtin_interfaces/Time", TIME);
    let pose = || {
        dep("geometry_msgs/Pose", POSE)
            + &dep("geometry_msgs/Point", POINT)
            + &dep("geometry_msgs/Quaternion", QUATERNION)
    };
    let vector3 = "float64 x\nfloat64 y\nfloat64 z\n";
    Some(match ty {
        "PoseStamped" => (
            "geometry_msgs/msg/PoseStamped",
            "std_msgs/Header header\ngeometry_msgs/Pose pose\n".to_string() + &header() + &pose(),
        ),
        "PoseArray" => (
            "geometry_msgs/msg/PoseArray",
            "std_msgs/Header header\ngeometry_msgs/Pose[] poses\n".to_string()
                + &header()
                + &pose(),
        ),
        "TwistStamped" => (
            "geometry_msgs/msg/TwistStamped",
            "std_msgs/Header header\ngeometry_msgs/Twist twist\n".to_string()
                + &header()
                + &dep(
                    "geometry_msgs/Twist",
                    "geometry_msgs/Vector3 linear\ngeometry_msgs/Vector3 angular\n",
                )
                + &dep("geometry_msgs/Vector3", vector3),
        ),
        "Float64MultiArray" => (
            "std_msgs/msg/Float64MultiArray",
            "std_msgs/MultiArrayLayout layout\nfloat64[] data\n".to_string()
                + &dep(
                    "std_msgs/MultiArrayLayout",
                    "std_msgs/MultiArrayDimension[] dim\nuint32 data_offset\n",
                )
                + &dep(
                    "std_msgs/MultiArrayDimension",
                    "string label\nuint32 size\nuint32 stride\n",
                ),
        ),
        "MarkerArray" => (
            "visualization_msgs/msg/MarkerArray",
            "visualization_msgs/Marker[] markers\n".to_string()
                + &dep("visualization_msgs/Marker", MARKER)
                + &header()
                + &pose()
                + &dep("geometry_msgs/Vector3", vector3)
                + &dep(
                    "std_msgs/ColorRGBA",
                    "float32 r\nfloat32 g\nfloat32 b\nfloat32 a\n",
                )
                + &dep("builtin_interfaces/Duration", TIME)
                + &dep(
                    "sensor_msgs/CompressedImage",
                    "std_msgs/Header header\nstring format\nuint8[] data\n",
                )
                + &dep("visualization_msgs/UVCoordinate", "float32 u\nfloat32 v\n")
                + &dep(
                    "visualization_msgs/MeshFile",
                    "string filename\nuint8[] data\n",
                ),
        ),
        _ => return None,
    })
}

/// One message as rosbag2 stores it: encapsulation header (CDR little endian) and CDR.
pub fn cdr<T: Serialize>(msg: &T) -> Result<Vec<u8>, String> {
    let body = cdr_encoding::to_vec::<T, LittleEndian>(msg).map_err(|e| e.to_string())?;
    let mut out = Vec::with_capacity(body.len() + 4);
    out.extend_from_slice(&[0x00, 0x01, 0x00, 0x00]);
    out.extend_from_slice(&body);
    Ok(out)
}

/// A failure of a recording, naming the file.
#[derive(Debug, thiserror::Error)]
pub enum McapError {
    #[error("{path}: {detail}")]
    File { path: PathBuf, detail: String },
}

fn file_err(path: &Path, detail: impl std::fmt::Display) -> McapError {
    McapError::File {
        path: path.into(),
        detail: detail.to_string(),
    }
}

/// What `log --mcap` was asked for.
#[derive(Debug, Clone)]
pub struct LogOptions {
    pub out: PathBuf,
    /// The ROS names of the recorded topics (as the bridge would publish them).
    pub namespace: String,
    pub frame_id: String,
    pub duration_s: Option<f64>,
    /// The Foxglove channels beside the ROS 2 ones (`None`: ROS 2 channels only).
    #[cfg(feature = "view")]
    pub foxglove: Option<super::mcap_foxglove::FoxgloveOptions>,
}

const GOALS: usize = 0;
const POSES: usize = 1;
const INTENTS: usize = 2;
const COMMANDS: usize = 3;
/// The obstacles' channel (its input comes after the robot's two, which only the Foxglove
/// channels use).
const OBSTACLE_CHANNEL: usize = 4;
const OBSTACLES: usize = 6;

/// The `log` stage's own figure in its report: what it wrote to the file (not sent on any
/// port, so not the runner's `sent`).
#[derive(Debug, Clone, Default, PartialEq, Serialize, serde::Deserialize)]
pub struct LogFigures {
    /// Messages written, the ROS 2 channels and (with the view) the Foxglove ones.
    pub messages_written: u64,
}

/// The `log` stage: reads the pipeline's goals, poses, intents and commands and writes them
/// to an MCAP file as ROS 2 messages.
pub struct McapLog {
    opts: LogOptions,
    writer: Option<mcap::Writer<BufWriter<std::fs::File>>>,
    /// Channel per recorded input, in input order (the obstacles' last).
    channels: [u16; 5],
    sequence: u32,
    offset: i64,
    until_ns: Option<u64>,
    written: u64,
    /// Each intent, written with the α of the command that answers the same pose, whichever
    /// of the two the runner hands over first (the bridge's pairing, for the same reason).
    pairing: Pairing<Intent, f64>,
    #[cfg(feature = "view")]
    foxglove: Option<super::mcap_foxglove::FoxgloveTrack>,
}

impl McapLog {
    pub fn create(opts: LogOptions) -> Result<Self, McapError> {
        let file = std::fs::File::create(&opts.out).map_err(|e| file_err(&opts.out, e))?;
        let mut w = mcap::Writer::new(BufWriter::new(file)).map_err(|e| file_err(&opts.out, e))?;
        let ns = opts.namespace.trim_end_matches('/').to_string();
        let mut channels = [0u16; 5];
        for (i, (topic, ty)) in [
            ("goals", "PoseArray"),
            ("hand_pose", "PoseStamped"),
            ("intent", "Float64MultiArray"),
            ("command", "TwistStamped"),
            ("obstacles", "MarkerArray"),
        ]
        .iter()
        .enumerate()
        {
            let (name, text) = schema(ty).ok_or_else(|| file_err(&opts.out, "no schema"))?;
            let s = w
                .add_schema(name, "ros2msg", text.as_bytes())
                .map_err(|e| file_err(&opts.out, e))?;
            channels[i] = w
                .add_channel(s, &format!("{ns}/{topic}"), "cdr", &BTreeMap::new())
                .map_err(|e| file_err(&opts.out, e))?;
        }
        let offset = time::offset_ns();
        #[cfg(feature = "view")]
        let foxglove = match opts.foxglove.clone() {
            Some(f) => Some(
                super::mcap_foxglove::FoxgloveTrack::add(&mut w, f, offset)
                    .map_err(|e| file_err(&opts.out, e))?,
            ),
            None => None,
        };
        Ok(Self {
            opts,
            writer: Some(w),
            channels,
            sequence: 0,
            offset,
            until_ns: None,
            written: 0,
            pairing: Pairing::default(),
            #[cfg(feature = "view")]
            foxglove,
        })
    }

    /// Runs `step` on the Foxglove channels, when the recording has them.
    #[cfg(feature = "view")]
    fn foxglove(
        &mut self,
        step: impl FnOnce(
            &mut super::mcap_foxglove::FoxgloveTrack,
            &mut mcap::Writer<BufWriter<std::fs::File>>,
        ) -> Result<(), String>,
    ) -> Result<(), StageError> {
        let (Some(f), Some(w)) = (self.foxglove.as_mut(), self.writer.as_mut()) else {
            return Ok(());
        };
        step(f, w)
            .map_err(|e| StageError::Refused(format!("writing {}: {e}", self.opts.out.display())))
    }

    fn header(&self, stamp_ns: u64) -> Header {
        Header {
            stamp: time::monotonic_to_ros(stamp_ns, self.offset),
            frame_id: self.opts.frame_id.clone(),
        }
    }

    /// `i` as the ROS bridge publishes it: with its command's α, stamped at its pose.
    fn write_intent(&mut self, i: &Intent, alpha: f64, now_ns: u64) -> Result<(), StageError> {
        let m = convert::intent_array(i, alpha, self.header(i.stamp_ns).stamp);
        self.write(INTENTS, &m, now_ns)
    }

    /// One message on the channel of index `channel` (of [`McapLog::channels`]).
    fn write<T: Serialize>(
        &mut self,
        channel: usize,
        msg: &T,
        now_ns: u64,
    ) -> Result<(), StageError> {
        let data = cdr(msg).map_err(StageError::Refused)?;
        let log_time = (now_ns as i64 + self.offset).max(0) as u64;
        self.sequence = self.sequence.wrapping_add(1);
        let header = mcap::records::MessageHeader {
            channel_id: self.channels[channel],
            sequence: self.sequence,
            log_time,
            publish_time: log_time,
        };
        if let Some(w) = self.writer.as_mut() {
            w.write_to_known_channel(&header, &data).map_err(|e| {
                StageError::Refused(format!("writing {}: {e}", self.opts.out.display()))
            })?;
            self.written += 1;
        }
        Ok(())
    }

    fn pose(&self, p: &HandPose) -> PoseStamped {
        let o = p.orientation;
        PoseStamped {
            header: self.header(p.stamp_ns),
            pose: Pose {
                position: Vector3::from_array(p.position),
                orientation: Quaternion {
                    x: o[0],
                    y: o[1],
                    z: o[2],
                    w: o[3],
                },
            },
        }
    }

    fn goals(&self, g: &GoalSet, now_ns: u64) -> PoseArray {
        PoseArray {
            header: self.header(now_ns),
            poses: g
                .valid_positions()
                .iter()
                .map(|p| Pose {
                    position: Vector3::from_array(*p),
                    ..Pose::default()
                })
                .collect(),
        }
    }
}

impl McapLog {
    /// The command input: with the Foxglove channels, a silence longer than the actuator's
    /// timeout is a safe stop, counted and logged as the live view does.
    fn command_input(&self) -> InputSpec {
        let spec = InputSpec::side(Topic::Command);
        #[cfg(feature = "view")]
        if let Some(f) = &self.foxglove {
            return spec.with_deadline(f.command_timeout_ms() * 1_000_000);
        }
        spec
    }
}

impl Stage for McapLog {
    fn role(&self) -> &'static str {
        "log"
    }

    fn inputs(&self) -> Vec<InputSpec> {
        vec![
            InputSpec::side(Topic::Goals),
            InputSpec::side(Topic::HandPose).waking(),
            InputSpec::side(Topic::Intent),
            self.command_input(),
            // For the Foxglove channels only: the robot and the arm's links.
            InputSpec::side(Topic::RobotState),
            InputSpec::side(Topic::JointState),
            // As the bridge takes them from ROS: a MarkerArray of spheres.
            InputSpec::side(Topic::Obstacles),
        ]
    }

    fn outputs(&self) -> Vec<OutputSpec> {
        Vec::new()
    }

    fn start(&mut self, ctx: &mut Ctx) -> Result<(), StageError> {
        self.until_ns = self.opts.duration_s.map(|d| ctx.now_ns + (d * 1e9) as u64);
        Ok(())
    }

    fn on_message(&mut self, input: usize, msg: &Msg, ctx: &mut Ctx) -> Result<(), StageError> {
        let now = ctx.now_ns;
        #[cfg(feature = "view")]
        self.foxglove(|f, w| f.on_message(w, msg, now))?;
        match (input, msg) {
            (GOALS, Msg::Goals(g)) => {
                let m = self.goals(g, now);
                self.write(GOALS, &m, now)?;
            }
            (POSES, Msg::Pose(p)) => {
                let m = self.pose(p);
                self.write(POSES, &m, now)?;
                ctx.report.received += 1;
            }
            (INTENTS, Msg::Intent(i)) => {
                if let Some((i, alpha)) = self.pairing.intent(i.seq, *i) {
                    self.write_intent(&i, alpha, now)?;
                }
            }
            (OBSTACLES, Msg::Obstacles(o)) => {
                let m = markers::obstacles(&self.header(now), o);
                self.write(OBSTACLE_CHANNEL, &m, now)?;
            }
            (COMMANDS, Msg::Command(c)) => {
                if let Some((i, alpha)) = self.pairing.command(c.seq, c.alpha) {
                    self.write_intent(&i, alpha, now)?;
                }
                let m =
                    convert::command_twist(c, self.header(c.stamp_ns).stamp, &self.opts.frame_id);
                self.write(COMMANDS, &m, now)?;
            }
            _ => {}
        }
        Ok(())
    }

    fn on_deadline(&mut self, input: usize, ctx: &mut Ctx) -> Result<(), StageError> {
        #[cfg(feature = "view")]
        if input == COMMANDS {
            let now = ctx.now_ns;
            self.foxglove(|f, w| f.on_safe_stop(w, now))?;
        }
        let _ = (input, ctx);
        Ok(())
    }

    fn process(&mut self, ctx: &mut Ctx) -> Result<bool, StageError> {
        #[cfg(feature = "view")]
        {
            let (report, now) = (&*ctx.report, ctx.now_ns);
            self.foxglove(|f, w| f.on_report(w, report, now))?;
        }
        if self.until_ns.is_some_and(|u| ctx.now_ns >= u) {
            ctx.finish();
        }
        Ok(false)
    }

    fn wait_for(&self, now_ns: u64) -> WaitFor {
        WaitFor::input(POSES).until(
            self.until_ns
                .unwrap_or(now_ns + 100_000_000)
                .min(now_ns + 100_000_000),
        )
    }

    fn finish(&mut self, report: &mut ServiceReport) -> Result<(), StageError> {
        if let Some(mut w) = self.writer.take() {
            w.finish().map_err(|e| {
                StageError::Refused(format!("closing {}: {e}", self.opts.out.display()))
            })?;
        }
        #[cfg(feature = "view")]
        let foxglove = self.foxglove.as_ref().map_or(0, |f| f.written);
        #[cfg(not(feature = "view"))]
        let foxglove = 0;
        report.set_figures(&LogFigures {
            messages_written: self.written + foxglove,
        })?;
        Ok(())
    }
}

/// Demonstrations from the hand poses (`PoseStamped` on a topic ending in `hand_pose`) of
/// an MCAP file, cut into approaches as `record` cuts a live stream (default segmentation);
/// with goals recorded, only approaches ending within `goal_radius` of one are kept.
pub fn load_demos(path: &Path, goal_radius: f64) -> Result<DemoSet, McapError> {
    let bytes = std::fs::read(path).map_err(|e| file_err(path, e))?;
    let stream = mcap::MessageStream::new(&bytes).map_err(|e| file_err(path, e))?;
    let mut poses: Vec<(i64, DVec3)> = Vec::new();
    let mut goals: Vec<DVec3> = Vec::new();
    let mut warnings = Vec::new();
    for (n, m) in stream.enumerate() {
        let m = m.map_err(|e| file_err(path, format!("message {n}: {e}")))?;
        let topic = &m.channel.topic;
        let ty = m
            .channel
            .schema
            .as_ref()
            .map(|s| s.name.as_str())
            .unwrap_or("");
        if m.channel.message_encoding != "cdr" || m.data.len() < 4 {
            continue;
        }
        let body = &m.data[4..];
        if topic.ends_with("hand_pose") && ty == "geometry_msgs/msg/PoseStamped" {
            match cdr_encoding::from_bytes::<PoseStamped, LittleEndian>(body) {
                Ok((p, _)) => {
                    let Some(t) = time::to_ns(p.header.stamp) else {
                        warnings.push(format!("{topic} message {n}: bad stamp, skipped"));
                        continue;
                    };
                    let v = DVec3::new(p.pose.position.x, p.pose.position.y, p.pose.position.z);
                    if !v.is_finite() {
                        warnings.push(format!("{topic} message {n}: non-finite position, skipped"));
                        continue;
                    }
                    poses.push((t, v));
                }
                Err(e) => {
                    return Err(file_err(
                        path,
                        format!("{topic} message {n} does not decode as PoseStamped: {e}"),
                    ))
                }
            }
        } else if topic.ends_with("goals") && ty == "geometry_msgs/msg/PoseArray" {
            if let Ok((g, _)) = cdr_encoding::from_bytes::<PoseArray, LittleEndian>(body) {
                goals = g
                    .poses
                    .iter()
                    .map(|p| DVec3::new(p.position.x, p.position.y, p.position.z))
                    .collect();
            }
        }
    }
    if poses.is_empty() {
        return Err(file_err(
            path,
            "no geometry_msgs/msg/PoseStamped on a hand_pose topic",
        ));
    }
    poses.sort_by_key(|(t, _)| *t);
    let origin = poses[0].0;
    let mut seg = Segmenter::new(SegmentOptions::default());
    let mut set = DemoSet {
        dim: 3,
        demos: Vec::new(),
        warnings,
    };
    let keep = |s: crate::workflow::segment::Segment, set: &mut DemoSet| {
        let end = s.positions.last().copied().unwrap_or_default();
        let near = goals
            .iter()
            .map(|g| g.distance(end))
            .fold(f64::INFINITY, f64::min);
        if !goals.is_empty() && near > goal_radius {
            return;
        }
        let velocities = forward_differences(&s.times, &s.positions);
        set.demos.push(Demonstration {
            index: set.demos.len(),
            times: s.times,
            positions: s.positions,
            velocities,
        });
    };
    for (t, p) in poses {
        if let Some(SegmentEvent::Finished(s)) = seg.push((t - origin) as f64 * 1e-9, p, 0) {
            keep(s, &mut set);
        }
    }
    if let Some(SegmentEvent::Finished(s)) = seg.finish() {
        keep(s, &mut set);
    }
    if set.demos.is_empty() {
        return Err(file_err(
            path,
            "the hand poses hold no approach (the hand never came to rest at a goal)",
        ));
    }
    Ok(set)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cdr_has_the_encapsulation_header_and_round_trips() {
        let p = PoseStamped {
            header: Header {
                stamp: shared_intent_ros2::msgs::Time { sec: 3, nanosec: 4 },
                frame_id: "world".into(),
            },
            ..PoseStamped::default()
        };
        let b = cdr(&p).unwrap();
        assert_eq!(&b[..4], &[0, 1, 0, 0]);
        let (back, _) = cdr_encoding::from_bytes::<PoseStamped, LittleEndian>(&b[4..]).unwrap();
        assert_eq!(back, p);
        for ty in [
            "PoseStamped",
            "PoseArray",
            "TwistStamped",
            "Float64MultiArray",
        ] {
            let (name, text) = schema(ty).unwrap();
            assert!(name.ends_with(ty));
            assert!(!text.contains("MSG: builtin_interfaces/Time\n") || text.contains("int32 sec"));
        }
    }
}
