//! default_scene (being written).
