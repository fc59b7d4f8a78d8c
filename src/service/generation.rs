//! Walk generation for the HTTP layer: the subject's active model and stored skeleton produce a walk
//! on the CPU pool, written frame by frame into a channel the response streams from.

use super::{Principal, Scope, Service, ServiceError, walks};
use crate::generation::{GenerateOptions, Method, generate};
use crate::mocap::bvh::BvhWriter;
use crate::mocap::{AmcWriter, AngleUnit, PositionsFormat, PositionsWriter};
use bytes::Bytes;
use std::io::{self, Write};
use tokio::sync::mpsc;

/// Output format of a generated walk.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WalkFormat {
    /// AMC for the subject's skeleton.
    Amc,
    /// BVH with the subject's hierarchy.
    Bvh,
    /// A header line, then one JSON line of joint positions (metres) per frame.
    Ndjson,
}

impl WalkFormat {
    /// The response content type.
    pub fn content_type(self) -> &'static str {
        match self {
            WalkFormat::Amc | WalkFormat::Bvh => "text/plain; charset=utf-8",
            WalkFormat::Ndjson => "application/x-ndjson",
        }
    }
}

/// What to generate.
#[derive(Debug, Clone, Copy)]
pub struct GenerateRequest {
    /// Gait cycles (1 to 50).
    pub cycles: usize,
    /// Seed: the same seed gives the same walk.
    pub seed: u64,
    /// The paper's generator or ours.
    pub method: Method,
    /// Output format.
    pub format: WalkFormat,
}

/// A walk being generated: chunks of the encoded file, in order; an `Err` ends the stream early.
pub struct WalkStream {
    /// Active model version the walk comes from.
    pub model_version: i64,
    /// Frames the walk will have.
    pub frames: usize,
    /// Encoded chunks.
    pub chunks: mpsc::Receiver<Result<Bytes, io::Error>>,
}

/// Bytes per chunk sent to the client.
const CHUNK_BYTES: usize = 16 * 1024;

/// A `Write` that sends full chunks down a channel (blocking; run it off the async runtime).
struct ChannelWriter {
    sender: mpsc::Sender<Result<Bytes, io::Error>>,
    buffer: Vec<u8>,
}

impl ChannelWriter {
    fn send(&mut self) -> io::Result<()> {
        if self.buffer.is_empty() {
            return Ok(());
        }
        let chunk = Bytes::from(std::mem::take(&mut self.buffer));
        self.sender
            .blocking_send(Ok(chunk))
            .map_err(|_| io::Error::new(io::ErrorKind::BrokenPipe, "the client went away"))
    }
}

impl Write for ChannelWriter {
    fn write(&mut self, data: &[u8]) -> io::Result<usize> {
        self.buffer.extend_from_slice(data);
        if self.buffer.len() >= CHUNK_BYTES {
            self.send()?;
        }
        Ok(data.len())
    }

    fn flush(&mut self) -> io::Result<()> {
        self.send()
    }
}

impl Service {
    /// Starts generating a walk in `subject_id`'s style; frames stream as they are written.
    pub async fn generate_walk(
        &self,
        who: &Principal,
        subject_id: &str,
        request: GenerateRequest,
    ) -> Result<WalkStream, ServiceError> {
        who.require(Scope::Generate)?;
        if !(1..=50).contains(&request.cycles) {
            return Err(ServiceError::invalid("cycles", "must be between 1 and 50"));
        }
        let registered = self.active_model(subject_id).await?;
        let asf = self
            .store()
            .subject_skeleton(subject_id)
            .await?
            .ok_or_else(|| {
                ServiceError::NotReady(format!("subject `{subject_id}` has no stored skeleton"))
            })?;
        let skeleton = walks::read_skeleton(&asf, &self.config().walks)?;
        let options = GenerateOptions::new(request.cycles, request.seed, request.method);
        let model = registered.clone();
        let walk = self
            .cpu
            .run(move || {
                let input = model.model.generation_input(&skeleton)?;
                let walk = generate(input, &options)?;
                Ok::<_, Box<dyn std::error::Error + Send + Sync>>((walk, skeleton))
            })
            .await?
            .map_err(|e| ServiceError::NotReady(e.to_string()))?;
        let (walk, skeleton) = walk;
        let frames = walk.len();
        let (sender, chunks) = mpsc::channel(8);
        let version = registered.version;
        let subject = registered.subject_id.clone();
        let admission = self.cpu.admit()?;
        tokio::spawn(async move {
            let outcome = admission
                .run(move || {
                    let mut out = ChannelWriter {
                        sender: sender.clone(),
                        buffer: Vec::with_capacity(CHUNK_BYTES * 2),
                    };
                    let result =
                        write_walk(&mut out, walk, &skeleton, &subject, version, request.format);
                    if let Err(error) = result.and_then(|()| out.flush()) {
                        let _ = sender.blocking_send(Err(error));
                    }
                })
                .await;
            if let Err(error) = outcome {
                tracing::warn!(%error, "walk generation stopped");
            }
        });
        Ok(WalkStream {
            model_version: version,
            frames,
            chunks,
        })
    }
}

fn write_walk(
    out: &mut ChannelWriter,
    walk: crate::generation::GeneratedWalk,
    skeleton: &crate::mocap::Skeleton,
    subject: &str,
    version: i64,
    format: WalkFormat,
) -> io::Result<()> {
    let (layout, rate, frames) = (walk.layout.clone(), walk.frame_rate_hz, walk.len());
    let bvh = |e: crate::mocap::bvh::BvhError| io::Error::other(e.to_string());
    match format {
        WalkFormat::Amc => {
            let comments = vec![format!(
                "generated by gaitkeeper from {subject} model version {version}"
            )];
            let mut writer = AmcWriter::new(out, layout, AngleUnit::Degrees, &comments)?;
            for (index, frame) in walk.enumerate() {
                writer.write_frame(index as u64 + 1, &frame)?;
            }
            writer.finish()?;
        }
        WalkFormat::Bvh => {
            let mut writer =
                BvhWriter::new(out, skeleton, &layout, AngleUnit::Degrees, rate, frames)
                    .map_err(bvh)?;
            for frame in walk {
                writer.write_frame(&frame).map_err(bvh)?;
            }
            writer.finish().map_err(bvh)?;
        }
        WalkFormat::Ndjson => {
            let mut writer = PositionsWriter::new(
                out,
                skeleton,
                &layout,
                AngleUnit::Degrees,
                rate,
                frames,
                PositionsFormat::Ndjson,
            )?;
            for frame in walk {
                writer.write_frame(&frame)?;
            }
            writer.finish()?;
        }
    }
    Ok(())
}
