//! The wgpu renderer shared by the viewer, headless renders, image tests and
//! benchmarks: direct light per frame with shadow maps, indirect light from
//! the baked grids, normal detail from APO or atlas. Not built yet: this crate
//! has no API until the render issue lands.
