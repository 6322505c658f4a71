//! ivg's end-to-end tests, run by `cargo test --workspace` (this crate has
//! no code of its own; its tests are in `tests/tests/`):
//!
//! - `reference_images`: scenes drawn by the renderer against the images
//!   in `tests/reference/` (FLIP; `-actual` and `-difference` images are
//!   written beside a reference that fails, and `IVG_UPDATE_REFERENCES=1`
//!   rewrites them);
//! - `cornell`: bake → render → compare, the Cornell box scan against the
//!   path-traced reference of the same view;
//! - `survey`: a scan in survey coordinates, placed by a scene file, baked
//!   to grid files and drawn, against the same scene at the origin;
//! - `docs`: the design documents against the code (format versions, the
//!   crate map).
//!
//! GPU tests skip with a message on a machine without a graphics adapter
//! (`IVG_REQUIRE_GPU=1`, set by CI, fails them instead); tests that need the
//! shared scans skip without them (`IVG_REQUIRE_ASSETS=1` fails them). The
//! harness is `ivg_testdata::gpu`. Each crate's own tests stay beside its
//! code; the command line's round trips are `crates/cli/tests`, where Cargo
//! builds the `ivg` binary for them.
