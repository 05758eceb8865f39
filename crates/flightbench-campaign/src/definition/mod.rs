//! What a campaign is: the spec ([`spec`]), the dispersed parameters ([`dispersion`]), the
//! per-run random streams ([`seed`]) and the typed metric names ([`metric`]).

pub mod dispersion;
pub mod metric;
pub mod seed;
pub mod spec;
