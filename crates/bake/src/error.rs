//! The bake crate's error type.
//!
//! Messages name the object, grid or file concerned and what was expected, so
//! a user can fix a scene file without reading the baker's source.

/// Everything that can go wrong while baking, tracing or reading grid files.
#[derive(Debug, thiserror::Error)]
pub enum BakeError {
    /// A grid cannot be placed, read, written or evaluated
    /// ([`ivg_grid::GridError`]: its message, unchanged).
    #[error(transparent)]
    Grid(#[from] ivg_grid::GridError),
    /// A bake or reference setting is out of range.
    #[error("invalid setting `{setting}`: {message}")]
    InvalidSetting {
        /// The setting's name.
        setting: &'static str,
        /// What is wrong and what was expected.
        message: String,
    },
    /// The scene's geometry cannot be traced.
    #[error("scene geometry: {0}")]
    Geometry(String),
    /// The bake was cancelled through its cancel flag.
    #[error("the bake was cancelled")]
    Cancelled,
    /// A shard, checkpoint or image file could not be written or read, or
    /// is not what ivg wrote.
    #[error(transparent)]
    File(#[from] ivg_scene::FileError),
    /// A round given to a combination ([`crate::combine::Accumulator`])
    /// does not match its vertices.
    #[error("a round returned {samples} samples and {paths} path counts for {vertices} vertices")]
    RoundSize {
        /// Samples returned.
        samples: usize,
        /// Path counts returned.
        paths: usize,
        /// Vertices of the grids.
        vertices: usize,
    },
    /// A grid the scene asks for cannot be baked: the scene's file, the
    /// object and its grid setting, and why.
    #[error("{}: object `{object}`, {setting}: {message}", path.display())]
    SceneGrid {
        /// The scene file (or model) the grid comes from; `<built-in scene>`
        /// for the default scene.
        path: std::path::PathBuf,
        /// The object asking for the grid.
        object: String,
        /// Its grid setting as written (`grid.resolution = [2048, 2048, 2048]`).
        setting: String,
        /// What is wrong, with the limit it passes.
        message: String,
    },
    /// Two surface bakes that are not of one object on one mesh.
    #[error("combining surface rounds: {0}")]
    SurfaceRounds(String),
    /// Shard files that do not make one whole bake (a shard is missing).
    #[error("merge: {0}")]
    Merge(String),
}

impl BakeError {
    /// A [`BakeError::File`]: `path` is not what ivg wrote.
    pub fn file(path: &std::path::Path, message: impl Into<String>) -> BakeError {
        ivg_scene::FileError::invalid(path, message).into()
    }

    /// A [`BakeError::File`]: the operating system refused `path`.
    pub fn io(path: &std::path::Path, source: std::io::Error) -> BakeError {
        ivg_scene::FileError::io(path, source).into()
    }
}

/// The crate's result type.
pub type Result<T, E = BakeError> = std::result::Result<T, E>;
