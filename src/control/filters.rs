//! Second-order reference and command filters (MODEL.md §5.5, eq. (29)).
