//! The knobs `ivg study` turns, one at a time from the scene's own settings,
//! and the configurations (bake inputs) each setting needs.
//!
//! A [`Config`] is what a bake depends on (grid scale, simplification,
//! paths, bounces); bakes are cached by it, so a setting shared by several
//! knobs (the scene's own one at the study's path count) is baked once. A
//! [`Point`] is one measured setting of one knob: its config, how its
//! estimate is formed from bakes (one bake, or the mean of several
//! independent ones for path counts beyond the scene's), and the storage
//! precision and reconstruction basis it is evaluated in.

use std::fmt;
use std::str::FromStr;

use anyhow::{Result, bail};
use ivg_grid::Precision;
use ivg_grid::basis::Basis;
use ivg_scene::{GridSize, GridSpec, Scene, SimplifyTarget};

/// One study knob.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Knob {
    /// Paths per grid vertex.
    Paths,
    /// 3D grid resolution per axis.
    Volume,
    /// 2D grid resolution per axis.
    Planar,
    /// Simplification target of the baked geometry.
    Simplify,
    /// Storage precision of the grid values.
    Precision,
    /// Bounce cap of the bake's paths.
    Bounces,
    /// Reconstruction basis of the grid lookup.
    Basis,
    /// What lights the scans: their 3D grid at 1×, 2× and 4× per axis, or
    /// a surface bake.
    Representation,
}

impl Knob {
    /// Every knob, in report order.
    pub const ALL: [Knob; 8] = [
        Knob::Paths,
        Knob::Volume,
        Knob::Planar,
        Knob::Simplify,
        Knob::Precision,
        Knob::Bounces,
        Knob::Basis,
        Knob::Representation,
    ];

    /// The name on the command line and in the report.
    pub fn name(self) -> &'static str {
        match self {
            Knob::Paths => "paths",
            Knob::Volume => "grid-3d",
            Knob::Planar => "grid-2d",
            Knob::Simplify => "simplify",
            Knob::Precision => "precision",
            Knob::Bounces => "bounces",
            Knob::Basis => "basis",
            Knob::Representation => "representation",
        }
    }
}

impl fmt::Display for Knob {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Knob {
    type Err = String;

    fn from_str(s: &str) -> Result<Knob, String> {
        Knob::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| {
                let names: Vec<&str> = Knob::ALL.iter().map(|k| k.name()).collect();
                format!("unknown knob `{s}`: expected one of {}", names.join(", "))
            })
    }
}

/// Everything a bake depends on beyond the scene file.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Config {
    /// 3D grid resolution scale, in quarters (4 = the scene's).
    pub volume_quarters: u32,
    /// 2D grid resolution scale, in quarters.
    pub planar_quarters: u32,
    /// Simplification: `None` the scene's targets, `Some(0)` none (full
    /// geometry), `Some(f)` the scene's target triangle counts times `f`.
    pub simplify_factor: Option<u32>,
    /// Paths per vertex.
    pub paths: u32,
    /// Bounce cap.
    pub bounces: u32,
    /// How many independent bakes (seeds) this config needs.
    pub replicas: u32,
    /// Whether the objects with a 3D grid get a surface bake instead.
    pub surface_scans: bool,
}

impl Config {
    /// The grid count a bake of this config has per vertex count of the
    /// scene's: `(volume vertices, planar vertices)` scale factors.
    pub fn vertex_scale(&self) -> (f64, f64) {
        let v = f64::from(self.volume_quarters) / 4.0;
        let p = f64::from(self.planar_quarters) / 4.0;
        (v * v * v, p * p)
    }
}

/// How a point's two estimates are formed from its config's replicas.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Estimate {
    /// Replicas 0 and 1 are the two independent estimates.
    Pair,
    /// Mean of replicas 0..k/2 against mean of k/2..k (k independent bakes,
    /// `k/2` times the config's paths each).
    MeanOfHalves(u32),
    /// The mean of all k replicas (k times the paths): its error is
    /// measured directly, its noise is that of `MeanOfHalves(k)` over √2
    /// (variance of a mean of independent bakes).
    MeanOfAll(u32),
}

/// One measured setting of a knob.
#[derive(Clone, Debug, PartialEq)]
pub struct Point {
    /// The knob.
    pub knob: Knob,
    /// Its setting as text, e.g. `4096`, `2×`, `f16`.
    pub label: String,
    /// The bake inputs.
    pub config: Config,
    /// How the estimate is formed.
    pub estimate: Estimate,
    /// Storage precision at evaluation.
    pub precision: Precision,
    /// Reconstruction basis of the lookup.
    pub basis: Basis,
    /// Whether this is the scene's own setting of the knob.
    pub is_scene_setting: bool,
}

impl Point {
    /// Effective paths per vertex of the estimate.
    pub fn paths(&self) -> u32 {
        match self.estimate {
            Estimate::Pair => self.config.paths,
            Estimate::MeanOfHalves(k) => self.config.paths * k / 2,
            Estimate::MeanOfAll(k) => self.config.paths * k,
        }
    }
}

/// The scene's own settings the study starts from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Baseline {
    /// Paths per vertex the scene asks for.
    pub paths: u32,
    /// Bounce cap the scene asks for.
    pub bounces: u32,
    /// Paths per vertex of the non-path knobs at the scene's grid size.
    pub knob_paths: u32,
    /// Smallest path count of the path knob.
    pub min_paths: u32,
    /// Whether the scene has objects it simplifies.
    pub simplifies: bool,
    /// Whether it has 3D / 2D grids.
    pub has_volume: bool,
    /// Whether it has 2D grids.
    pub has_planar: bool,
}

/// The largest power of two ≤ `x` (≥ 1).
fn pow2_floor(x: f64) -> u32 {
    if x < 2.0 {
        1
    } else {
        1u32 << (x.log2().floor() as u32).min(24)
    }
}

impl Baseline {
    fn config(&self) -> Config {
        Config {
            volume_quarters: 4,
            planar_quarters: 4,
            simplify_factor: None,
            paths: self.knob_paths,
            bounces: self.bounces,
            replicas: 2,
            surface_scans: false,
        }
    }

    /// Paths for a config whose vertex count is `scale` times the scene's:
    /// the knob budget spread over the vertices, a power of two in
    /// `[min_paths, knob_paths]`.
    fn paths_for(&self, scale: f64) -> u32 {
        pow2_floor(f64::from(self.knob_paths) / scale.max(1e-9))
            .clamp(self.min_paths.min(self.knob_paths), self.knob_paths)
    }

    /// Every point of `knob`.
    pub fn points(&self, knob: Knob) -> Vec<Point> {
        let base = self.config();
        match knob {
            Knob::Paths => self.path_points(),
            Knob::Volume | Knob::Planar => self.grid_points(knob),
            Knob::Simplify => self.simplify_points(),
            Knob::Precision => [Precision::F16, Precision::F32]
                .into_iter()
                .map(|p| Point {
                    precision: p,
                    ..knob_point(knob, precision_label(p).into(), base, p == Precision::F16)
                })
                .collect(),
            Knob::Basis => Basis::ALL
                .into_iter()
                .map(|b| Point {
                    basis: b,
                    ..knob_point(knob, b.name().into(), base, b == Basis::DEFAULT)
                })
                .collect(),
            Knob::Bounces => self.bounce_points(),
            Knob::Representation => self.representation_points(),
        }
    }

    /// The scans' 3D grids at 1×, 2× and 4× per axis and a surface bake,
    /// all at the knob's paths per vertex (unlike [`Knob::Volume`], which
    /// spreads them, so that the room's 2D grids stay as they are and only
    /// the scans' representation differs); none without a 3D grid.
    fn representation_points(&self) -> Vec<Point> {
        if !self.has_volume {
            return Vec::new();
        }
        let base = self.config();
        let mut out: Vec<Point> = [4, 8, 16]
            .into_iter()
            .map(|q| {
                let c = Config {
                    volume_quarters: q,
                    ..base
                };
                knob_point(
                    Knob::Representation,
                    format!("grid {}", scale_label(q)),
                    c,
                    q == 4,
                )
            })
            .collect();
        let surface = Config {
            surface_scans: true,
            ..base
        };
        out.push(knob_point(
            Knob::Representation,
            "surface".into(),
            surface,
            false,
        ));
        out
    }

    /// Grid spacings of the volume or the planar grids (`knob`) from half
    /// to four times the scene's, paths spread over the vertices; none when
    /// the scene has no grid of that kind.
    fn grid_points(&self, knob: Knob) -> Vec<Point> {
        let base = self.config();
        let present = if knob == Knob::Volume {
            self.has_volume
        } else {
            self.has_planar
        };
        if !present {
            return Vec::new();
        }
        [2, 4, 8, 16]
            .into_iter()
            .map(|q| {
                let mut c = base;
                if knob == Knob::Volume {
                    c.volume_quarters = q;
                } else {
                    c.planar_quarters = q;
                }
                let (sv, sp) = c.vertex_scale();
                c.paths = self.paths_for(if knob == Knob::Volume { sv } else { sp });
                knob_point(knob, scale_label(q), c, q == 4)
            })
            .collect()
    }

    /// The full meshes, 4× the scene's simplification and the scene's;
    /// none when the scene simplifies nothing.
    fn simplify_points(&self) -> Vec<Point> {
        if !self.simplifies {
            return Vec::new();
        }
        let base = self.config();
        [
            (Some(0), "full"),
            (Some(4), "4× scene's"),
            (None, "scene's"),
        ]
        .into_iter()
        .map(|(f, label)| {
            let mut c = base;
            c.simplify_factor = f;
            knob_point(Knob::Simplify, label.into(), c, f.is_none())
        })
        .collect()
    }

    /// Bounce caps 1, 2, 3, 4, 8 and the scene's.
    fn bounce_points(&self) -> Vec<Point> {
        let base = self.config();
        let mut caps = vec![1, 2, 3, 4, 8, self.bounces];
        caps.sort_unstable();
        caps.dedup();
        caps.into_iter()
            .map(|b| {
                let mut c = base;
                c.bounces = b;
                knob_point(Knob::Bounces, b.to_string(), c, b == self.bounces)
            })
            .collect()
    }

    /// Powers of 4 from `min_paths` to the scene's count, each a pair of
    /// bakes; then 2× and 4× the scene's as means of 4 independent bakes at
    /// the scene's count (a 4× bake pair would cost twice as much).
    fn path_points(&self) -> Vec<Point> {
        let mut out = Vec::new();
        let mut n = self.min_paths.min(self.paths);
        let config = |paths, replicas| Config {
            paths,
            replicas,
            ..self.config()
        };
        let point = |paths: u32, config: Config, estimate| Point {
            knob: Knob::Paths,
            label: paths.to_string(),
            config,
            estimate,
            precision: Precision::F16,
            basis: Basis::DEFAULT,
            is_scene_setting: paths == self.paths && estimate == Estimate::Pair,
        };
        while n < self.paths {
            out.push(point(n, config(n, 2), Estimate::Pair));
            n *= 4;
        }
        let scene = config(self.paths, 4);
        out.push(point(self.paths, scene, Estimate::Pair));
        out.push(point(2 * self.paths, scene, Estimate::MeanOfHalves(4)));
        out.push(point(4 * self.paths, scene, Estimate::MeanOfAll(4)));
        out
    }
}

fn scale_label(quarters: u32) -> String {
    match quarters {
        2 => "½×".into(),
        q => format!("{}×", q / 4),
    }
}

fn precision_label(p: Precision) -> &'static str {
    match p {
        Precision::F16 => "f16",
        Precision::F32 => "f32",
    }
}

/// Scales a grid resolution by `quarters / 4` per axis (at least 2).
fn scaled(r: u32, quarters: u32) -> u32 {
    ((u64::from(r) * u64::from(quarters)).div_ceil(4) as u32).max(2)
}

/// A grid size refined by `quarters / 4` per axis: more vertices, or a
/// cell that much smaller.
fn refined<const N: usize>(size: GridSize<N>, quarters: u32) -> GridSize<N> {
    match size {
        GridSize::Vertices(r) => GridSize::Vertices(r.map(|r| scaled(r, quarters))),
        GridSize::Cell(c) => GridSize::Cell(c * 4.0 / quarters.max(1) as f32),
    }
}

/// The most vertices along an axis a size names outright (a cell size is
/// checked when the grid is laid out).
fn largest_axis<const N: usize>(size: &GridSize<N>) -> u32 {
    match size {
        GridSize::Vertices(r) => r.iter().copied().max().unwrap_or(0),
        GridSize::Cell(_) => 0,
    }
}

/// The scene as `config` bakes it (before simplification): grids rescaled
/// and simplification targets changed.
pub fn configure(scene: &Scene, config: &Config) -> Result<Scene> {
    let mut out = scene.clone();
    if config.surface_scans {
        out.scans_as_surfaces(ivg_scene::SurfaceSpec::DEFAULT);
    }
    for object in &mut out.objects {
        match &mut object.grid {
            Some(GridSpec::Volume { resolution, .. }) => {
                *resolution = refined(*resolution, config.volume_quarters);
            }
            Some(GridSpec::Planar { resolution, .. }) => {
                *resolution = refined(*resolution, config.planar_quarters);
            }
            None => {}
        }
        object.simplify = match (config.simplify_factor, object.simplify) {
            (None, s) => s,
            (Some(0), _) => None,
            (Some(f), Some(target)) => {
                let t = target.target_count(object.mesh.triangle_count()) as u64 * u64::from(f);
                (t < object.mesh.triangle_count() as u64)
                    .then(|| SimplifyTarget::Triangles(t.min(u64::from(u32::MAX)) as u32))
            }
            (Some(_), None) => None,
        };
    }
    let largest = out
        .objects
        .iter()
        .filter_map(|o| match &o.grid {
            Some(GridSpec::Volume { resolution, .. }) => Some(largest_axis(resolution)),
            Some(GridSpec::Planar { resolution, .. }) => Some(largest_axis(resolution)),
            None => None,
        })
        .max()
        .unwrap_or(0);
    if largest > ivg_scene::scene::MAX_GRID_RESOLUTION {
        bail!(
            "a grid scaled by the study would have {largest} vertices along an axis \
             (at most {}): leave out the grid knobs or use a coarser scene",
            ivg_scene::scene::MAX_GRID_RESOLUTION
        );
    }
    Ok(out)
}

/// A point of `knob` at `config`: a pair of bakes, f16, the default basis
/// (`scene`: it is the scene's own setting).
fn knob_point(knob: Knob, label: String, config: Config, scene: bool) -> Point {
    Point {
        knob,
        label,
        config,
        estimate: Estimate::Pair,
        precision: Precision::F16,
        basis: Basis::DEFAULT,
        is_scene_setting: scene,
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    fn baseline() -> Baseline {
        Baseline {
            paths: 16384,
            bounces: 16,
            knob_paths: 2048,
            min_paths: 64,
            simplifies: true,
            has_volume: true,
            has_planar: true,
        }
    }

    #[test]
    fn knob_names_round_trip_and_unknown_ones_are_refused() {
        for k in Knob::ALL {
            assert_eq!(k.name().parse::<Knob>().unwrap(), k);
        }
        let err = "resolution".parse::<Knob>().unwrap_err();
        assert!(
            err.contains("unknown knob `resolution`") && err.contains("grid-3d"),
            "{err}"
        );
    }

    #[test]
    fn path_points_are_powers_of_four_up_to_four_times_the_scene() {
        let points = baseline().points(Knob::Paths);
        let paths: Vec<u32> = points.iter().map(|p| p.paths()).collect();
        assert_eq!(paths, [64, 256, 1024, 4096, 16384, 32768, 65536]);
        assert_eq!(points.iter().filter(|p| p.is_scene_setting).count(), 1);
        // The three top points share one config of four replicas.
        assert!(
            points[4..]
                .iter()
                .all(|p| p.config == points[4].config && p.config.replicas == 4)
        );
    }

    #[test]
    fn finer_grids_get_fewer_paths_within_bounds() {
        let points = baseline().points(Knob::Volume);
        let paths: Vec<u32> = points.iter().map(|p| p.config.paths).collect();
        // ½× has 1/8 the vertices but never more than the knob budget.
        assert_eq!(paths, [2048, 2048, 256, 64]);
        assert_eq!(scaled(8, 2), 4);
        assert_eq!(scaled(16, 16), 64);
        assert_eq!(scaled(3, 2), 2);
    }

    #[test]
    fn absent_features_have_no_points() {
        let b = Baseline {
            simplifies: false,
            has_planar: false,
            ..baseline()
        };
        assert!(b.points(Knob::Simplify).is_empty());
        assert!(b.points(Knob::Planar).is_empty());
        assert_eq!(b.points(Knob::Bounces).len(), 6);
        let no_volume = Baseline {
            has_volume: false,
            ..baseline()
        };
        assert!(no_volume.points(Knob::Representation).is_empty());
    }

    #[test]
    fn representations_are_the_grid_at_three_scales_and_a_surface_bake() {
        let points = baseline().points(Knob::Representation);
        let labels: Vec<&str> = points.iter().map(|p| p.label.as_str()).collect();
        assert_eq!(labels, ["grid 1×", "grid 2×", "grid 4×", "surface"]);
        assert!(points[3].config.surface_scans && !points[0].config.surface_scans);
        assert!(points.iter().all(|p| p.config.paths == 2048), "{points:?}");
        assert!(points[0].is_scene_setting);
        let scene =
            ivg_scene::default_scene::build(ivg_scene::default_scene::DefaultSceneOptions {
                statue_triangles: 2_000,
                simplified_triangles: 500,
            });
        let configured = configure(&scene, &points[3].config).unwrap();
        let statue = configured
            .objects
            .iter()
            .find(|o| o.surface.is_some())
            .unwrap();
        assert!(statue.grid.is_none());
        assert!(
            configured
                .objects
                .iter()
                .all(|o| !matches!(o.grid, Some(GridSpec::Volume { .. })))
        );
    }
}
