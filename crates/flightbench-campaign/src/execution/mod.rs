//! Running a campaign: the parallel runner ([`runner`]), retention of selected runs
//! ([`retain`]), the directory lock ([`lock`]) and the merge of shards ([`merge`]).
//!
//! Execution returns an outcome and never renders: the report is written by
//! [`crate::report`], which the callers ([`crate::run_campaign`], [`crate::merge_shards`])
//! invoke right after.

pub mod lock;
pub mod merge;
pub mod retain;
pub mod runner;
