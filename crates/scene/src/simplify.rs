//! simplify (being written).
