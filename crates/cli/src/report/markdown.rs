//! The report's text and plots. Layout of `report.md`:
//!
//! - a header: when, how long, the machine, the adapter, the settings and
//!   the command that reproduces the report;
//! - per scene: Table 1 (sizes and precomputation time), Figure 2 (detail
//!   build times), Table 2 (ms per frame per mode), Figure 4 (baking on
//!   simplified vs full geometry, ΔE), renders against the path-traced
//!   reference (FLIP, ΔE, with images), then the bake's own statistics and
//!   any warnings.
//!
//! Every ivg figure stands beside the paper's, with a plain verdict
//! ([`verdict`]) so a reader sees at once where ivg is ahead or behind.

use std::fmt::Write as _;
use std::path::Path;

use anyhow::Result;
use ivg_bake::accuracy::{ErrorSplit, ErrorsByObject, NormalClass, RelativeError};
use ivg_grid::basis::Basis;
use ivg_measure::plot::{self, BarChart, Point, Series};

use super::paper::{Figure, METHOD};
use super::{SceneResults, Settings};
use crate::machine::Machine;

const MIB: f64 = 1024.0 * 1024.0;

fn mib(bytes: f64) -> String {
    if bytes < MIB {
        format!("{:.1} KiB", bytes / 1024.0)
    } else {
        format!("{:.1} MiB", bytes / MIB)
    }
}

fn seconds(s: f64) -> String {
    if s < 0.1 {
        format!("{:.1} ms", s * 1e3)
    } else if s < 10.0 {
        format!("{s:.2} s")
    } else if s < 120.0 {
        format!("{s:.1} s")
    } else {
        format!("{:.1} min", s / 60.0)
    }
}

/// `871306` as `871,306`.
fn count(n: impl Into<u64>) -> String {
    let digits = n.into().to_string();
    let mut out = String::new();
    for (i, c) in digits.chars().enumerate() {
        if i > 0 && (digits.len() - i) % 3 == 0 {
            out.push(',');
        }
        out.push(c);
    }
    out
}

/// Where `ours` stands against `paper`, when lower is better. A time or a
/// size that is zero, negative or not a number was not measured (a step that
/// did not run, a timer without a reading): that is no verdict, not "ahead".
fn verdict(ours: f64, paper: Figure) -> String {
    let (best, worst) = if paper.low == paper.high {
        ("the paper's figure", "the paper's figure")
    } else {
        ("the paper's best", "the paper's worst")
    };
    if !(ours.is_finite() && ours > 0.0) {
        "not measured".into()
    } else if ours < paper.low {
        format!("ahead: {best} is {:.1}× this", paper.low / ours)
    } else if ours > paper.high {
        format!("**behind**: {:.1}× {worst}", ours / paper.high)
    } else {
        "within the paper's range".into()
    }
}

/// Today's date and time in UTC, `YYYY-MM-DD HH:MM`.
fn utc_now() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    let (days, rem) = (secs / 86_400, secs % 86_400);
    // Days since 1970-01-01 to a civil date (Hinnant's algorithm).
    let z = days as i64 + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!(
        "{year:04}-{month:02}-{day:02} {:02}:{:02} UTC",
        rem / 3600,
        rem % 3600 / 60
    )
}

/// The whole report.
pub(super) fn write(
    results: &[SceneResults],
    settings: &Settings,
    machine: &Machine,
    total_seconds: f64,
) -> String {
    let mut md = String::new();
    let adapter = results.first().map_or("(none)", |r| r.adapter.as_str());
    let _ = writeln!(md, "# ivg report: the paper's results, measured\n");
    let _ = writeln!(
        md,
        "Pacanowski et al., *Compact Structures for Interactive Global Illumination on \
         Large Cultural Objects* (VAST 2008), reproduced with ivg {}. Generated {} in {}; \
         every figure below was measured in that run.\n",
        env!("CARGO_PKG_VERSION"),
        utc_now(),
        seconds(total_seconds)
    );
    let _ = writeln!(md, "- **Machine**: {}", machine.summary());
    let software = adapter.contains("llvmpipe") || adapter.contains("lavapipe");
    let _ = writeln!(
        md,
        "- **Adapter**: {adapter}{}",
        if software {
            " — Mesa's software rasteriser: the \"GPU\" is the CPU above, so frame times \
             are not comparable with the paper's 2008 GPU"
        } else {
            ""
        }
    );
    let (w, h) = settings.size;
    let _ = writeln!(
        md,
        "- **Settings**: {} paths per grid vertex; references {w}×{h} at {} paths per pixel; \
         {} timed frames per mode at {w}×{h}; APO depth ≤ {}; atlas budget {}; {} worker thread(s)",
        settings
            .paths
            .map_or("each scene file's".to_string(), |n| n.to_string()),
        settings.spp,
        settings.frames,
        settings.apo.max_depth,
        mib(settings.atlas.budget_bytes as f64),
        settings.threads
    );
    let scenes: Vec<String> = results
        .iter()
        .map(|r| r.file.display().to_string())
        .collect();
    let _ = writeln!(
        md,
        "- **Reproduce**: `ivg report {}{} --spp {} --size {w}x{h} --frames {} --exposure {}`\n",
        scenes.join(" "),
        settings
            .paths
            .map_or(String::new(), |n| format!(" --paths {n}")),
        settings.spp,
        settings.frames,
        settings.exposure
    );
    let _ = writeln!(
        md,
        "The paper's figures come from its 2008 hardware and its scans (Lucy at 15M \
         triangles); ivg's scenes use the Stanford scans in ../shared/assets (the dragon \
         at 871K triangles, lucy100k, nefertiti). Sizes and times therefore compare \
         methods, not identical inputs.\n"
    );
    for r in results {
        scene_section(&mut md, r, settings);
    }
    md
}

/// One scene's section: the paper's tables and figures in its order, then
/// the accuracy rows, the bases and the bake's own statistics.
fn scene_section(md: &mut String, r: &SceneResults, settings: &Settings) {
    let _ = writeln!(
        md,
        "## {} (`{}`){}\n",
        r.name,
        r.file.display(),
        r.paper
            .map_or(String::new(), |p| format!(", after the paper's {}", p.name))
    );
    table1_sizes(md, r);
    figure2_detail_times(md, r);
    table2_frame_times(md, r, settings);
    figure4_simplified_vs_full(md, r);
    renders_against_reference(md, r, settings);
    bases_section(md, r, &r.slug);
    interpolation_section(md, r);
    bake_statistics(md, r);
}

/// Table 1: sizes and lighting precomputation, measured beside the paper's.
fn table1_sizes(md: &mut String, r: &SceneResults) {
    let _ = writeln!(md, "### Table 1: sizes and lighting precomputation\n");
    let _ = writeln!(md, "| | ivg, measured | paper | ivg against the paper |");
    let _ = writeln!(md, "|---|---|---|---|");
    let g = &r.geometry;
    let _ = writeln!(
        md,
        "| geometry, full | {} triangles, {} (loaded in {}) | {} | |",
        count(g.full_triangles as u64),
        mib(g.full_bytes as f64),
        seconds(r.load_seconds),
        r.paper.map_or("—", |p| p.geometry)
    );
    let _ = writeln!(
        md,
        "| geometry, simplified | {} triangles, {} | 80K–150K triangles per scan | |",
        count(g.simplified_triangles as u64),
        mib(g.simplified_bytes as f64)
    );
    for s in &r.simplified {
        let _ = writeln!(
            md,
            "| ↳ `{}` | {} → {} triangles in {}, error {:.5} scene units | | |",
            s.object,
            count(s.source_triangles as u64),
            count(s.triangles as u64),
            seconds(s.seconds),
            s.error
        );
    }
    detail_size_rows(md, r);
    grid_and_bake_rows(md, r);
    table1_notes(md, r);
}

/// Table 1's APO and atlas rows (bytes summed over the objects).
fn detail_size_rows(md: &mut String, r: &SceneResults) {
    let size_row = |md: &mut String, what: &str, ours: Option<f64>, paper: Option<Figure>| {
        let judged = match (ours, paper) {
            (Some(o), Some(f)) => verdict(
                o / 1e6,
                Figure {
                    low: f.low / 1e6,
                    high: f.high / 1e6,
                },
            ),
            _ => String::new(),
        };
        let ours = ours.map_or("— (no object asks for it)".to_string(), mib);
        let theirs = paper.map_or("—".to_string(), |f| format!("{} MB", f.show(1e-6, 1)));
        let _ = writeln!(md, "| {what} | {ours} | {theirs} | {judged} |");
    };
    let total = |bytes: fn(&_) -> Option<usize>| {
        let v: Vec<f64> = r
            .details
            .iter()
            .filter_map(bytes)
            .map(|b| b as f64)
            .collect();
        (!v.is_empty()).then(|| v.iter().sum())
    };
    let apo = total(|d| d.apo.as_ref().map(|a| a.bytes));
    let atlas = total(|d| d.atlas.as_ref().map(|a| a.bytes));
    size_row(md, "APO", apo, r.paper.and_then(|p| p.apo_bytes));
    size_row(md, "atlas", atlas, r.paper.and_then(|p| p.atlas_bytes));
}

/// Table 1's grid rows and the lighting precomputation.
fn grid_and_bake_rows(md: &mut String, r: &SceneResults) {
    let gs = &r.grids;
    let _ = writeln!(
        md,
        "| 3D grids | {} grid(s), {} vertices, {} | {} | {} |",
        gs.volume,
        count(gs.volume_vertices as u64),
        mib(gs.volume_bytes as f64),
        r.paper
            .and_then(|p| p.grid_3d_bytes)
            .map_or("—".into(), |f| format!("{} KB", f.show(1e-3, 0))),
        r.paper
            .and_then(|p| p.grid_3d_bytes)
            .map_or(String::new(), |f| verdict(gs.volume_bytes as f64, f))
    );
    let _ = writeln!(
        md,
        "| 2D grids | {} grid(s), {} vertices, {} | — | |",
        gs.planar,
        count(gs.planar_vertices as u64),
        mib(gs.planar_bytes as f64)
    );
    if let Some(sr) = &r.surface {
        let _ = writeln!(
            md,
            "| surface bakes (instead of the 3D grids) | {} vertices, {}, baked in {} ({} paths per vertex) | — | |",
            count(sr.vertices as u64),
            mib(sr.bytes as f64),
            seconds(sr.seconds),
            sr.samples_per_vertex
        );
    }
    let _ = writeln!(
        md,
        "| lighting precomputation | {} ({} paths per vertex, {:.2} Mrays/s, {} NaN samples) | {} | {} |",
        seconds(r.bake.seconds),
        r.samples_per_vertex,
        r.bake.rays_per_second / 1e6,
        r.bake.nan_samples,
        r.paper.map_or("—".into(), |p| format!(
            "{} min",
            p.bake_seconds.show(1.0 / 60.0, 0)
        )),
        r.paper
            .map_or(String::new(), |p| verdict(r.bake.seconds, p.bake_seconds))
    );
}

/// What Table 1's figures mean, and the bake time at the paper's path count.
fn table1_notes(md: &mut String, r: &SceneResults) {
    let _ = writeln!(
        md,
        "\nGrid bytes are what the GPU holds: f16, 120 bytes per vertex in the paper's basis (its 54 \
         values = 108 bytes, two pad values, and validity and virtual offset for the \
         geometry-aware lookup)."
    );
    if let Some(p) = r.paper {
        let _ = writeln!(
            md,
            "The paper's sizes are for its own scans (Lucy at 15M triangles for the APO and \
             atlas)."
        );
        let paper_paths = p.paths_per_vertex.unwrap_or(r.samples_per_vertex);
        if r.samples_per_vertex != paper_paths {
            // Bake time is linear in the paths per vertex (same grids, same scene).
            let projected =
                r.bake.seconds * f64::from(paper_paths) / f64::from(r.samples_per_vertex);
            let _ = writeln!(
                md,
                "This run baked {} paths per vertex, the paper {}: at the paper's count the \
                 bake would take about {} (time is linear in paths), {}.",
                r.samples_per_vertex,
                paper_paths,
                seconds(projected),
                verdict(projected, p.bake_seconds)
            );
        }
    }
    let _ = writeln!(md);
}

/// Figure 2: detail preprocessing times per object.
fn figure2_detail_times(md: &mut String, r: &SceneResults) {
    let dir = &r.slug;
    let _ = writeln!(md, "### Figure 2: detail preprocessing times\n");
    if r.details.is_empty() {
        let _ = writeln!(md, "No object of this scene asks for detail structures.\n");
    } else {
        let _ = writeln!(md, "![detail build times]({dir}/fig2-detail-times.png)\n");
        let _ = writeln!(
            md,
            "| object | triangles (full → simplified) | full-mesh BVH | APO | atlas |\n|---|---|---|---|---|"
        );
        for d in &r.details {
            let apo = d.apo.as_ref().map_or("—".into(), |a| {
                format!(
                    "{} ({} nodes, {} leaves, {}); {}",
                    seconds(a.seconds),
                    count(a.nodes as u64),
                    count(a.leaves as u64),
                    mib(a.bytes as f64),
                    verdict(a.seconds, METHOD.apo_build_seconds)
                )
            });
            let atlas = d.atlas.as_ref().map_or("—".into(), |a| {
                format!(
                    "{} ({} page(s) of {}², {:.0}% used, {}); {}",
                    seconds(a.seconds),
                    a.pages,
                    a.page_size,
                    100.0 * a.occupancy,
                    mib(a.bytes as f64),
                    verdict(a.seconds, METHOD.atlas_build_seconds)
                )
            });
            let _ = writeln!(
                md,
                "| `{}` | {} → {} | {} | {apo} | {atlas} |",
                d.object,
                count(d.triangles.0 as u64),
                count(d.triangles.1 as u64),
                seconds(d.transfer_setup_seconds)
            );
        }
        let _ = writeln!(
            md,
            "\nTimes include the full mesh's BVH for the normal transfer (built once per \
             object). Paper: APO {} min, atlas {} min.\n",
            METHOD.apo_build_seconds.show(1.0 / 60.0, 0),
            METHOD.atlas_build_seconds.show(1.0 / 60.0, 0)
        );
    }
}

/// Table 2: milliseconds per frame in each mode.
fn table2_frame_times(md: &mut String, r: &SceneResults, settings: &Settings) {
    let dir = &r.slug;
    let (w, h) = settings.size;
    let method = r.modes.first().map_or("", |m| m.method);
    let _ = writeln!(
        md,
        "### Table 2: milliseconds per frame at {w}×{h}\n\nOn {} ({method}; median of {} \
         frames after 3 warm-up frames; direct and indirect light; the same camera, lights \
         and grids in every mode).\n",
        r.adapter, settings.frames
    );
    let _ = writeln!(md, "![frame times]({dir}/table2-frame-times.png)\n");
    let _ = writeln!(
        md,
        "| mode | triangles drawn | ms/frame (median) | fastest–slowest | fps | paper | |\n|---|---|---|---|---|---|---|"
    );
    for m in &r.modes {
        let theirs = paper_ms(m.name);
        let _ = writeln!(
            md,
            "| {} | {} | {:.1} | {:.1}–{:.1} | {:.1} | {} | {} |",
            m.name,
            count(m.triangles as u64),
            m.ms_per_frame,
            m.spread_ms.0,
            m.spread_ms.1,
            1000.0 / m.ms_per_frame,
            theirs.map_or("—".into(), |f| format!("{} ms", f.show(1.0, 1))),
            theirs.map_or(String::new(), |f| verdict(m.ms_per_frame, f))
        );
    }
    let ratio = |a: &str, b: &str| {
        let ms = |n: &str| r.modes.iter().find(|m| m.name == n).map(|m| m.ms_per_frame);
        Some(ms(a)? / ms(b)?)
    };
    if let (Some(apo), Some(atlas)) = (
        ratio("simplified + APO", "full geometry"),
        ratio("simplified + atlas", "full geometry"),
    ) {
        let _ = writeln!(
            md,
            "\nMeasured side by side: APO frames take {:.2}× and atlas frames {:.2}× the \
             full geometry's (the paper: {:.2}× and {:.2}×, from the middle of its range).",
            apo,
            atlas,
            METHOD.apo_ms.mid() / METHOD.full_ms.mid(),
            METHOD.atlas_ms.mid() / METHOD.full_ms.mid()
        );
    }
    let _ = writeln!(md);
}

/// Figure 4: indirect light baked on simplified against full geometry.
fn figure4_simplified_vs_full(md: &mut String, r: &SceneResults) {
    let dir = &r.slug;
    let f4 = &r.figure4;
    let _ = writeln!(
        md,
        "### Figure 4: indirect light baked on simplified vs full geometry\n\n\
         Indirect light only, rendered with grids baked on the full meshes (left) and on \
         the simplified ones (middle), compared in CIE Lab (ΔE\\*ab, right; black 0, \
         yellow ≥ {}).\n",
        ivg_measure::metrics::DELTA_E_HEAT_MAX
    );
    let _ = writeln!(
        md,
        "| full | simplified | ΔE |\n|---|---|---|\n| ![]({dir}/fig4-full.png) | ![]({dir}/fig4-simplified.png) | ![]({dir}/fig4-delta-e.png) |\n"
    );
    let _ = writeln!(
        md,
        "| | ivg | paper |\n|---|---|---|\n| mean ΔE | {:.2} | {} |\n| 95th percentile ΔE | {:.2} | — |\n| max ΔE | {:.1} | {} |\n| FLIP, mean | {:.4} | — |\n| relative difference at {} probes, noise removed | {} | — |\n| relative difference per pixel, noise removed | {} | — |\n",
        f4.delta_e.mean,
        METHOD.simplified_vs_full_mean_delta_e,
        f4.delta_e.p95,
        f4.delta_e.max,
        METHOD.simplified_vs_full_max_delta_e,
        f4.flip_mean,
        r.probes.count,
        r.figure4_noise_free.0,
        r.figure4_noise_free.1
    );
    let _ = writeln!(
        md,
        "Mean ΔE: {}; max ΔE: {}.\n",
        verdict(
            f4.delta_e.mean,
            Figure {
                low: METHOD.simplified_vs_full_mean_delta_e,
                high: METHOD.simplified_vs_full_mean_delta_e
            }
        ),
        verdict(
            f4.delta_e.max,
            Figure {
                low: METHOD.simplified_vs_full_max_delta_e,
                high: METHOD.simplified_vs_full_max_delta_e
            }
        )
    );
    let _ = writeln!(
        md,
        "Full-geometry bake: {} ({:.2} Mrays/s) against {} on the simplified geometry. \
         Each geometry is baked twice with {} paths per vertex and four different seeds; \
         ΔE and FLIP compare one bake of each and so include Monte Carlo noise, while the \
         two *noise removed* rows treat the two full-geometry bakes as independent halves \
         and keep only the systematic difference that simplification makes (the bias \
         part of the simplified pair against them).\n",
        seconds(r.bake_full.seconds),
        r.bake_full.rays_per_second / 1e6,
        seconds(r.bake.seconds),
        r.samples_per_vertex
    );
}

/// Every mode's render against the path-traced reference: the error table.
fn renders_against_reference(md: &mut String, r: &SceneResults, settings: &Settings) {
    let dir = &r.slug;
    let _ = writeln!(
        md,
        "### Renders against the path-traced reference\n\nReference: full geometry, full \
         global illumination, {} paths per pixel as two independent halves, {} ({} rays, {} \
         NaN samples dropped). All images through the same display transform (exposure {}, \
         ACES). The first row compares the two halves: the reference's own noise, a floor \
         (for the half-sample images) under every error below.\n",
        r.reference.spp,
        seconds(r.reference.seconds),
        count(r.reference.rays),
        r.reference.nan_samples,
        settings.exposure
    );
    let _ = writeln!(
        md,
        "![error against frame time]({dir}/accuracy-vs-time.png)\n"
    );
    let _ = writeln!(
        md,
        "| mode | relative error, noise removed (95%) | against `simplified` | FLIP mean | ΔE mean | ΔE p95 | ΔE max | ms/frame |\n|---|---|---|---|---|---|---|---|"
    );
    let n = &r.noise_floor;
    let _ = writeln!(
        md,
        "| reference half vs half (noise) | {} (one half's noise) | — | {:.4} | {:.2} | {:.2} | {:.1} | — |",
        r.noise_floor_relative, n.flip_mean, n.delta_e.mean, n.delta_e.p95, n.delta_e.max
    );
    let simplified = r.modes.iter().find(|m| m.name == "simplified");
    for m in &r.modes {
        let c = &m.comparison;
        let _ = writeln!(
            md,
            "| {} | {} | {} | {:.4} | {:.2} | {:.2} | {:.1} | {:.1} |",
            m.name,
            m.relative,
            simplified.map_or("—".into(), |s| accuracy_verdict(&m.relative, &s.relative)),
            c.flip_mean,
            c.delta_e.mean,
            c.delta_e.p95,
            c.delta_e.max,
            m.ms_per_frame
        );
    }
    let _ = writeln!(
        md,
        "\nThe relative error is `√(Σ(a−r1)(a−r2)/Σ r1·r2)` over the linear pixels with the \
         reference's two halves r1, r2: the halves' noise cancels, so it sees errors far below \
         the noise floor in the first row. A mode is called more or less accurate than \
         `simplified` only where the two 95% intervals do not overlap. The paper's modes \
         reconstruct indirect light with the paper's formula (2); the row `{}` draws the \
         simplified geometry with ivg's default basis (`{}`) instead.\n",
        super::DEFAULT_BASIS_MODE,
        ivg_grid::basis::Basis::DEFAULT
    );
    render_images(md, r);
}

/// The renders, FLIP and ΔE images of every mode beside the reference.
fn render_images(md: &mut String, r: &SceneResults) {
    let dir = &r.slug;
    let _ = writeln!(md, "\n| mode | render | FLIP | ΔE |\n|---|---|---|---|");
    let _ = writeln!(md, "| reference | ![]({dir}/reference.png) | | |");
    for m in &r.modes {
        let stem = m.image.trim_start_matches("render-");
        let _ = writeln!(
            md,
            "| {} | ![]({dir}/{}) | ![]({dir}/flip-{stem}) | ![]({dir}/delta-e-{stem}) |",
            m.name, m.image
        );
    }
    let _ = writeln!(md);
}

/// The simplified bake's own report and the scene's warnings.
fn bake_statistics(md: &mut String, r: &SceneResults) {
    let _ = writeln!(
        md,
        "### Bake statistics (simplified geometry)\n\n```text\n{}```\n",
        r.bake
    );
    if !r.warnings.is_empty() {
        let _ = writeln!(md, "### Warnings\n");
        for w in &r.warnings {
            let _ = writeln!(md, "- {w}");
        }
        let _ = writeln!(md);
    }
}

/// `a` against `b` (lower is better), or "within noise" where their
/// intervals overlap.
fn accuracy_verdict(a: &RelativeError, b: &RelativeError) -> String {
    match a.exceeds(b) {
        _ if std::ptr::eq(a, b) => "—".into(),
        Some(true) => "**less accurate**".into(),
        Some(false) => "more accurate".into(),
        None => "within noise".into(),
    }
}

/// The grid accuracy section: each basis's error at the probes.
fn bases_section(md: &mut String, r: &SceneResults, dir: &str) {
    let p = &r.probes;
    let _ = writeln!(
        md,
        "### Indirect light at probe points, per reconstruction basis\n\n\
         {} probes drawn by area on the gridded surfaces of the full geometry, each with its \
         shading normal; reference irradiance (the bake's light split: no punctual direct \
         light) path-traced in two halves of {} paths ({}; one half against the other: {}). \
         Error of the simplified bake's grid lookup, noise removed, split into Monte Carlo \
         noise (two seeds) and bias; `paper` is the paper's formula (2).\n",
        p.count,
        p.paths_per_half,
        seconds(p.seconds),
        p.self_noise
    );
    let Some(first) = r.bases.first() else {
        return;
    };
    let _ = writeln!(md, "![error against bytes]({dir}/error-vs-bytes.png)\n");
    md.push_str("| basis | bytes/vertex (f16) | error | noise | bias |");
    for (c, _) in &first.by_class {
        let _ = write!(md, " {} |", c.name());
    }
    md.push_str("\n|---|---:|---|---|---|");
    md.push_str(&"---|".repeat(first.by_class.len()));
    md.push('\n');
    for b in &r.bases {
        let label = b.basis.to_string();
        error_row(md, &label, b.basis, &b.split, &b.by_class);
    }
    if let Some(sr) = &r.surface {
        let label = format!(
            "surface bakes on the scans ({}, {} paths per vertex)",
            sr.basis, sr.samples_per_vertex
        );
        error_row(md, &label, sr.basis, &sr.split, &sr.by_class);
    }
    let mut rows: Vec<(String, &ErrorsByObject)> = r
        .bases
        .iter()
        .map(|b| (b.basis.to_string(), &b.by_object))
        .collect();
    if let Some(sr) = &r.surface {
        rows.push((format!("surface bakes ({})", sr.basis), &sr.by_object));
    }
    let _ = writeln!(
        md,
        "\nThe first bake's error per object; the scans are the objects lit by 3D grids, \
         the room those lit by their own 2D grid, each area-weighted:\n\n{}",
        crate::accuracy::markdown_table("basis", &rows)
    );
}

/// One row of the per-basis error table: label, bytes per vertex at f16,
/// error, noise, bias and the error per normal class.
fn error_row(
    md: &mut String,
    label: &str,
    basis: Basis,
    split: &ErrorSplit,
    by_class: &[(NormalClass, Option<RelativeError>)],
) {
    let _ = write!(
        md,
        "| {label} | {} | {} | {} | {} |",
        2 * basis.coefficients_per_vertex(),
        split.total,
        split.noise,
        split.bias
    );
    for (_, e) in by_class {
        let _ = write!(
            md,
            " {} |",
            e.as_ref().map_or("no probe".into(), |e| e.to_string())
        );
    }
    md.push('\n');
}

/// Plain trilinear against geometry-aware interpolation: error at the
/// probes and in the image, and frame time, side by side.
fn interpolation_section(md: &mut String, r: &SceneResults) {
    let [plain, aware] = r.interpolations.as_slice() else {
        return;
    };
    let _ = writeln!(
        md,
        "### Grid lookup: plain trilinear against geometry-aware\n\n\
         The same bakes (baked for: {}) read with the paper's plain trilinear lookup and \
         with ivg's default, `{}`, in the `{}` basis. Probe errors as above (noise \
         removed, 95% interval); image error and frame time from the modes `{}` and `{}` \
         of the render table.\n",
        r.bake.grid_lookup,
        aware.interpolation.describe(),
        aware.measured.basis,
        super::TRILINEAR_MODE,
        super::DEFAULT_BASIS_MODE,
    );
    md.push_str("| lookup | probe error | bias |");
    for (c, _) in &aware.measured.by_class {
        let _ = write!(md, " {} |", c.name());
    }
    md.push_str(" image error | ms/frame |\n|---|---|---|");
    md.push_str(&"---|".repeat(aware.measured.by_class.len()));
    md.push_str("---|---:|\n");
    let mode = |name: &str| r.modes.iter().find(|m| m.name == name);
    for (row, name) in [
        (plain, super::TRILINEAR_MODE),
        (aware, super::DEFAULT_BASIS_MODE),
    ] {
        let m = &row.measured;
        let _ = write!(
            md,
            "| {} | {} | {} |",
            row.interpolation.filter, m.split.total, m.split.bias
        );
        for (_, e) in &m.by_class {
            let _ = write!(
                md,
                " {} |",
                e.as_ref().map_or("no probe".into(), |e| e.to_string())
            );
        }
        let _ = writeln!(
            md,
            " {} | {} |",
            mode(name).map_or("—".into(), |m| m.relative.to_string()),
            mode(name).map_or("—".into(), |m| format!("{:.1}", m.ms_per_frame))
        );
    }
    let rows: Vec<(String, &ErrorsByObject)> = [plain, aware]
        .iter()
        .map(|row| {
            (
                row.interpolation.filter.to_string(),
                &row.measured.by_object,
            )
        })
        .collect();
    let _ = writeln!(
        md,
        "\nPer object (first bake):\n\n{}",
        crate::accuracy::markdown_table("lookup", &rows)
    );
    let _ = writeln!(
        md,
        "\nGeometry-aware against plain: probe error {}; image error {}. Paired on the \
         same probes, plain's relative MSE minus geometry-aware's: {}.\n",
        accuracy_verdict(&aware.measured.split.total, &plain.measured.split.total),
        match (mode(super::DEFAULT_BASIS_MODE), mode(super::TRILINEAR_MODE)) {
            (Some(a), Some(p)) => accuracy_verdict(&a.relative, &p.relative),
            _ => "not measured".into(),
        },
        plain
            .against_default
            .map_or("not measured".into(), |d| d.to_string())
    );
}

/// The paper's frame time for a mode name, if it gives one.
fn paper_ms(mode: &str) -> Option<Figure> {
    match mode {
        "full geometry" => Some(METHOD.full_ms),
        "simplified + APO" => Some(METHOD.apo_ms),
        "simplified + atlas" => Some(METHOD.atlas_ms),
        _ => None,
    }
}

/// The scene's PNG plots, into `dir`.
pub(super) fn plots(r: &SceneResults, dir: &Path) -> Result<()> {
    if !r.details.is_empty() {
        detail_times_plot(r, dir)?;
    }
    frame_times_plot(r, dir)?;
    accuracy_plots(r, dir)
}

/// `fig2-detail-times.png`: each structure's build time against the paper's.
fn detail_times_plot(r: &SceneResults, dir: &Path) -> Result<()> {
    let mut groups = Vec::new();
    let (mut ours, mut theirs) = (Vec::new(), Vec::new());
    for d in &r.details {
        if let Some(a) = &d.apo {
            groups.push(format!("APO {}", d.object));
            ours.push(Some(a.seconds));
            theirs.push(Some(METHOD.apo_build_seconds.mid()));
        }
        if let Some(a) = &d.atlas {
            groups.push(format!("atlas {}", d.object));
            ours.push(Some(a.seconds));
            theirs.push(Some(METHOD.atlas_build_seconds.mid()));
        }
    }
    plot::bar_chart(
        &dir.join("fig2-detail-times.png"),
        &BarChart {
            title: "Detail structure build time (log scale)",
            y_label: "seconds",
            groups,
            series: vec![
                Series {
                    name: "ivg, measured".into(),
                    values: ours,
                },
                Series {
                    name: "paper (2008, middle of range)".into(),
                    values: theirs,
                },
            ],
            log: true,
        },
    )?;
    Ok(())
}

/// `table2-frame-times.png`: each mode's frame time against the paper's.
fn frame_times_plot(r: &SceneResults, dir: &Path) -> Result<()> {
    plot::bar_chart(
        &dir.join("table2-frame-times.png"),
        &BarChart {
            title: &format!("Milliseconds per frame on {}", short_adapter(&r.adapter)),
            y_label: "ms per frame",
            groups: r.modes.iter().map(|m| m.name.to_string()).collect(),
            series: vec![
                Series {
                    name: "ivg, measured".into(),
                    values: r.modes.iter().map(|m| Some(m.ms_per_frame)).collect(),
                },
                Series {
                    name: "paper (2008 GPU)".into(),
                    values: r
                        .modes
                        .iter()
                        .map(|m| paper_ms(m.name).map(Figure::mid))
                        .collect(),
                },
            ],
            log: true,
        },
    )?;
    Ok(())
}

/// `accuracy-vs-time.png` (error against frame time per mode) and
/// `error-vs-bytes.png` (error at the probes against bytes per basis).
fn accuracy_plots(r: &SceneResults, dir: &Path) -> Result<()> {
    let points: Vec<Point> = r
        .modes
        .iter()
        .map(|m| Point {
            label: m.name.to_string(),
            x: m.ms_per_frame,
            y: 100.0 * m.relative.rms(),
        })
        .collect();
    plot::scatter(
        &dir.join("accuracy-vs-time.png"),
        "What accuracy costs: error against the reference vs frame time",
        "ms per frame",
        "relative RMS error, noise removed, %",
        &points,
    )?;
    let points: Vec<Point> = r
        .bases
        .iter()
        .map(|b| Point {
            label: b.basis.to_string(),
            x: 2.0 * b.basis.coefficients_per_vertex() as f64,
            y: 100.0 * b.split.total.rms(),
        })
        .collect();
    plot::scatter(
        &dir.join("error-vs-bytes.png"),
        "Indirect-light error at probes against bytes per grid vertex, per basis",
        "bytes per vertex (f16, as uploaded)",
        "relative RMS error, noise removed, %",
        &points,
    )?;
    Ok(())
}

/// The adapter's name without the driver details in parentheses.
fn short_adapter(name: &str) -> &str {
    name.split(" (").next().unwrap_or(name)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn verdicts_and_dates() {
        let f = Figure {
            low: 10.0,
            high: 20.0,
        };
        assert_eq!(verdict(5.0, f), "ahead: the paper's best is 2.0× this");
        let one = Figure {
            low: 4.0,
            high: 4.0,
        };
        assert_eq!(verdict(8.0, one), "**behind**: 2.0× the paper's figure");
        assert_eq!(count(871_306u64), "871,306");
        assert_eq!(count(12u64), "12");
        assert_eq!(seconds(0.0123), "12.3 ms");
        assert!(verdict(40.0, f).contains("behind"));
        assert_eq!(verdict(15.0, f), "within the paper's range");
        for unmeasured in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            assert_eq!(verdict(unmeasured, f), "not measured", "{unmeasured}");
        }
        let d = utc_now();
        assert!(
            d.len() == 20 && d.ends_with("UTC") && d.starts_with("20"),
            "{d}"
        );
        assert_eq!(
            short_adapter("llvmpipe (LLVM 15.0.6, 256 bits) (Vulkan)"),
            "llvmpipe"
        );
    }
}
