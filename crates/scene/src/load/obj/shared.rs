//! The state that tobj's OBJ parse, the MTL loader it calls back and
//! [`load`](super::load) share (tobj holds the line reader while it calls the
//! loader, hence the cells), and the loading of the libraries a `mtllib`
//! statement names.

use std::cell::{Cell, RefCell};
use std::collections::HashSet;
use std::path::{Path, PathBuf};

use crate::error::{Result, SceneError};

use super::mtl::{MtlMaterial, parse_mtl};
use super::paths::resolve;

/// What the OBJ reader, the MTL loader it calls back and the caller share.
/// tobj takes the MTL loader as an `Fn` while it holds the line reader, hence
/// the cells.
pub(super) struct Shared<'a> {
    pub(super) obj: &'a Path,
    dir: PathBuf,
    /// The line tobj is parsing (1-based; 0 before the first).
    pub(super) line: Cell<usize>,
    /// The first error found by the line filter or the MTL loader; once set,
    /// the line filter ends the parse.
    pub(super) error: RefCell<Option<SceneError>>,
    /// The file list of the `mtllib` statement being processed, as written.
    pub(super) mtllib: RefCell<String>,
    /// Materials of all libraries, in tobj's order (so tobj's ids index it).
    pub(super) materials: RefCell<Vec<MtlMaterial>>,
    pub(super) material_names: RefCell<HashSet<String>>,
    /// `usemtl` names that no library defined, with their first line.
    pub(super) unknown_materials: RefCell<Vec<(String, usize)>>,
    pub(super) warnings: RefCell<Vec<String>>,
}

impl<'a> Shared<'a> {
    pub(super) fn new(obj: &'a Path) -> Self {
        Shared {
            obj,
            // `a.obj` has the parent "", which `read_dir` does not accept.
            dir: match obj.parent() {
                Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
                _ => PathBuf::from("."),
            },
            line: Cell::new(0),
            error: RefCell::new(None),
            mtllib: RefCell::new(String::new()),
            materials: RefCell::new(Vec::new()),
            material_names: RefCell::new(HashSet::new()),
            unknown_materials: RefCell::new(Vec::new()),
            warnings: RefCell::new(Vec::new()),
        }
    }

    pub(super) fn fail(&self, e: SceneError) {
        let mut slot = self.error.borrow_mut();
        if slot.is_none() {
            *slot = Some(e);
        }
    }

    /// tobj's material-loader callback for one `mtllib` statement.
    pub(super) fn load_libraries(&self) -> tobj::MTLLoadResult {
        match self.read_libraries() {
            Ok(found) => {
                let names: Vec<String> = found.iter().map(|m| m.name.clone()).collect();
                self.material_names
                    .borrow_mut()
                    .extend(names.iter().cloned());
                self.materials.borrow_mut().extend(found);
                // tobj offsets these ids by the number of materials it already
                // holds, which mirrors `self.materials`; a repeated name maps
                // to its last definition, as in tobj's own loader.
                let list = names
                    .iter()
                    .map(|name| tobj::Material {
                        name: name.clone(),
                        ..Default::default()
                    })
                    .collect();
                let ids = names.into_iter().enumerate().map(|(i, n)| (n, i)).collect();
                Ok((list, ids))
            }
            Err(e) => {
                self.fail(e);
                Err(tobj::LoadError::GenericFailure)
            }
        }
    }

    /// Reads the libraries named by the current `mtllib` statement: the whole
    /// rest of the line as one file name when such a file exists (names may
    /// hold spaces), else each word as a file.
    fn read_libraries(&self) -> Result<Vec<MtlMaterial>> {
        let line = self.line.get();
        let written = self.mtllib.borrow().clone();
        let element = format!("line {line}: mtllib");
        if written.is_empty() {
            return Err(SceneError::parse(
                self.obj,
                element,
                "names no material library",
            ));
        }
        let files: Vec<(PathBuf, bool)> = match resolve(&self.dir, &written) {
            Some(found) => vec![found],
            None => {
                let mut files = Vec::new();
                for name in written.split_whitespace() {
                    let Some(found) = resolve(&self.dir, name) else {
                        return Err(SceneError::parse(
                            self.obj,
                            element,
                            format!(
                                "material library `{name}` not found (looked for {})",
                                self.dir.join(name.replace('\\', "/")).display()
                            ),
                        ));
                    };
                    files.push(found);
                }
                files
            }
        };
        let mut out = Vec::new();
        for (file, inexact) in files {
            if inexact {
                self.warnings.borrow_mut().push(format!(
                    "{}: {element}: `{written}` found as {} (the name differs in case or folder)",
                    self.obj.display(),
                    file.display()
                ));
            }
            let bytes = crate::budget::read_regular(&file).map_err(|e| {
                SceneError::parse(
                    self.obj,
                    element.clone(),
                    format!("cannot read material library: {e}"),
                )
            })?;
            let text = String::from_utf8_lossy(&bytes);
            parse_mtl(&file, &text, &mut out, &mut self.warnings.borrow_mut())?;
        }
        Ok(out)
    }
}
