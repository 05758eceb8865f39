//! What a campaign directory holds and how it is read and written: the manifest, the journal
//! and the shard ([`output`]), the one validation of a directory ([`directory`]), a run's
//! record ([`record`]) and the trace store ([`traces`]).

pub mod directory;
pub mod output;
pub mod record;
pub mod traces;
