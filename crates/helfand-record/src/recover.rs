//! Rewrites a truncated (or otherwise damaged) recording as a valid one holding every complete event.

use crate::error::RecordError;
use crate::format::Topic;
use crate::format::{CollisionBatch, EndReason};
use crate::reader::{read_start, Raw};
use crate::sink::{McapSink, RecordingStats, SinkOptions};
use std::path::Path;

/// What `recover` did.
#[derive(Debug, Clone)]
pub struct RecoverReport {
    pub stats: RecordingStats,
    /// Why reading the input stopped: `None` if it was read to its end.
    pub input_problem: Option<String>,
}

/// Writes every complete event of `broken` into a new recording `out`, which must not exist yet
/// (see [`recover_with`]).
pub fn recover(broken: &Path, out: &Path) -> Result<RecoverReport, RecordError> {
    recover_with(broken, out, false)
}

/// [`recover`], replacing an existing `out` if `overwrite` (never the input itself). `out` is
/// written under a temporary name and renamed when complete.
pub fn recover_with(
    broken: &Path,
    out: &Path,
    overwrite: bool,
) -> Result<RecoverReport, RecordError> {
    if broken
        .canonicalize()
        .ok()
        .is_some_and(|b| out.canonicalize().ok() == Some(b))
    {
        return Err(RecordError::write(
            out,
            "the output must be a different file than the input",
        ));
    }
    let (_, json, mut stream) = read_start(broken)?;
    let options = SinkOptions {
        max_flush_interval: None,
        overwrite,
        ..SinkOptions::default()
    };
    let mut sink = McapSink::create_with_json(out, &json, options)?;
    let mut input_problem = None;
    loop {
        let r = stream.next_with(&mut |raw| {
            let Raw::Message {
                topic: Some(topic),
                log_time,
                data,
            } = raw
            else {
                return Ok(());
            };
            match topic {
                Topic::Collisions => {
                    let b = CollisionBatch::decode(data).map_err(|e| {
                        RecordError::malformed(broken, format!("collision batch: {e}"))
                    })?;
                    sink.write_batch_raw(&b, data, log_time)
                }
                Topic::Snapshot => {
                    let s = crate::format::RecordedSnapshot::decode(data)
                        .map_err(|e| RecordError::malformed(broken, format!("snapshot: {e}")))?;
                    sink.write_snapshot_raw(s.snapshot.time, data, log_time)
                }
                // the sink writes its own run description and run end
                Topic::Run | Topic::RunEnd => Ok(()),
                // every other channel is copied as it is
                topic => sink.write_raw(topic, data, log_time),
            }
        });
        match r {
            None => break,
            Some(Ok(())) => {}
            Some(Err(e @ RecordError::Write { .. })) | Some(Err(e @ RecordError::Io { .. })) => {
                return Err(e)
            }
            Some(Err(e)) => {
                input_problem = Some(e.to_string());
                break;
            }
        }
    }
    let stats = sink.finish(EndReason::Recovered)?;
    Ok(RecoverReport {
        stats,
        input_problem,
    })
}
