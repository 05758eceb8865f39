//! Telemetry: every channel of a run to an MCAP file (protobuf, Foxglove-ready), and reading
//! such files back (inspection, CSV export, tests).
//!
//! * [`topics`] — the channel registry; a message path like `/plant/state.alpha_deg` is the
//!   one name of a signal everywhere.
//! * `proto` — the generated protobuf types of `schemas/` (private); [`convert`] — the
//!   hand-written Frame → message conversions; together the only code that touches wire types.
//! * [`writer`] — [`McapSink`], a [`flightbench_core::sim::runner::Sink`] that writes zstd-chunked,
//!   fully indexed files with provenance ([`provenance`]) and Foxglove extras (frame
//!   transforms, a scene, log events). The file goes through the bench's output rule
//!   ([`flightbench_io::output`]): a regular file is written beside its name and renamed into
//!   place when complete, a special file (`/dev/null`, a FIFO) is written in place (the
//!   writer never seeks). I/O errors are errors, never panics: the file is written through a
//!   guard (`guard`) that keeps the first error from it, and a failed file's temporary is
//!   removed. `container` is the MCAP writer underneath, the bench's own: messages are framed
//!   into chunks on the simulating thread, and the chunks are compressed and written on a
//!   second one.
//! * `live` (behind the cargo feature `live`) — the same channels streamed to the Foxglove
//!   app while a run flies (Foxglove WebSocket protocol), paced at real time.
//! * [`read`] — the bench's own reader: streaming, CRC-checked, panic-free (memory bounded by a
//!   chunk), strict or recovering what a truncated file holds (the `mcap` crate only parses
//!   single records for it); [`export`] — message paths and CSV, streamed; [`mod@recover`] — a
//!   valid, indexed file from a truncated or damaged one.
//! * [`golden`] — golden-trace regression: checked-in goldens, comparison, diff reports, bless.
//!
//! The crate root re-exports what a user needs: the sink and its options, reading, recovery,
//! export and the errors.
//!
//! ```no_run
//! use flightbench_core::sim::runner::{run, RunOptions};
//! use flightbench_core::sim::scenario::Scenario;
//! use flightbench_telemetry::{McapOptions, McapSink, Provenance, RunEnd};
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let sc = Scenario::load("herbst-case1", &[])?;
//! let path = std::path::Path::new("runs/herbst-case1.mcap");
//! let mut sink = McapSink::create(path, false, &sc, &Provenance::of_scenario(&sc), McapOptions::default())?;
//! let result = run(&sc, &RunOptions::default(), &mut [&mut sink]);
//! let end = match &result {
//!     Ok(r) => RunEnd::of(r),
//!     Err(e) => RunEnd::Failed(e.to_string()),
//! };
//! sink.finish_file(&end)?; // always, also after a divergence
//! let file = flightbench_telemetry::read::read_file(path)?;
//! assert!(file.statistics.message_count > 0);
//! # Ok(()) }
//! ```

mod container;
pub mod convert;
pub mod error;
pub mod export;
pub mod golden;
mod guard;
#[cfg(feature = "live")]
pub mod live;
mod proto;
pub mod provenance;
pub mod read;
pub mod recover;
pub mod schema_check;
pub mod topics;
pub mod trace;
pub mod writer;

pub use error::TelemetryError;
pub use export::{CsvExport, MessagePath};
pub use golden::GoldenError;
pub use provenance::Provenance;
pub use read::{read_bytes, read_file, scan, scan_file, Contents, McapFile, Mode, Visitor};
pub use recover::{recover, Recovery};
pub use writer::{ChannelSink, McapOptions, McapSink, RunEnd, WithoutFile, WriteSummary};
