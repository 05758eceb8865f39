//! Streaming metrics (MODEL.md §9).
