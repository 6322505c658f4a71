//! Irradiance-vector grids baked by a path tracer (being written).
