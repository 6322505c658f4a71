//! `study.md`, `study.csv` and the study's plots.
//!
//! The report states the machine, the adapter and the command that
//! reproduces it; per knob a table of every measured setting (cost and
//! error with 95% intervals); the cheapest measured settings whose error's
//! upper bound is below 20%, 10%, 5% and 2%, overall, for the scans and for
//! the room; the error of every setting per object ([`super::objects`]);
//! which knob moves the error most from the scene's settings and whether
//! noise or bias dominates there.

use std::fmt::Write as _;
use std::path::Path;

use anyhow::{Context, Result};
use ivg_bake::accuracy::RelativeError;
use ivg_measure::plot::{self, Curve, CurvePoint, Series};

use super::knob::Knob;
use super::objects::{self, Scope};
use super::{Row, Study};

/// Error levels of the recommendation table.
const LEVELS: [f64; 4] = [0.20, 0.10, 0.05, 0.02];

/// Writes `study.md`, `study.csv` and the PNG plots into `dir`.
pub fn write(study: &Study, dir: &Path) -> Result<()> {
    plots(study, dir)?;
    let md = dir.join("study.md");
    std::fs::write(&md, markdown(study))
        .with_context(|| format!("cannot write {}", md.display()))?;
    let csv = dir.join("study.csv");
    std::fs::write(&csv, csv_text(study))
        .with_context(|| format!("cannot write {}", csv.display()))?;
    let by_object = dir.join("study-objects.csv");
    std::fs::write(&by_object, objects::csv_text(study))
        .with_context(|| format!("cannot write {}", by_object.display()))?;
    Ok(())
}

fn pct(e: &RelativeError) -> String {
    e.to_string()
}

fn bytes(b: u64) -> String {
    if b >= 1 << 20 {
        format!("{:.2} MiB", b as f64 / f64::from(1u32 << 20))
    } else {
        format!("{:.1} KiB", b as f64 / 1024.0)
    }
}

fn command(study: &Study) -> String {
    let p = &study.plan;
    let mut c = String::from("ivg study");
    if let Some(f) = &p.scene_file {
        let _ = write!(c, " {}", f.display());
    }
    let knobs: Vec<&str> = p.knobs.iter().map(|k| k.name()).collect();
    let _ = write!(
        c,
        " --knobs {} --probes {} --probe-paths {} --knob-paths {} --seed {}",
        knobs.join(","),
        p.probes.count,
        p.probes.paths_per_half,
        p.baseline.knob_paths,
        p.probes.seed
    );
    if p.probes.visible_from.is_some() {
        c.push_str(" --visible");
    }
    if p.quick {
        c.push_str(" --quick");
    }
    c
}

/// `study.md`: the intro, the dominance note, the recommendations, one
/// table per knob, the error by normal class and the plots.
fn markdown(study: &Study) -> String {
    let mut s = intro(study);
    s.push_str(&dominance(study));
    s.push_str("\n## Cheapest measured settings by error level\n");
    for scope in Scope::ALL.into_iter().filter(|s| s.present(study)) {
        let _ = writeln!(s, "\n### {}\n", scope.name());
        s.push_str(&recommendations_table(study, scope));
    }
    for knob in Knob::ALL {
        s.push_str(&knob_table(study, knob));
    }
    s.push_str(&objects::markdown_table(study));
    s.push_str(&class_table(study));
    s.push_str("\n## Plots\n\n![error against bake time](error-vs-time.png)\n\n![error against bytes](error-vs-bytes.png)\n\n![noise and bias](noise-bias.png)\n");
    s
}

/// The title, the run's command and machine, and what the error means.
fn intro(study: &Study) -> String {
    let mut s = String::new();
    let p = &study.plan;
    let _ = writeln!(s, "# What accuracy costs: {}\n", study.scene_name);
    let _ = writeln!(
        s,
        "Measured in one run of `{}` on {} (GPU: {}), {:.0} s in all.\n",
        command(study),
        crate::machine::Machine::current().summary(),
        study
            .adapter
            .as_deref()
            .unwrap_or("none; frame times and images left out"),
        study.seconds
    );
    let _ = writeln!(
        s,
        "Error is the relative RMS error of the indirect irradiance at {} probe points on the gridded \
         surfaces{}, against a reference path-traced on the full geometry in two independent halves of {} \
         paths per probe ({:.1} s); the estimator `Σ(a−r1)(a−r2)/Σ r1·r2` removes the reference's own noise \
         (one half against the other: {}). Brackets are 95% intervals; *noise* is the Monte Carlo part \
         (two bakes of different seeds), *bias* what more paths cannot remove. Non-path knobs are baked at \
         the path count in their row (their bias does not depend on it). Image error: the same estimator \
         per pixel against a {}×{} path-traced image ({} spp per half, {:.1} s).\n",
        p.probes.count,
        if p.probes.visible_from.is_some() {
            " that the camera sees"
        } else {
            ""
        },
        p.probes.paths_per_half,
        study.probe_seconds,
        pct(&study.probe_noise),
        p.image.0.0,
        p.image.0.1,
        p.image.1,
        study.image_reference_seconds
    );
    s
}

/// The rows of one knob, in the order measured.
fn knob_rows(study: &Study, knob: Knob) -> Vec<&Row> {
    study
        .rows
        .iter()
        .filter(|r| r.measured.point.knob == knob)
        .collect()
}

/// One knob's table (empty when it has no row).
fn knob_table(study: &Study, knob: Knob) -> String {
    let mut s = String::new();
    let rows = knob_rows(study, knob);
    if rows.is_empty() {
        return s;
    }
    let _ = writeln!(s, "\n## Knob `{knob}`\n");
    s.push_str("| setting | paths | bake s | Mrays/s | triangles | vertices | bytes (file) | bytes (GPU) | frame ms | error | noise | bias | image error |\n");
    s.push_str("|---|---:|---:|---:|---:|---:|---:|---:|---:|---|---|---|---|\n");
    for r in rows {
        let m = &r.measured;
        let _ = writeln!(
            s,
            "| {}{} | {} | {:.2} | {:.2} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            m.point.label,
            if m.point.is_scene_setting {
                " (scene's)"
            } else {
                ""
            },
            m.point.paths(),
            m.bake_seconds,
            m.rays_per_second / 1e6,
            m.triangles,
            m.vertices,
            bytes(m.cpu_bytes),
            bytes(m.gpu_bytes),
            r.frame.as_ref().map_or("–".into(), |f| format!(
                "{:.1} ({})",
                f.median_ms, f.method
            )),
            pct(&m.split.total),
            pct(&m.split.noise),
            pct(&m.split.bias),
            r.image_error.as_ref().map_or("–".into(), pct)
        );
    }
    s
}

/// Error of one bake per normal class, for each basis (and the scene's setting).
fn class_table(study: &Study) -> String {
    let rows = knob_rows(study, Knob::Basis);
    let Some(first) = rows.first() else {
        return String::new();
    };
    let mut s = String::from(
        "\n## Error by normal class (one bake at the basis knob's paths)\n\n| basis | bytes/vertex (f16) |",
    );
    for (c, _) in &first.measured.by_class {
        let _ = write!(s, " {} |", c.name());
    }
    s.push_str("\n|---|---:|");
    s.push_str(&"---|".repeat(first.measured.by_class.len()));
    s.push('\n');
    for m in rows.iter().map(|r| &r.measured) {
        let _ = write!(
            s,
            "| {} | {} |",
            m.point.label,
            2 * m.point.basis.coefficients_per_vertex()
        );
        for (_, e) in &m.by_class {
            let _ = write!(s, " {} |", e.as_ref().map_or("no probe".into(), pct));
        }
        s.push('\n');
    }
    s
}

/// The cheapest measured setting per level in `scope`, as a Markdown table.
fn recommendations_table(study: &Study, scope: Scope) -> String {
    let mut s = String::from(
        "| error ≤ (95% upper bound) | cheapest measured setting | bake s | error |\n|---|---|---:|---|\n",
    );
    for (level, row) in recommendations(study, scope) {
        match row {
            Some((r, e)) => {
                let m = &r.measured;
                let _ = writeln!(
                    s,
                    "| {:.0}% | {} = {} ({} paths) | {:.2} | {} |",
                    100.0 * level,
                    m.point.knob,
                    m.point.label,
                    m.point.paths(),
                    m.bake_seconds,
                    pct(e)
                );
            }
            None => {
                let _ = writeln!(s, "| {:.0}% | none measured | – | – |", 100.0 * level);
            }
        }
    }
    s
}

/// For each level, the row with the least bake time whose error in `scope`
/// has its upper bound below it, and that error.
fn recommendations(study: &Study, scope: Scope) -> Vec<(f64, Option<(&Row, &RelativeError)>)> {
    LEVELS
        .iter()
        .map(|&level| {
            let best = study
                .rows
                .iter()
                .filter_map(|r| Some((r, scope.error(&r.measured)?)))
                .filter(|(_, e)| e.rms_ci()[1] <= level)
                .min_by(|a, b| {
                    a.0.measured
                        .bake_seconds
                        .total_cmp(&b.0.measured.bake_seconds)
                });
            (level, best)
        })
        .collect()
}

/// The recommendation tables as terminal text.
pub fn recommendations_text(study: &Study) -> String {
    let mut s = String::new();
    for scope in Scope::ALL.into_iter().filter(|s| s.present(study)) {
        let _ = writeln!(
            s,
            "cheapest measured settings reaching each error level (95% upper bound), {}:",
            scope.name()
        );
        for (level, row) in recommendations(study, scope) {
            let _ = match row {
                Some((r, e)) => writeln!(
                    s,
                    "  ≤ {:>2.0}%: {} = {} ({} paths), bake {:.2} s, error {e}",
                    100.0 * level,
                    r.measured.point.knob,
                    r.measured.point.label,
                    r.measured.point.paths(),
                    r.measured.bake_seconds,
                ),
                None => writeln!(s, "  ≤ {:>2.0}%: none measured", 100.0 * level),
            };
        }
    }
    s.push_str(&dominance(study));
    s
}

/// Which knob moves the error most, and noise against bias at the scene's settings.
fn dominance(study: &Study) -> String {
    let mut s = String::new();
    if let Some(scene) = study
        .rows
        .iter()
        .find(|r| r.measured.point.knob == Knob::Paths && r.measured.point.is_scene_setting)
    {
        let m = &scene.measured.split;
        let what = match m.noise.exceeds(&m.bias) {
            Some(true) => "Monte Carlo noise dominates",
            Some(false) => "bias dominates",
            None => "noise and bias are within their intervals of each other",
        };
        let _ = writeln!(
            s,
            "At the scene's own settings the error is {} (noise {}, bias {}): {what}.",
            m.total, m.noise, m.bias
        );
    }
    let spread = |knob: Knob| {
        let e: Vec<f64> = study
            .rows
            .iter()
            .filter(|r| r.measured.point.knob == knob)
            .map(|r| r.measured.split.total.rms())
            .collect();
        let lo = e.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = e.iter().copied().fold(0.0, f64::max);
        (e.len() > 1).then_some(hi - lo)
    };
    let mut spreads: Vec<(Knob, f64)> = Knob::ALL
        .iter()
        .filter_map(|&k| spread(k).map(|d| (k, d)))
        .collect();
    spreads.sort_by(|a, b| b.1.total_cmp(&a.1));
    if let Some((k, d)) = spreads.first() {
        let rest: Vec<String> = spreads[1..]
            .iter()
            .map(|(k, d)| format!("`{k}` ({:.1})", 100.0 * d))
            .collect();
        let then = if rest.is_empty() {
            String::new()
        } else {
            format!("; then {}", rest.join(", "))
        };
        let _ = writeln!(
            s,
            "The knob that moves the error most over its measured range: `{k}` \
             ({:.1} percentage points){then}.",
            100.0 * d
        );
    }
    s
}

fn plots(study: &Study, dir: &Path) -> Result<()> {
    let curve = |knob: Knob, x: &dyn Fn(&Row) -> f64| Curve {
        name: knob.name().to_string(),
        points: study
            .rows
            .iter()
            .filter(|r| r.measured.point.knob == knob)
            .map(|r| {
                let e = &r.measured.split.total;
                let [lo, hi] = e.rms_ci();
                CurvePoint {
                    x: x(r),
                    y: 100.0 * e.rms(),
                    lo: 100.0 * lo,
                    hi: 100.0 * hi,
                }
            })
            .collect(),
    };
    let curves = |x: &dyn Fn(&Row) -> f64| -> Vec<Curve> {
        Knob::ALL
            .iter()
            .map(|&k| curve(k, x))
            .filter(|c| !c.points.is_empty())
            .collect()
    };
    plot::curves(
        &dir.join("error-vs-time.png"),
        "indirect-light error against bake time (one curve per knob)",
        "bake seconds (log)",
        "relative RMS error at probes, %",
        &curves(&|r| r.measured.bake_seconds),
    )?;
    plot::curves(
        &dir.join("error-vs-bytes.png"),
        "indirect-light error against grid bytes",
        "bytes of the grid values (log)",
        "relative RMS error at probes, %",
        &curves(&|r| r.measured.cpu_bytes as f64),
    )?;
    let labels: Vec<String> = study
        .rows
        .iter()
        .map(|r| format!("{} {}", r.measured.point.knob, r.measured.point.label))
        .collect();
    let part = |name: &str, f: &dyn Fn(&Row) -> f64| Series {
        name: name.into(),
        values: study
            .rows
            .iter()
            .map(|r| Some(100.0 * 100.0 * f(r).max(0.0)))
            .collect(),
    };
    plot::stacked_bars(
        &dir.join("noise-bias.png"),
        "error split: noise² + bias² (relative MSE)",
        "relative MSE, %²",
        labels,
        vec![
            part("bias²", &|r| r.measured.split.bias.mse),
            part("noise²", &|r| r.measured.split.noise.mse),
        ],
    )?;
    Ok(())
}

fn csv_text(study: &Study) -> String {
    let mut s = String::from(
        "knob,setting,scene_setting,paths,bake_seconds,rays_per_second,triangles,vertices,file_bytes,gpu_bytes,frame_ms,\
         error,error_lo,error_hi,noise,noise_lo,noise_hi,bias,bias_lo,bias_hi,image_error,image_error_lo,image_error_hi\n",
    );
    let e3 = |e: &RelativeError| {
        let [lo, hi] = e.rms_ci();
        format!("{:.6},{:.6},{:.6}", e.rms(), lo, hi)
    };
    for r in &study.rows {
        let m = &r.measured;
        let _ = writeln!(
            s,
            "{},{},{},{},{:.4},{:.0},{},{},{},{},{},{},{},{},{}",
            m.point.knob,
            m.point.label,
            m.point.is_scene_setting,
            m.point.paths(),
            m.bake_seconds,
            m.rays_per_second,
            m.triangles,
            m.vertices,
            m.cpu_bytes,
            m.gpu_bytes,
            r.frame
                .as_ref()
                .map_or(String::new(), |f| format!("{:.3}", f.median_ms)),
            e3(&m.split.total),
            e3(&m.split.noise),
            e3(&m.split.bias),
            r.image_error.as_ref().map_or(",,".into(), e3)
        );
    }
    s
}
