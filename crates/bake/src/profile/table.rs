//! The table `ivg bench bake` prints from a [`BakeBench`]: the first-segment
//! queries against raw obvhs, the whole baker, thread scaling, the stages
//! and the BVH build qualities.

use super::bench::{BakeBench, Rate};
use super::stages::Stage;

/// Mrays per second of a rate.
fn mrays(r: &Rate) -> f64 {
    r.per_second() / 1e6
}

impl std::fmt::Display for BakeBench {
    /// The table `ivg bench bake` prints.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        self.fmt_rays(f)?;
        self.fmt_scaling(f)?;
        self.fmt_stages(f)?;
        self.fmt_bvh(f)
    }
}

impl BakeBench {
    /// The table's head: scene, first-segment queries and the whole baker.
    fn fmt_rays(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let raw = self.queries.raw.per_second().max(f64::MIN_POSITIVE);
        writeln!(
            f,
            "{} triangles (BVH + light tables {:.3} s); {} of {} grid vertices × {} paths; {} thread(s)",
            self.triangles,
            self.setup_seconds,
            self.vertices,
            self.total_vertices,
            self.samples_per_vertex,
            self.threads
        )?;
        writeln!(
            f,
            "first-segment rays: {} (best of the runs, Mrays/s and ratio to raw obvhs)",
            self.queries.raw.rays
        )?;
        let q = &self.queries;
        for (name, r, what) in [
            ("raw obvhs", &q.raw, "closest hit, obvhs Möller–Trumbore"),
            (
                "closest hit",
                &q.closest,
                "Tracer: watertight, ties, barycentrics",
            ),
            ("occlusion", &q.occluded, "Tracer: any hit"),
        ] {
            writeln!(
                f,
                "  {name:<12} {:>8.2} Mrays/s  {:>5.2}×  ({what}; {} hit)",
                mrays(r),
                r.per_second() / raw,
                r.hits
            )?;
        }
        let b = &self.baker;
        writeln!(
            f,
            "  {:<12} {:>8.2} Mrays/s  {:>5.2}×  (whole baker: {} paths, {:.2} rays/path = {:.2} closest + {:.2} shadow, {:.3} s)",
            "baker",
            mrays(&b.rate()),
            self.baker_over_raw(),
            b.paths,
            b.rays_per_path(),
            b.closest_rays as f64 / b.paths.max(1) as f64,
            b.shadow_rays as f64 / b.paths.max(1) as f64,
            b.seconds
        )?;
        match b.noise_efficiency() {
            Some(e) => writeln!(
                f,
                "  {:<12} {:>8.1} /CPU-s    (1/(noise² × CPU s): noise {:.2}% energy-weighted over these vertices, \
                 {:.3} CPU s of the process)",
                "efficiency",
                e,
                100.0 * b.noise,
                b.cpu_seconds
            )?,
            None => writeln!(
                f,
                "  {:<12} {:>8}           (no noise or no CPU time measured)",
                "efficiency", "-"
            )?,
        }
        writeln!(
            f,
            "  {:<12} {:>8} {:>8.2}×  (the baker's rays alone, at the closest-hit and occlusion rates above: \
             its ceiling if it only traced)",
            "tracing only",
            "",
            self.tracing_only_over_raw()
        )?;
        Ok(())
    }

    /// The baker's rate at each thread count.
    fn fmt_scaling(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(f, "thread scaling (baker):")?;
        for r in &self.scaling {
            let eff = self
                .efficiency(r)
                .map_or_else(|| "-".to_string(), |e| format!("{e:.2}"));
            writeln!(
                f,
                "  {:>3} thread(s): {:>8.2} Mrays/s, {:.3} s, efficiency {eff}",
                r.threads,
                mrays(&r.rate()),
                r.seconds
            )?;
        }
        Ok(())
    }

    /// Thread-seconds per stage, as timed and less the timer's own work.
    fn fmt_stages(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let b = &self.baker;
        let st = &self.stages;
        let sum = st.total().max(f64::MIN_POSITIVE);
        let busy = self.profiled.seconds * self.profiled.threads as f64;
        writeln!(
            f,
            "stages (stage clocks on: {:.2} s, {:.2}× the plain run; {:.1} M regions timed):",
            self.profiled.seconds,
            self.profiled.seconds / b.seconds.max(f64::MIN_POSITIVE),
            st.total_entries() as f64 / 1e6
        )?;
        let corrected_sum = (sum - st.overhead()).max(f64::MIN_POSITIVE);
        writeln!(
            f,
            "  {:<12} {:>8}           {:>8}  (less timer work, {:.0} ns per region)",
            "",
            "as timed",
            "corrected",
            st.region_seconds * 1e9
        )?;
        for s in Stage::ALL {
            writeln!(
                f,
                "  {:<12} {:>8.3} thread-s  {:>5.1}%   {:>8.3} thread-s  {:>5.1}%",
                s.name(),
                st.of(s),
                100.0 * st.of(s) / sum,
                st.corrected(s),
                100.0 * st.corrected(s) / corrected_sum
            )?;
        }
        writeln!(
            f,
            "  {:<12} {:>8.3} thread-s  {:>5.1}%",
            "timer work",
            st.overhead(),
            100.0 * st.overhead() / sum
        )?;
        writeln!(
            f,
            "  sum          {:>8.3} thread-s  = {:.1}% of threads × wall ({busy:.3} thread-s)",
            st.total(),
            100.0 * st.total() / busy.max(f64::MIN_POSITIVE)
        )?;
        Ok(())
    }

    /// Closest-hit rate of each BVH build quality measured.
    fn fmt_bvh(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if !self.bvh.is_empty() {
            writeln!(f, "BVH build quality (closest hit on the same rays):")?;
        }
        for b in &self.bvh {
            writeln!(
                f,
                "  {:<9} build {:>7.3} s  {:>8.2} Mrays/s",
                b.quality.name(),
                b.build_seconds,
                mrays(&b.closest)
            )?;
        }
        Ok(())
    }
}
