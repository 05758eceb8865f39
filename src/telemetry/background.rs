//! Logging on a second thread: the simulation hands each frame over a bounded queue to a
//! thread that owns the [`McapSink`] — filling, encoding, compressing and writing happen there,
//! so on a machine with a free core the logged run costs little more than the simulation
//! (README, Telemetry: cost of full logging).
//!
//! The frames travel in boxes that come back to the simulating thread for reuse, so a frame is
//! copied once into its box and nothing is allocated per step once the queue is primed. The
//! file is byte for byte the one the sink writes on the simulating thread: the worker sees the
//! same frames in the same order (`tests/telemetry_round_trip.rs`). Errors stay where the sink
//! keeps them — the first one stops logging and [`McapSink::finish`] reports it — and a worker
//! that died is an error naming the file, never a hang or a lost report.

use super::error::TelemetryError;
use super::writer::McapSink;
use crate::sim::closed_loop::Frame;
use crate::sim::runner::Sink;
use std::io::{Seek, Write};
use std::sync::mpsc::{self, Receiver, Sender, SyncSender};
use std::thread::JoinHandle;

/// Frames in flight between the simulation and the writer thread.
const QUEUE_FRAMES: usize = 64;

/// A [`McapSink`] running on its own thread; a [`Sink`] for the runner.
pub struct BackgroundSink<W: Write + Seek + Send + 'static> {
    to_worker: Option<SyncSender<Box<Frame>>>,
    spare: Receiver<Box<Frame>>,
    worker: Option<JoinHandle<McapSink<W>>>,
    name: std::path::PathBuf,
}

impl<W: Write + Seek + Send + 'static> McapSink<W> {
    /// Move the sink to a writer thread of its own (named `mcap-writer`).
    pub fn in_background(self) -> Result<BackgroundSink<W>, TelemetryError> {
        let name = self.name().to_path_buf();
        let (to_worker, frames) = mpsc::sync_channel::<Box<Frame>>(QUEUE_FRAMES);
        let (give_back, spare): (Sender<Box<Frame>>, _) = mpsc::channel();
        let worker = std::thread::Builder::new()
            .name(String::from("mcap-writer"))
            .spawn(move || {
                let mut sink = self;
                for frame in frames {
                    sink.observe(&frame);
                    // The simulating thread may have stopped taking boxes back: not an error.
                    let _ = give_back.send(frame);
                }
                sink
            })
            .map_err(|e| TelemetryError::io(&name, e))?;
        Ok(BackgroundSink {
            to_worker: Some(to_worker),
            spare,
            worker: Some(worker),
            name,
        })
    }
}

impl<W: Write + Seek + Send + 'static> BackgroundSink<W> {
    /// Wait until every frame handed over is logged and take the sink back (to finish it).
    pub fn join(mut self) -> Result<McapSink<W>, TelemetryError> {
        self.to_worker = None; // ends the worker's loop
        let worker = self.worker.take().ok_or(TelemetryError::Finished)?;
        worker.join().map_err(|panic| TelemetryError::Worker {
            path: self.name.clone(),
            reason: panic
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| panic.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| String::from("the writer thread panicked")),
        })
    }
}

impl<W: Write + Seek + Send + 'static> Sink for BackgroundSink<W> {
    fn observe(&mut self, frame: &Frame) {
        let Some(tx) = &self.to_worker else { return };
        let boxed = match self.spare.try_recv() {
            Ok(mut b) => {
                *b = *frame;
                b
            }
            Err(_) => Box::new(*frame),
        };
        // A worker that is gone has panicked; `join` reports it.
        if tx.send(boxed).is_err() {
            self.to_worker = None;
        }
    }
}

impl<W: Write + Seek + Send + 'static> Drop for BackgroundSink<W> {
    /// An abandoned sink (an error elsewhere) still stops its thread; the sink it returns is
    /// dropped, which removes a partial file.
    fn drop(&mut self) {
        self.to_worker = None;
        if let Some(w) = self.worker.take() {
            let _ = w.join();
        }
    }
}
