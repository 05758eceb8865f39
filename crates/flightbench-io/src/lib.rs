//! flightbench-io — files and processes, shared by every command of the bench: the check that
//! an output never destroys an input or a campaign's own file ([`clobber`]) and the stop
//! signals of long-running commands ([`signals`]).

pub mod clobber;
pub mod signals;
