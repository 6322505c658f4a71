//! Builds the APO and the atlas for one mesh and measures them side by side.
//!
//! ```text
//! cargo run --release -p ivg-apo --example detail_bench -- \
//!     [MESH | --statue T] [--triangles N] [--depth D] [--split-deg A] [--budget-mib M]
//!     [--page P] [--points K] [--method ray|nearest|ray-then-nearest]
//! ```
//!
//! MESH defaults to the 871K-triangle Stanford dragon
//! (`../shared/assets/scans/dragon_vrip.ply.gz`, relative to the workspace),
//! `--statue T` uses the procedural statue of T triangles instead (also the
//! fallback while the PLY loader is not built). The mesh is simplified to N
//! triangles (default 100 000); the angular errors are measured at K random
//! points of the simplified surface against the full mesh's normal found by
//! the transfer's ray cast.

use std::path::PathBuf;
use std::time::Instant;

use anyhow_free::Result;
use ivg_apo::{
    AngularError, Apo, ApoParams, Atlas, AtlasParams, NormalSource, Surface, Transfer,
    TransferMethod, TransferParams, angle_deg, build_apo, build_atlas,
};
use ivg_scene::shapes::{StatueParams, statue};
use ivg_scene::simplify::{Simplified, simplify};
use ivg_scene::{Mesh, SimplifyTarget};
use rayon::prelude::*;

mod anyhow_free {
    pub type Result<T> = std::result::Result<T, Box<dyn std::error::Error>>;
}

struct Args {
    mesh: Option<PathBuf>,
    statue: Option<usize>,
    triangles: u32,
    depth: u32,
    split_deg: f32,
    method: TransferMethod,
    budget_mib: u64,
    page: u32,
    points: usize,
}

fn parse() -> Result<Args> {
    let mut a = Args {
        mesh: None,
        statue: None,
        triangles: 100_000,
        depth: ApoParams::default().max_depth,
        split_deg: ApoParams::default().split_angle_deg,
        method: TransferMethod::default(),
        budget_mib: 64,
        page: 4096,
        points: 200_000,
    };
    let mut it = std::env::args().skip(1);
    while let Some(arg) = it.next() {
        let mut val = || it.next().ok_or(format!("{arg} needs a value"));
        match arg.as_str() {
            "--triangles" => a.triangles = val()?.parse()?,
            "--depth" => a.depth = val()?.parse()?,
            "--split-deg" => a.split_deg = val()?.parse()?,
            "--budget-mib" => a.budget_mib = val()?.parse()?,
            "--page" => a.page = val()?.parse()?,
            "--points" => a.points = val()?.parse()?,
            "--method" => {
                a.method = match val()?.as_str() {
                    "ray" => TransferMethod::Ray,
                    "nearest" => TransferMethod::Nearest,
                    "ray-then-nearest" => TransferMethod::RayThenNearest,
                    m => {
                        return Err(format!(
                            "--method {m}: expected ray, nearest or ray-then-nearest"
                        )
                        .into());
                    }
                }
            }
            "--statue" => a.statue = Some(val()?.parse()?),
            s if s.starts_with("--") => return Err(format!("unknown option {s}").into()),
            s => a.mesh = Some(PathBuf::from(s)),
        }
    }
    Ok(a)
}

fn load(args: &Args) -> Result<Mesh> {
    if let Some(t) = args.statue {
        return Ok(statue(
            "statue",
            StatueParams {
                triangles: t,
                ..StatueParams::default()
            },
        ));
    }
    let path = args
        .mesh
        .clone()
        .unwrap_or_else(|| ivg_testdata::assets_root().join("scans/dragon_vrip.ply.gz"));
    match ivg_scene::load(&path) {
        Ok(scene) => {
            let meshes: Vec<Mesh> = scene.objects.into_iter().map(|o| o.mesh).collect();
            Ok(Mesh::merge(&path.display().to_string(), meshes))
        }
        Err(e) if e.to_string().contains("not built yet") => {
            println!("note: {e}; using the procedural statue (871 000 triangles) instead");
            Ok(statue(
                "statue",
                StatueParams {
                    triangles: 871_000,
                    ..StatueParams::default()
                },
            ))
        }
        Err(e) => Err(e.into()),
    }
}

fn peak_rss_mib() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmHWM:"))
                .and_then(|l| l.split_whitespace().nth(1)?.parse::<f64>().ok())
        })
        .map_or(f64::NAN, |kb| kb / 1024.0)
}

fn cpu_name() -> String {
    std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .map(|l| l.split(':').nth(1).unwrap_or("").trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into())
}

fn mib(b: usize) -> f64 {
    b as f64 / (1 << 20) as f64
}

fn main() -> Result<()> {
    let args = parse()?;
    println!(
        "CPU: {} ({} rayon threads)",
        cpu_name(),
        rayon::current_num_threads()
    );
    let t = Instant::now();
    let full = load(&args)?;
    println!(
        "full mesh `{}`: {} triangles, loaded in {:.2} s",
        full.name,
        full.triangle_count(),
        t.elapsed().as_secs_f64()
    );
    let t = Instant::now();
    let simple = simplify(&full, SimplifyTarget::Triangles(args.triangles));
    let extent = full.bounds().size().max_element();
    println!(
        "simplified to {} triangles in {:.2} s, error {:.5} ({:.4}% of the extent {extent:.4})",
        simple.mesh.triangle_count(),
        t.elapsed().as_secs_f64(),
        simple.error,
        100.0 * simple.error / extent
    );

    let t = Instant::now();
    let transfer = Transfer::new(
        &full,
        TransferParams {
            method: args.method,
            ..TransferParams::from_error(simple.error, extent)
        },
    )?;
    let index_s = t.elapsed().as_secs_f64();
    println!(
        "transfer index (BVH over the full mesh): {:.1} MiB, built in {index_s:.2} s, search distance {:.5}",
        mib(transfer.memory_bytes()),
        transfer.params.max_distance
    );

    let apo = apo(&args, &transfer, &simple, index_s)?;
    let [atlas, atlas_apo] = atlases(&args, &transfer, &apo, &simple, index_s)?;
    errors(&args, &full, &simple, extent, &apo, [&atlas, &atlas_apo])?;
    files(&apo, &atlas)?;
    println!("peak resident memory: {:.0} MiB", peak_rss_mib());
    println!(
        "paper (Pacanowski et al. 2008, Lucy 15M triangles, 2008 hardware): APO 21 MB built in 4-7 min, atlas 45 MB in 5-10 min"
    );
    Ok(())
}

/// Builds the APO and prints its figures (`index_s`: the transfer index's build time).
fn apo(args: &Args, transfer: &Transfer, simple: &Simplified, index_s: f64) -> Result<Apo> {
    let apo_params = ApoParams {
        max_depth: args.depth,
        split_angle_deg: args.split_deg,
        ..ApoParams::default()
    };
    let (apo, s) = build_apo(transfer, &simple.mesh, &apo_params)?;
    println!(
        "APO: depth {} (leaf {:.5}), {} nodes, {} leaves, {:.2} MiB; {} samples ({:.2}% transferred); built in {:.2} s (+ {index_s:.2} s index), of which transfer {:.2} s",
        apo.max_depth,
        apo.size / (1u32 << apo.max_depth) as f32,
        s.nodes,
        s.leaves,
        mib(s.bytes),
        s.samples,
        100.0 * s.transferred as f64 / s.samples as f64,
        s.build_seconds,
        s.transfer_seconds
    );
    println!("     leaves per depth: {:?}", s.leaves_per_depth);
    Ok(apo)
}

/// Builds the atlas from the full mesh and the one from the APO, and
/// prints their figures.
fn atlases(
    args: &Args,
    transfer: &Transfer,
    apo: &Apo,
    simple: &Simplified,
    index_s: f64,
) -> Result<[Atlas; 2]> {
    let atlas_params = AtlasParams {
        budget_bytes: args.budget_mib << 20,
        page_size: args.page,
        ..AtlasParams::default()
    };
    let (atlas, a) = build_atlas(NormalSource::Full(transfer), &simple.mesh, &atlas_params)?;
    println!(
        "atlas: {} page(s) of {}², {:.1} texels per unit ({:.1} texels per triangle), {:.2} MiB, occupancy {:.1}% (triangles {:.1}%), {} misses; built in {:.2} s (+ {index_s:.2} s index), of which packing {:.2} s",
        a.layers,
        a.page_size,
        a.texel_density,
        a.baked_texels as f64 / simple.mesh.triangle_count() as f64,
        mib(a.bytes),
        100.0 * a.occupancy,
        100.0 * a.triangle_coverage,
        a.misses,
        a.build_seconds,
        a.pack_seconds
    );
    let (atlas_apo, b) = build_atlas(NormalSource::Apo(apo), &simple.mesh, &atlas_params)?;
    println!(
        "atlas baked from the APO: built in {:.2} s, {} texels without an APO leaf",
        b.build_seconds, b.misses
    );
    Ok([atlas, atlas_apo])
}

/// Prints the angular errors of the simplified normals, the APO and the two
/// atlases at `args.points` random points against the full mesh's normal.
fn errors(
    args: &Args,
    full: &Mesh,
    simple: &Simplified,
    extent: f32,
    apo: &Apo,
    [atlas, atlas_apo]: [&Atlas; 2],
) -> Result<()> {
    // The reference is always the ray cast (then closest point), whatever
    // method built the structures.
    let reference = Transfer::new(full, TransferParams::from_error(simple.error, extent))?;
    let surface = Surface::new(&simple.mesh, false)?;
    let points = surface.random_points(args.points, 0x5eed);
    let rows: Vec<Option<[f32; 4]>> = points
        .par_iter()
        .map(|&(t, bary)| {
            let p = surface.point(t, bary);
            let ni = surface.normal(t, bary);
            let truth = reference.normal_at(p, ni)?;
            Some([
                angle_deg(ni, truth),
                angle_deg(apo.lookup(p, ni), truth),
                angle_deg(atlas.lookup(t, bary)?, truth),
                angle_deg(atlas_apo.lookup(t, bary)?, truth),
            ])
        })
        .collect();
    let rows: Vec<[f32; 4]> = rows.into_iter().flatten().collect();
    let col = |k: usize| AngularError::from_degrees(rows.iter().map(|r| r[k]).collect());
    println!(
        "angular error against the full mesh's normal at {} random points ({} found the full surface):",
        points.len(),
        rows.len()
    );
    println!("  simplified mesh's own normals: {}", col(0));
    println!("  APO:                           {}", col(1));
    println!("  atlas (from the full mesh):    {}", col(2));
    println!("  atlas (from the APO):          {}", col(3));
    Ok(())
}

/// Writes both structures to a temporary folder, reads them back and prints
/// the sizes, the times and whether they came back equal.
fn files(apo: &Apo, atlas: &Atlas) -> Result<()> {
    let dir = std::env::temp_dir().join(format!("ivg-apo-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    let t = Instant::now();
    ivg_apo::write_apo(&dir.join("mesh.apo"), apo)?;
    ivg_apo::write_atlas(&dir.join("mesh.atlas"), atlas)?;
    let write_s = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let back = ivg_apo::read_apo(&dir.join("mesh.apo"))?;
    let back_atlas = ivg_apo::read_atlas(&dir.join("mesh.atlas"))?;
    println!(
        "files: {:.2} MiB .apo + {:.2} MiB .atlas, written in {write_s:.2} s, read and validated in {:.2} s (equal: {})",
        mib(std::fs::metadata(dir.join("mesh.apo"))?.len() as usize),
        mib(std::fs::metadata(dir.join("mesh.atlas"))?.len() as usize),
        t.elapsed().as_secs_f64(),
        back == *apo && back_atlas == *atlas
    );
    std::fs::remove_dir_all(&dir)?;
    Ok(())
}
