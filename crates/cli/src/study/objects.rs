//! The study's error by object: a table with one row per measured setting
//! and one column per object (then the scans, the room and the overall
//! figure), a terminal line per setting, and `study-objects.csv`, one line
//! per setting and object.
//!
//! [`Scope`] names the three figures the recommendations are given for: the
//! whole (area-weighted, what the walls dominate), the scans (objects lit
//! by 3D grids) and the room (objects lit by their own 2D grid).

use std::fmt::Write as _;

use ivg_bake::accuracy::{ErrorsByObject, RelativeError, group};

use super::Study;
use super::measure::Measured;

/// Which surfaces a figure covers.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Scope {
    /// Every probe, area-weighted.
    Overall,
    /// The objects lit by 3D grids.
    Scans,
    /// The objects lit by their own 2D grid.
    Room,
}

impl Scope {
    /// All three, overall first.
    pub const ALL: [Scope; 3] = [Scope::Overall, Scope::Scans, Scope::Room];

    /// Its name in tables.
    pub fn name(self) -> &'static str {
        match self {
            Scope::Overall => group::OVERALL,
            Scope::Scans => group::SCANS,
            Scope::Room => group::ROOM,
        }
    }

    /// The total error of `m` over this scope (`None`: no probe there).
    pub fn error(self, m: &Measured) -> Option<&RelativeError> {
        match self {
            Scope::Overall => Some(&m.split.total),
            Scope::Scans => m.by_object.scans.as_ref(),
            Scope::Room => m.by_object.room.as_ref(),
        }
    }

    /// Whether any measured setting has a probe in this scope.
    pub fn present(self, study: &Study) -> bool {
        study.rows.iter().any(|r| self.error(&r.measured).is_some())
    }
}

/// `## Error by object`: one row per setting, one column per object, then
/// the scans, the room and overall ([`crate::accuracy::markdown_table`]).
pub fn markdown_table(study: &Study) -> String {
    let rows: Vec<(String, &ErrorsByObject)> = study
        .rows
        .iter()
        .map(|r| {
            let p = &r.measured.point;
            (format!("{} = {}", p.knob, p.label), &r.measured.by_object)
        })
        .collect();
    if rows.is_empty() {
        return String::new();
    }
    format!(
        "\n## Error by object (total error of each setting)\n\n{}",
        crate::accuracy::markdown_table("setting", &rows)
    )
}

/// One terminal line per setting: the scans, the room and the worst object.
pub fn terminal_line(m: &Measured) -> String {
    let mut s = String::new();
    for scope in [Scope::Scans, Scope::Room] {
        if let Some(e) = scope.error(m) {
            let _ = write!(s, "  {} {e}", scope.name());
        }
    }
    if let Some(w) = m.by_object.worst() {
        let _ = write!(s, "  worst `{}` {}", w.name, w.error);
    }
    s
}

/// `study-objects.csv`: `knob,setting,object,scan,probes,error,error_lo,error_hi`.
pub fn csv_text(study: &Study) -> String {
    let mut s = String::from("knob,setting,object,scan,probes,error,error_lo,error_hi\n");
    for r in &study.rows {
        let m = &r.measured;
        for o in &m.by_object.objects {
            let [lo, hi] = o.error.rms_ci();
            let _ = writeln!(
                s,
                "{},{},{},{},{},{:.6},{:.6},{:.6}",
                m.point.knob,
                m.point.label,
                csv_field(&o.name),
                o.scan,
                o.error.count,
                o.error.rms(),
                lo,
                hi
            );
        }
    }
    s
}

/// `name` as one CSV field (quoted when it holds a comma, quote or newline).
fn csv_field(name: &str) -> String {
    if name.contains([',', '"', '\n']) {
        format!("\"{}\"", name.replace('"', "\"\""))
    } else {
        name.to_string()
    }
}
