//! [`McapLog`]: a live log of ROS 2 messages as MCAP, one message at a
//! time, as a node takes and sends them (`delayref ros2 --mcap`). Each
//! channel is a topic of one message type ([`RosType`]), in CDR with its
//! `ros2msg` schema, like [`write_run`](super::write_run)'s.

use std::collections::BTreeMap;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use mcap::records::{MessageHeader, Metadata};
use mcap::{Compression, WriteOptions, Writer};

use super::writer::cdr;
use super::McapError;
use crate::ros2_msgs::{self as messages, RosType};

/// A channel of a [`McapLog`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LogChannel {
    id: u16,
    index: usize,
}

/// A live MCAP log: channels added first, then messages in the order
/// they come, then [`finish`](Self::finish). zstd chunks, profile `ros2`.
pub struct McapLog {
    path: PathBuf,
    out: Writer<BufWriter<std::fs::File>>,
    /// The schemas added: `package/msg/Type` and its id.
    schemas: Vec<(String, u16)>,
    sequence: Vec<u32>,
    topics: Vec<String>,
}

impl McapLog {
    /// A new log at `path`.
    pub fn create(path: &Path) -> Result<Self, McapError> {
        let file = std::fs::File::create(path).map_err(|source| McapError::Create {
            path: path.to_path_buf(),
            source,
        })?;
        let out = WriteOptions::new()
            .compression(Some(Compression::Zstd))
            .profile("ros2")
            .library(concat!("delayref ", env!("CARGO_PKG_VERSION")))
            .create(BufWriter::new(file))
            .map_err(|source| McapError::Write {
                path: path.to_path_buf(),
                source,
            })?;
        Ok(Self {
            path: path.to_path_buf(),
            out,
            schemas: Vec::new(),
            sequence: Vec::new(),
            topics: Vec::new(),
        })
    }

    fn failed(&self, source: ::mcap::McapError) -> McapError {
        McapError::Write {
            path: self.path.clone(),
            source,
        }
    }

    /// A channel for `M` on `topic`.
    pub fn channel<M: RosType>(&mut self, topic: &str) -> Result<LogChannel, McapError> {
        let type_name = format!("{}/msg/{}", M::PACKAGE, M::NAME);
        let schema = match self.schemas.iter().find(|(n, _)| *n == type_name) {
            Some(&(_, id)) => id,
            None => {
                let all = messages::schemas();
                let (name, text) = all
                    .iter()
                    .find(|(n, _)| *n == type_name)
                    .expect("every RosType's schema is in messages::schemas");
                let r = self.out.add_schema(name, "ros2msg", text.as_bytes());
                let id = r.map_err(|e| self.failed(e))?;
                self.schemas.push((type_name, id));
                id
            }
        };
        let r = self.out.add_channel(schema, topic, "cdr", &BTreeMap::new());
        let id = r.map_err(|e| self.failed(e))?;
        self.sequence.push(0);
        self.topics.push(topic.to_string());
        Ok(LogChannel {
            id,
            index: self.sequence.len() - 1,
        })
    }

    /// `message` on `channel`, logged at `log_time` and published at
    /// `publish_time` (ns since the epoch: ROS time).
    pub fn write<M: RosType + serde::Serialize>(
        &mut self,
        channel: LogChannel,
        log_time: u64,
        publish_time: u64,
        message: &M,
    ) -> Result<(), McapError> {
        let data = cdr(message).map_err(|source| McapError::Encode {
            path: self.path.clone(),
            topic: self.topics[channel.index].clone(),
            source,
        })?;
        let sequence = &mut self.sequence[channel.index];
        *sequence += 1;
        let header = MessageHeader {
            channel_id: channel.id,
            sequence: *sequence,
            log_time,
            publish_time,
        };
        let r = self.out.write_to_known_channel(&header, &data);
        r.map_err(|e| self.failed(e))
    }

    /// Ends the log with the metadata record `name` (each value text).
    pub fn finish(
        mut self,
        name: &str,
        metadata: BTreeMap<String, String>,
    ) -> Result<(), McapError> {
        let meta = Metadata {
            name: name.into(),
            metadata,
        };
        let r = self.out.write_metadata(&meta);
        r.map_err(|e| self.failed(e))?;
        let r = self.out.finish();
        r.map_err(|e| self.failed(e)).map(|_| ())
    }
}
