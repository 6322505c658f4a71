//! MTL material libraries, read here rather than by tobj (see the module
//! doc of [`obj`](super)): the statements ivg uses, checked with their line,
//! converted to [`Material`]s, and the textures they name decoded once per
//! file and colour space.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use glam::Vec3;

use crate::error::{Result, SceneError};
use crate::load::texture::read_image;
use crate::material::{ColorSpace, Material, NormalMap, NormalMapKind, Texture};

use super::paths::resolve;

/// A texture statement of an MTL material.
#[derive(Clone, Debug)]
struct TextureRef {
    /// The file name as written (options removed).
    file: String,
    /// The statement's keyword as written (`map_Kd`, `bump`, ...).
    keyword: String,
    line: usize,
    /// `-bm`, the bump multiplier.
    bump_multiplier: f32,
}

/// One `newmtl` and the statements ivg uses.
#[derive(Clone, Debug)]
pub(super) struct MtlMaterial {
    pub(super) name: String,
    file: PathBuf,
    diffuse: Option<Vec3>,
    emission: Option<Vec3>,
    diffuse_map: Option<TextureRef>,
    emission_map: Option<TextureRef>,
    bump_map: Option<TextureRef>,
    normal_map: Option<TextureRef>,
}

impl MtlMaterial {
    pub(super) fn to_material(&self, textures: &mut TextureCache) -> Result<Material> {
        let dir = self.file.parent().unwrap_or(Path::new(""));
        let mut texture =
            |r: &TextureRef, space: ColorSpace| textures.get(&self.file, dir, &self.name, r, space);
        let base_color_texture = match &self.diffuse_map {
            Some(r) => Some(texture(r, ColorSpace::Srgb)?),
            None => None,
        };
        let emission_texture = match &self.emission_map {
            Some(r) => Some(texture(r, ColorSpace::Srgb)?),
            None => None,
        };
        let normal_map = match (&self.normal_map, &self.bump_map) {
            (Some(r), _) => Some(NormalMap {
                texture: texture(r, ColorSpace::Linear)?,
                kind: NormalMapKind::TangentSpace,
                scale: 1.0,
            }),
            (None, Some(r)) => Some(NormalMap {
                texture: texture(r, ColorSpace::Linear)?,
                kind: NormalMapKind::Bump,
                scale: r.bump_multiplier,
            }),
            (None, None) => None,
        };
        let defaults = Material::default();
        Ok(Material {
            name: self.name.clone(),
            base_color: self.diffuse.unwrap_or(defaults.base_color),
            base_color_texture,
            emission: self.emission.unwrap_or(Vec3::ZERO),
            emission_texture,
            normal_map,
            double_sided: false,
        })
    }
}

/// Parses an MTL library into `out`. Only the statements ivg uses are
/// checked; the rest (`Ns`, `d`, `illum`, `map_Ka`, ...) are skipped.
pub(super) fn parse_mtl(
    file: &Path,
    text: &str,
    out: &mut Vec<MtlMaterial>,
    warnings: &mut Vec<String>,
) -> Result<()> {
    let mut current: Option<MtlMaterial> = None;
    for (i, raw) in text.lines().enumerate() {
        let number = i + 1;
        let line = raw.trim();
        let Some(keyword) = line.split_whitespace().next() else {
            continue;
        };
        if keyword.starts_with('#') {
            continue;
        }
        let rest = line[keyword.len()..].trim();
        let key = keyword.to_ascii_lowercase();
        if key == "newmtl" {
            if rest.is_empty() {
                return Err(SceneError::parse(
                    file,
                    format!("line {number}: newmtl"),
                    "names no material",
                ));
            }
            out.extend(current.take());
            current = Some(MtlMaterial {
                name: rest.to_string(),
                file: file.to_path_buf(),
                diffuse: None,
                emission: None,
                diffuse_map: None,
                emission_map: None,
                bump_map: None,
                normal_map: None,
            });
            continue;
        }
        let Some(m) = current.as_mut() else {
            continue;
        };
        mtl_statement(file, m, (keyword, &key, rest), number, warnings)?;
    }
    out.extend(current);
    Ok(())
}

/// Applies one statement (`keyword` as written, `key` lower-cased, `rest`
/// after it) of line `number` to material `m`: colours and texture maps.
fn mtl_statement(
    file: &Path,
    m: &mut MtlMaterial,
    (keyword, key, rest): (&str, &str, &str),
    number: usize,
    warnings: &mut Vec<String>,
) -> Result<()> {
    let element = || format!("line {number}: `{keyword}` of material `{}`", m.name);
    match key {
        "kd" | "ke" => {
            let colour =
                parse_colour(rest).map_err(|msg| SceneError::parse(file, element(), msg))?;
            if key == "kd" {
                if colour.max_element() > 1.0 {
                    warnings.push(format!(
                        "{}: {}: albedo {colour} is above 1 (the surface reflects more light than it receives)",
                        file.display(),
                        element()
                    ));
                }
                m.diffuse = Some(colour);
            } else {
                m.emission = Some(colour);
            }
        }
        "map_kd" | "map_ke" | "bump" | "map_bump" | "norm" | "map_kn" => {
            let r = parse_texture_ref(rest, keyword, number)
                .map_err(|msg| SceneError::parse(file, element(), msg))?;
            for ignored in &r.1 {
                warnings.push(format!(
                    "{}: {}: texture option `{ignored}` is not supported and was ignored",
                    file.display(),
                    element()
                ));
            }
            let slot = match key {
                "map_kd" => &mut m.diffuse_map,
                "map_ke" => &mut m.emission_map,
                "bump" | "map_bump" => &mut m.bump_map,
                _ => &mut m.normal_map,
            };
            *slot = Some(r.0);
        }
        _ => {}
    }
    Ok(())
}

/// `r g b` or `r` (grey), linear, finite and non-negative.
fn parse_colour(rest: &str) -> std::result::Result<Vec3, String> {
    let rest = rest.split('#').next().unwrap_or_default();
    let words: Vec<&str> = rest.split_whitespace().collect();
    if let Some(&w) = words.first()
        && (w.eq_ignore_ascii_case("spectral") || w.eq_ignore_ascii_case("xyz"))
    {
        return Err(format!("`{w}` colours are not supported: give r g b"));
    }
    let values: Vec<f32> = words
        .iter()
        .map(|w| w.parse::<f32>())
        .collect::<std::result::Result<_, _>>()
        .map_err(|_| format!("`{rest}` is not a colour: expected r g b (or one grey value)"))?;
    let colour = match values[..] {
        [g] => Vec3::splat(g),
        [r, g, b] => Vec3::new(r, g, b),
        _ => {
            return Err(format!(
                "{} value(s): expected r g b (or one grey value)",
                values.len()
            ));
        }
    };
    if !colour.is_finite() || colour.min_element() < 0.0 {
        return Err(format!("{colour}: values must be finite and ≥ 0"));
    }
    Ok(colour)
}

/// Splits `[-option args...] file name` and returns the reference and the
/// options ivg ignores although they change the look (`-o`, `-s`, `-t`,
/// `-clamp on`, `-mm`), for a warning.
fn parse_texture_ref(
    rest: &str,
    keyword: &str,
    line: usize,
) -> std::result::Result<(TextureRef, Vec<String>), String> {
    let words: Vec<&str> = rest.split_whitespace().collect();
    let is_number = |w: &str| w.parse::<f64>().is_ok();
    let mut i = 0;
    let mut bump_multiplier = 1.0f32;
    let mut ignored = Vec::new();
    while i < words.len() && words[i].starts_with('-') && !is_number(words[i]) {
        let option = words[i];
        let lower = option.to_ascii_lowercase();
        i += 1;
        let args: &[&str] = match lower.as_str() {
            "-bm" | "-boost" | "-texres" | "-imfchan" | "-type" | "-blendu" | "-blendv" | "-cc"
            | "-clamp" => {
                let args = words
                    .get(i..i + 1)
                    .ok_or_else(|| format!("option `{option}` needs a value"))?;
                i += 1;
                args
            }
            "-mm" => {
                let args = words
                    .get(i..i + 2)
                    .ok_or_else(|| format!("option `{option}` needs two values"))?;
                i += 2;
                args
            }
            "-o" | "-s" | "-t" => {
                let start = i;
                while i < words.len() && i - start < 3 && is_number(words[i]) {
                    i += 1;
                }
                if i == start {
                    return Err(format!("option `{option}` needs one to three numbers"));
                }
                &words[start..i]
            }
            _ => return Err(format!("unknown texture option `{option}`")),
        };
        let values: Vec<f64> = args.iter().filter_map(|a| a.parse().ok()).collect();
        let statement = format!("{option} {}", args.join(" "));
        match lower.as_str() {
            "-bm" => {
                bump_multiplier = match values[..] {
                    [v] if v.is_finite() => v as f32,
                    _ => return Err(format!("`{statement}`: expected a finite number")),
                }
            }
            "-o" | "-t" if values.iter().any(|&v| v != 0.0) => ignored.push(statement),
            "-s" if values.iter().any(|&v| v != 1.0) => ignored.push(statement),
            "-clamp" if args[0].eq_ignore_ascii_case("on") => ignored.push(statement),
            "-mm" if values != [0.0, 1.0] => ignored.push(statement),
            _ => {}
        }
    }
    let file = words.get(i..).unwrap_or_default().join(" ");
    if file.is_empty() {
        return Err("names no texture file".into());
    }
    Ok((
        TextureRef {
            file,
            keyword: keyword.to_string(),
            line,
            bump_multiplier,
        },
        ignored,
    ))
}

/// Decoded textures of one OBJ's materials, each file decoded once.
#[derive(Default)]
pub(super) struct TextureCache {
    pub(super) textures: Vec<Texture>,
    /// (file, sRGB?) → index in `textures`.
    ids: HashMap<(PathBuf, bool), usize>,
    /// Names that matched a file only ignoring case (or only by file name):
    /// (MTL file, name as written, file found), each file once.
    inexact: Vec<(PathBuf, String, PathBuf)>,
}

impl TextureCache {
    /// One warning per MTL file listing the names that matched inexactly.
    pub(super) fn inexact_warnings(&self) -> Vec<String> {
        let mut out: Vec<(PathBuf, Vec<String>)> = Vec::new();
        for (mtl, written, found) in &self.inexact {
            let found = found.file_name().unwrap_or_default().to_string_lossy();
            let entry = format!("`{written}` → `{found}`");
            match out.iter_mut().find(|(m, _)| m == mtl) {
                Some((_, list)) => list.push(entry),
                None => out.push((mtl.clone(), vec![entry])),
            }
        }
        out.into_iter()
            .map(|(mtl, list)| {
                format!(
                    "{}: {} texture name(s) match their files only ignoring case or folder: {}",
                    mtl.display(),
                    list.len(),
                    list.join(", ")
                )
            })
            .collect()
    }

    fn get(
        &mut self,
        mtl: &Path,
        dir: &Path,
        material: &str,
        r: &TextureRef,
        space: ColorSpace,
    ) -> Result<usize> {
        let Some((file, inexact)) = resolve(dir, &r.file) else {
            return Err(SceneError::parse(
                mtl,
                format!("line {}: `{}` of material `{material}`", r.line, r.keyword),
                format!(
                    "texture `{}` not found (looked for {}, also ignoring case)",
                    r.file,
                    dir.join(r.file.replace('\\', "/")).display()
                ),
            ));
        };
        if inexact && !self.inexact.iter().any(|(_, _, f)| *f == file) {
            self.inexact
                .push((mtl.to_path_buf(), r.file.clone(), file.clone()));
        }
        let srgb = space == ColorSpace::Srgb;
        if let Some(&id) = self.ids.get(&(file.clone(), srgb)) {
            return Ok(id);
        }
        let texture = match self.ids.get(&(file.clone(), !srgb)) {
            Some(&other) => Texture {
                color_space: space,
                ..self.textures[other].clone()
            },
            None => read_image(&file, space, mtl)?,
        };
        let id = self.textures.len();
        self.textures.push(texture);
        self.ids.insert((file, srgb), id);
        Ok(id)
    }
}
