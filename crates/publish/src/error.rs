//! The errors of publishing a site: each names the file, the object or the
//! option it is about and what was expected.

use std::path::PathBuf;

/// What went wrong while publishing.
#[derive(Debug, thiserror::Error)]
pub enum PublishError {
    /// A file of the site could not be written or read.
    #[error("{}: {message}", path.display())]
    File {
        /// The file.
        path: PathBuf,
        /// What happened.
        message: String,
    },
    /// An object's mesh could not be encoded.
    #[error("object `{object}`: {message}")]
    Mesh {
        /// The object.
        object: String,
        /// What is wrong.
        message: String,
    },
    /// An object's surface bake does not fit the mesh published for it.
    #[error("object `{object}`, surface bake {file}: {message}")]
    Surface {
        /// The object.
        object: String,
        /// Its surface file's name in the bake folder (`<object>.surface.exr`).
        file: String,
        /// What is wrong.
        message: String,
    },
    /// Encoding failed (glTF, JSON, PNG).
    #[error("encoding: {0}")]
    Encode(String),
    /// The renderer's packing refused the scene, grids or detail.
    #[error(transparent)]
    Render(#[from] ivg_render::RenderError),
    /// An object's terms forbid copying its file into a site.
    #[error(
        "object `{object}`: its terms forbid redistribution ({terms}); a published site copies \
         its mesh. Remove it from the scene, or pass --allow-restricted if you have permission"
    )]
    Restricted {
        /// The object.
        object: String,
        /// Its terms as the scene file states them.
        terms: String,
    },
    /// The site does not fit `--budget-mb` even after dropping what can be dropped.
    #[error(
        "the site is {bytes} bytes, over the budget of {budget} bytes ({tried}); raise --budget-mb or simplify the scene further"
    )]
    OverBudget {
        /// Bytes of the smallest site tried.
        bytes: u64,
        /// The budget.
        budget: u64,
        /// What was tried.
        tried: String,
    },
    /// A camera index or another option does not fit the scene.
    #[error("{0}")]
    Invalid(String),
}

/// A result with a [`PublishError`].
pub type Result<T> = std::result::Result<T, PublishError>;
