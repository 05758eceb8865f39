//! flightbench-io — files and processes, shared by every command of the bench: the one output
//! rule ([`output`]), the check that an output never destroys an input or a campaign's own file
//! ([`clobber`], with the campaign's files named once in [`campaign_files`]) and the stop
//! signals of long-running commands ([`signals`]).

pub mod campaign_files;
pub mod clobber;
pub mod output;
pub mod signals;

pub use output::{OutputError, OutputFile, Target};
