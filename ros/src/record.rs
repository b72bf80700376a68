//! MCAP recordings of a camera's frames that ROS tooling and Foxglove open: the `ros1`
//! profile, `ros1msg` schemas (each message's full definition, as rosbag stores it) and
//! `ros1`-encoded `/<rover>/camera/image` and `/<rover>/camera/info`, and each frame's labels
//! as JSON on `/<rover>/camera/labels` (`json` encoding, a JSON Schema).
//!
//! The file is written beside its final name and renamed there when [`Recording::finish`]
//! succeeds: a failed or interrupted run leaves no half-written recording.

use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use rosrust::{Message, Time};

use crate::convert::time_ns;
use crate::msgs::sensor_msgs;
use crate::{Error, Result};

/// The JSON Schema of the labels channel: the object `swarmcam render --labels` writes (`swarmcam_core::labels::FrameLabels`).
const LABELS_SCHEMA: &str = r#"{"$schema":"https://json-schema.org/draft/2020-12/schema","title":"swarmcam frame labels","type":"object","required":["swarmcam_version","pose","camera","shot","tags"],"properties":{"tags":{"type":"array"}}}"#;

/// The labels' schema name.
const LABELS_SCHEMA_NAME: &str = "swarmcam/FrameLabels";

/// An MCAP file being written.
pub struct Recording {
    writer: Option<mcap::Writer<BufWriter<File>>>,
    path: PathBuf,
    partial: PathBuf,
    schemas: HashMap<String, u16>,
    channels: HashMap<String, u16>,
    sequence: u32,
    messages: u64,
}

impl Recording {
    /// Starts a recording that becomes `path` when finished (an existing file there is
    /// replaced only then).
    pub fn create(path: &Path) -> Result<Self> {
        let name = path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| "recording.mcap".into());
        // Hidden and named as swarmcam's other temporaries (`.NAME.tmpPID`), which a dataset's
        // `--resume` clears.
        let partial = path.with_file_name(format!(".{name}.tmp{}", std::process::id()));
        let fail = |reason: String| Error::Mcap {
            path: path.to_path_buf(),
            reason,
        };
        let file = File::create(&partial).map_err(|e| fail(e.to_string()))?;
        let writer = mcap::WriteOptions::new()
            .profile("ros1")
            .library(concat!("swarmcam ", env!("CARGO_PKG_VERSION")))
            .create(BufWriter::new(file))
            .map_err(|e| fail(e.to_string()))?;
        Ok(Recording {
            writer: Some(writer),
            path: path.to_path_buf(),
            partial,
            schemas: HashMap::new(),
            channels: HashMap::new(),
            sequence: 0,
            messages: 0,
        })
    }

    fn fail(&self, reason: impl std::fmt::Display) -> Error {
        Error::Mcap {
            path: self.path.clone(),
            reason: reason.to_string(),
        }
    }

    fn writer(&mut self) -> Result<&mut mcap::Writer<BufWriter<File>>> {
        let path = self.path.clone();
        self.writer.as_mut().ok_or(Error::Mcap {
            path,
            reason: "the recording is already finished".into(),
        })
    }

    /// The channel of `topic`, added with its schema on first use.
    fn channel(
        &mut self,
        topic: &str,
        schema: (String, &'static str, String),
        encoding: &str,
    ) -> Result<u16> {
        if let Some(&id) = self.channels.get(topic) {
            return Ok(id);
        }
        let (name, schema_encoding, data) = schema;
        let schema_id = match self.schemas.get(&name) {
            Some(&id) => id,
            None => {
                let id = self
                    .writer()?
                    .add_schema(&name, schema_encoding, data.as_bytes())
                    .map_err(|e| self.fail(e))?;
                self.schemas.insert(name, id);
                id
            }
        };
        let mut metadata = BTreeMap::new();
        if encoding == "ros1" {
            metadata.insert("callerid".to_string(), "/swarmcam".to_string());
        }
        let id = self
            .writer()?
            .add_channel(schema_id, topic, encoding, &metadata)
            .map_err(|e| self.fail(e))?;
        self.channels.insert(topic.to_string(), id);
        Ok(id)
    }

    fn write(&mut self, channel_id: u16, stamp: Time, data: &[u8]) -> Result<()> {
        let t = time_ns(stamp);
        let header = mcap::records::MessageHeader {
            channel_id,
            sequence: self.sequence,
            log_time: t,
            publish_time: t,
        };
        self.sequence = self.sequence.wrapping_add(1);
        self.messages += 1;
        self.writer()?
            .write_to_known_channel(&header, data)
            .map_err(|e| self.fail(e))
    }

    /// Writes a ROS 1 message on `topic` at `stamp`.
    pub fn ros_message<T: Message>(&mut self, topic: &str, stamp: Time, msg: &T) -> Result<()> {
        let schema = (T::msg_type(), "ros1msg", T::msg_definition());
        let id = self.channel(topic, schema, "ros1")?;
        let mut data = Vec::new();
        msg.encode(&mut data).map_err(|e| self.fail(e))?;
        self.write(id, stamp, &data)
    }

    /// Writes one camera frame of `rover`: its image, its camera info and its labels (JSON).
    pub fn camera_frame(
        &mut self,
        rover: &str,
        image: &sensor_msgs::Image,
        info: &sensor_msgs::CameraInfo,
        labels_json: &[u8],
    ) -> Result<()> {
        let stamp = image.header.stamp;
        self.ros_message(&format!("/{rover}/camera/image"), stamp, image)?;
        self.ros_message(&format!("/{rover}/camera/info"), stamp, info)?;
        let schema = (
            LABELS_SCHEMA_NAME.to_string(),
            "jsonschema",
            LABELS_SCHEMA.to_string(),
        );
        let id = self.channel(&format!("/{rover}/camera/labels"), schema, "json")?;
        self.write(id, stamp, labels_json)
    }

    /// Messages written so far.
    pub fn messages(&self) -> u64 {
        self.messages
    }

    /// Writes the summary and index, and moves the file to its name.
    pub fn finish(mut self) -> Result<PathBuf> {
        let result = match self.writer.take() {
            Some(mut w) => w.finish().map(|_| w.into_inner()).map_err(|e| self.fail(e)),
            None => return Err(self.fail("the recording is already finished")),
        };
        let file = result?;
        let file = file.into_inner().map_err(|e| self.fail(e.error()))?;
        file.sync_all().map_err(|e| self.fail(e))?;
        std::fs::rename(&self.partial, &self.path).map_err(|e| self.fail(e))?;
        Ok(self.path.clone())
    }
}

impl Drop for Recording {
    fn drop(&mut self) {
        // Not finished: leave nothing behind.
        if self.writer.take().is_some() {
            let _ = std::fs::remove_file(&self.partial);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::convert;
    use rosrust::RosMsg;

    #[test]
    fn a_recording_reads_back_with_the_mcap_reader() {
        let dir = std::env::temp_dir().join(format!("swarmcam-mcap-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("a.mcap");
        let mut rec = Recording::create(&path).unwrap();
        let stamp = convert::time_from_secs(1.25);
        let image = sensor_msgs::Image {
            header: convert::header(1, stamp, "achilles/camera_link"),
            height: 2,
            width: 1,
            encoding: "rgb8".into(),
            is_bigendian: 0,
            step: 3,
            data: vec![1, 2, 3, 4, 5, 6],
        };
        let info = sensor_msgs::CameraInfo {
            header: image.header.clone(),
            ..Default::default()
        };
        rec.camera_frame("achilles", &image, &info, br#"{"tags":[]}"#)
            .unwrap();
        assert!(!path.exists(), "written beside the name until finished");
        rec.finish().unwrap();
        let bytes = std::fs::read(&path).unwrap();
        let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
        let mut topics: Vec<_> = summary
            .channels
            .values()
            .map(|c| (c.topic.clone(), c.message_encoding.clone()))
            .collect();
        topics.sort();
        assert_eq!(
            topics,
            [
                ("/achilles/camera/image".into(), "ros1".into()),
                ("/achilles/camera/info".into(), "ros1".into()),
                ("/achilles/camera/labels".into(), "json".into()),
            ]
        );
        let messages: Vec<_> = mcap::MessageStream::new(&bytes)
            .unwrap()
            .collect::<Result<_, _>>()
            .unwrap();
        assert_eq!(messages.len(), 3);
        let img = messages
            .iter()
            .find(|m| m.channel.topic == "/achilles/camera/image")
            .unwrap();
        assert_eq!(img.log_time, 1_250_000_000);
        let schema = img.channel.schema.as_ref().unwrap();
        assert_eq!(
            (schema.name.as_str(), schema.encoding.as_str()),
            ("sensor_msgs/Image", "ros1msg")
        );
        assert!(String::from_utf8_lossy(&schema.data).contains("MSG: std_msgs/Header"));
        let back = sensor_msgs::Image::decode(&img.data[..]).unwrap();
        assert_eq!(back, image);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn an_unfinished_recording_leaves_nothing() {
        let dir = std::env::temp_dir().join(format!("swarmcam-mcap-drop-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("b.mcap");
        drop(Recording::create(&path).unwrap());
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 0);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
