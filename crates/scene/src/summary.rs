//! summary (being written).
