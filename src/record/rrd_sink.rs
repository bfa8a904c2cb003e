//! The sink `recording.rrd` is written through: the SDK's encoder straight into the file, on the
//! SDK's sink thread, keeping the first error for the caller.
//!
//! Rerun 0.36's own `FileSink` (`RecordingStreamBuilder::save`) writes on a thread of its own
//! that, on a write error, logs it and returns, leaving what is queued in its channel: a
//! flush queued behind the failing write is never answered, and `flush_blocking` waits for it
//! forever. A full disk hung `lipbench run`. Here a failed write is kept, later messages are
//! dropped, and every flush answers at once with the error; [`RrdOutput::finish`] writes the
//! footer and hands the writer back, or returns the first error.
//!
//! Encoding moves from the `FileSink`'s writer thread to the SDK's batcher-to-sink thread, which
//! only forwarded to it: the logging thread and the batcher keep their own threads, so the
//! pipeline has one stage fewer and as many in parallel.

use std::io::Write;
use std::sync::{Arc, Mutex, MutexGuard, PoisonError};
use std::time::Duration;

use rerun::external::re_log_encoding::{EncodeError, Encoder, EncodingOptions};
use rerun::log::LogMsg;
use rerun::sink::{LogSink, SinkFlushError};

/// What the sink and its owner share.
struct State<W: Write> {
    /// `None` once finished, or after the first error (whose writer is dropped unfinished).
    encoder: Option<Encoder<W>>,
    /// The first error, if any.
    error: Option<EncodeError>,
}

type Shared<W> = Arc<Mutex<State<W>>>;

fn lock<W: Write>(shared: &Shared<W>) -> MutexGuard<'_, State<W>> {
    // A panic while encoding (a bug) can leave at worst a stream cut short, which the caller's
    // footer check reports; the state itself changes by single assignments.
    shared.lock().unwrap_or_else(PoisonError::into_inner)
}

impl<W: Write> State<W> {
    /// Runs `op` on the encoder, keeping its first error; does nothing after one.
    fn with_encoder(&mut self, op: impl FnOnce(&mut Encoder<W>) -> Result<(), EncodeError>) {
        let Some(encoder) = self.encoder.as_mut() else {
            return;
        };
        if let Err(e) = op(encoder) {
            self.error.get_or_insert(e);
            // Dropping an encoder finishes it, which writes again; the writer is dropped as is.
            if let Some(encoder) = self.encoder.take() {
                drop(encoder.into_inner());
            }
        }
    }
}

/// A [`LogSink`] encoding every message into one writer.
pub(crate) struct RrdSink<W: Write + Send + 'static> {
    shared: Shared<W>,
}

/// The other end of an [`RrdSink`]: where its result is collected once the stream is dropped.
pub(crate) struct RrdOutput<W: Write + Send + 'static> {
    shared: Shared<W>,
}

/// A sink writing an `.rrd` stream into `writer` (its header at once), and its output.
pub(crate) fn rrd_sink<W: Write + Send + 'static>(
    writer: W,
) -> Result<(RrdSink<W>, RrdOutput<W>), EncodeError> {
    // The SDK's file sink's encoding: the local version, protobuf, LZ4-compressed.
    let encoder = Encoder::new_eager(
        re_build_info::CrateVersion::LOCAL,
        EncodingOptions::PROTOBUF_COMPRESSED,
        writer,
    )?;
    let shared = Arc::new(Mutex::new(State {
        encoder: Some(encoder),
        error: None,
    }));
    Ok((
        RrdSink {
            shared: Arc::clone(&shared),
        },
        RrdOutput { shared },
    ))
}

impl<W: Write + Send + 'static> LogSink for RrdSink<W> {
    fn send(&self, msg: LogMsg) {
        lock(&self.shared).with_encoder(|encoder| encoder.append(&msg).map(drop));
    }

    fn flush_blocking(&self, _timeout: Duration) -> Result<(), SinkFlushError> {
        let mut state = lock(&self.shared);
        state.with_encoder(Encoder::flush_blocking);
        match &state.error {
            Some(e) => Err(SinkFlushError::failed(e.to_string())),
            None => Ok(()),
        }
    }

    fn defers_finalization_to_shutdown(&self) -> bool {
        // The footer is written by [`RrdOutput::finish`], after the stream is dropped.
        true
    }
}

impl<W: Write + Send + 'static> RrdOutput<W> {
    /// Writes the stream's footer and returns the writer, flushed; or the first error of any
    /// write. Call it after the last handle of the recording stream is dropped (which joins the
    /// SDK's threads, so every message has reached the sink).
    pub(crate) fn finish(self) -> Result<W, EncodeError> {
        let mut state = lock(&self.shared);
        state.with_encoder(Encoder::finish);
        state.with_encoder(Encoder::flush_blocking);
        if let Some(e) = state.error.take() {
            return Err(e);
        }
        match state.encoder.take() {
            Some(encoder) => encoder.into_inner(),
            None => Err(EncodeError::AlreadyUnwrapped),
        }
    }
}

/// A writer that takes `room` bytes, then fails as a full disk does (for tests).
#[cfg(test)]
pub(crate) struct FullDisk {
    /// What was written.
    pub(crate) written: Vec<u8>,
    /// How much fits.
    pub(crate) room: usize,
}

#[cfg(test)]
impl Write for FullDisk {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = buf.len().min(self.room - self.written.len());
        if n == 0 && !buf.is_empty() {
            return Err(std::io::Error::from(std::io::ErrorKind::StorageFull));
        }
        self.written.extend_from_slice(&buf[..n]);
        Ok(n)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use rerun::{RecordingStream, RecordingStreamBuilder};

    use super::*;

    /// A recording stream into `writer` with a few rows logged, and the sink's output.
    fn stream<W: Write + Send + 'static>(writer: W) -> (RecordingStream, RrdOutput<W>) {
        let (sink, output) = rrd_sink(writer).unwrap();
        let rec = RecordingStreamBuilder::new("lipbench-test")
            .enabled(true)
            .set_sinks(vec![Box::new(sink) as Box<dyn LogSink>])
            .unwrap();
        for i in 0..200 {
            rec.set_duration_secs("time", f64::from(i) / 60.0);
            rec.log("/x", &rerun::Scalars::new([f64::from(i).sin()]))
                .unwrap();
        }
        (rec, output)
    }

    #[test]
    fn a_failed_write_is_kept_and_every_flush_answers_with_it() {
        let (rec, output) = stream(FullDisk {
            written: Vec::new(),
            room: 600,
        });
        // Rerun's own file sink waited here forever.
        for _ in 0..2 {
            let Err(SinkFlushError::Failed { message }) = rec.flush_blocking() else {
                panic!("the flush after a failed write succeeded");
            };
            assert!(message.contains("no storage space"), "{message}");
        }
        drop(rec);
        match output.finish() {
            Err(EncodeError::Write(e)) => assert_eq!(e.kind(), std::io::ErrorKind::StorageFull),
            Err(e) => panic!("another error: {e}"),
            Ok(_) => panic!("finished after a failed write"),
        }
    }

    #[test]
    fn finish_writes_a_footer_the_reader_accepts() {
        let (rec, output) = stream(Vec::new());
        rec.flush_blocking().unwrap();
        drop(rec);
        let bytes = output.finish().unwrap();
        let path =
            std::env::temp_dir().join(format!("lipbench-rrd-sink-{}.rrd", std::process::id()));
        std::fs::write(&path, &bytes).unwrap();
        let checked = crate::record::rrd::check_footer(&path);
        std::fs::remove_file(&path).unwrap();
        checked.unwrap();
    }
}
