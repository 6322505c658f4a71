//! Files named inside OBJ and MTL files (material libraries, textures) found
//! on disk: exporters write Windows separators, names in the wrong case and
//! absolute paths of the author's machine, so a name is looked up leniently
//! and the caller warns when it matched only that way.

use std::path::{Component, Path, PathBuf};

/// Finds a file named in an OBJ or MTL file, relative to `dir`: as written
/// (backslashes read as separators), else ignoring case component by
/// component, else by its file name alone in `dir`. Returns the path and
/// whether it matched only inexactly.
pub(super) fn resolve(dir: &Path, written: &str) -> Option<(PathBuf, bool)> {
    let normalized = written.replace('\\', "/");
    let relative = Path::new(&normalized);
    let exact = dir.join(relative);
    // Anything but a folder named exactly is returned, so that a device or
    // pipe is refused by the reader as "not a regular file", not "not found".
    if exact.exists() && !exact.is_dir() {
        return Some((exact, false));
    }
    if relative.is_relative()
        && let Some(found) = find_ignoring_case(dir, relative)
    {
        return Some((found, true));
    }
    let name = relative.file_name()?;
    find_ignoring_case(dir, Path::new(name)).map(|found| (found, true))
}

fn find_ignoring_case(dir: &Path, relative: &Path) -> Option<PathBuf> {
    let mut at = dir.to_path_buf();
    for component in relative.components() {
        match component {
            Component::Normal(name) => {
                let exact = at.join(name);
                if exact.exists() {
                    at = exact;
                    continue;
                }
                let wanted = name.to_string_lossy().to_lowercase();
                let mut matches: Vec<PathBuf> = std::fs::read_dir(&at)
                    .ok()?
                    .filter_map(|e| e.ok())
                    .filter(|e| e.file_name().to_string_lossy().to_lowercase() == wanted)
                    .map(|e| e.path())
                    .collect();
                matches.sort();
                at = matches.into_iter().next()?;
            }
            Component::CurDir => {}
            Component::ParentDir => at.push(".."),
            Component::RootDir | Component::Prefix(_) => return None,
        }
    }
    at.is_file().then_some(at)
}
