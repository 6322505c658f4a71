//! The measured table: each light source's and bounce's share of energy and
//! time, beside its status in the plan ([module doc](super)).

use super::account::EffectAccount;
use super::plan::{Effect, EffectPlan, Status};
use crate::path::account::Source;

/// One row of the measured table.
#[derive(Clone, Debug, PartialEq)]
pub struct EffectRow {
    /// What it is.
    pub label: String,
    /// Share of the baked energy, in [0, 1].
    pub energy_share: f64,
    /// Share of the path-tracing time, in [0, 1].
    pub time_share: f64,
    /// Its status in the plan.
    pub status: Status,
}

/// Measured contribution and cost per effect ([module doc](super)).
#[derive(Clone, Debug, PartialEq)]
pub struct EffectTable {
    /// Light sources, then bounces.
    pub rows: Vec<EffectRow>,
    /// Paths the figures come from.
    pub paths: u64,
}

impl EffectTable {
    /// The table of `account` (all grids together) under `plan`.
    pub fn new(plan: &EffectPlan, account: &EffectAccount) -> EffectTable {
        let energy = account.total_energy();
        let time = account.path_seconds;
        let share = |x: f64, of: f64| if of > 0.0 { x / of } else { 0.0 };
        let mut rows = Vec::new();
        for e in plan.entries.iter().filter(|e| e.group == "light") {
            let (source, seconds) = match e.effect {
                Effect::Light(i) => (
                    Source::Punctual(i),
                    account.punctual_seconds.get(i).copied().unwrap_or(0.0),
                ),
                Effect::Emissive => (Source::Emissive, account.emissive_seconds),
                Effect::Environment => (Source::Environment, account.environment_seconds),
                _ => continue,
            };
            rows.push(EffectRow {
                label: e.label.clone(),
                energy_share: share(account.energy(source), energy),
                time_share: share(seconds, time),
                status: e.status,
            });
        }
        let depth = account
            .bounce_energy
            .len()
            .max(account.bounce_seconds.len());
        for k in 0..depth {
            rows.push(EffectRow {
                label: format!("bounce {k}"),
                energy_share: share(account.bounce_energy.get(k).copied().unwrap_or(0.0), energy),
                time_share: share(account.bounce_seconds.get(k).copied().unwrap_or(0.0), time),
                // Measured, so traced.
                status: Status::Simulated,
            });
        }
        EffectTable {
            rows,
            paths: account.paths,
        }
    }
}

impl std::fmt::Display for EffectTable {
    /// A table: effect · share of energy · share of time · status.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "measured contribution and cost ({} timed paths):",
            self.paths
        )?;
        writeln!(
            f,
            "  {:<26} {:>8} {:>8}  status",
            "effect", "energy", "time"
        )?;
        for r in &self.rows {
            writeln!(
                f,
                "  {:<26} {:>7.2}% {:>7.2}%  {}",
                r.label,
                100.0 * r.energy_share,
                100.0 * r.time_share,
                r.status.label()
            )?;
        }
        Ok(())
    }
}
