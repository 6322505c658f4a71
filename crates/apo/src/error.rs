//! The crate's error type: every message names the mesh, file or parameter
//! and what was expected.

use std::path::PathBuf;

/// Errors from building, looking up, writing and reading detail structures.
#[derive(Debug, thiserror::Error)]
pub enum ApoError {
    /// A mesh with no (non-degenerate) triangles.
    #[error("mesh `{mesh}` has no triangles with non-zero area")]
    EmptyMesh {
        /// Mesh name.
        mesh: String,
    },
    /// A vertex coordinate or normal that is NaN or infinite.
    #[error("mesh `{mesh}`: vertex {vertex} is not finite")]
    NonFinite {
        /// Mesh name.
        mesh: String,
        /// Vertex index.
        vertex: usize,
    },
    /// A triangle index out of range.
    #[error(
        "mesh `{mesh}`: triangle {triangle} uses vertex {vertex}, but the mesh has {vertices} vertices"
    )]
    IndexOutOfRange {
        /// Mesh name.
        mesh: String,
        /// Triangle index.
        triangle: usize,
        /// Offending vertex index.
        vertex: u32,
        /// Vertex count.
        vertices: usize,
    },
    /// A zero-area triangle in the simplified mesh (it has no surface to carry detail).
    #[error(
        "simplified mesh `{mesh}`: triangle {triangle} has zero area (repair it with Mesh::finish)"
    )]
    DegenerateTriangle {
        /// Mesh name.
        mesh: String,
        /// Triangle index.
        triangle: usize,
    },
    /// An edge shared by more than two triangles of the simplified mesh.
    #[error(
        "simplified mesh `{mesh}`: edge ({a}, {b}) is shared by {count} triangles (non-manifold, rejected by `reject_non_manifold`)"
    )]
    NonManifoldEdge {
        /// Mesh name.
        mesh: String,
        /// First vertex of the edge.
        a: u32,
        /// Second vertex of the edge.
        b: u32,
        /// Number of triangles on the edge.
        count: usize,
    },
    /// The transfer found the full surface for too few samples: the
    /// simplified mesh does not match the full one (or the bound is too small).
    #[error(
        "normal transfer found the full mesh within {max_distance} scene units for only {found} of {total} samples (need {needed:.0}%): does the simplified mesh match the full one?"
    )]
    NoTransfer {
        /// Samples that found the full surface.
        found: usize,
        /// Samples tried.
        total: usize,
        /// Search distance in scene units.
        max_distance: f32,
        /// Required percentage.
        needed: f32,
    },
    /// An APO used as the atlas's normal source does not cover the mesh
    /// (it was built over another one).
    #[error(
        "the APO has leaves for only {found} of {total} atlas texels (need {needed:.0}%): was it built over this simplified mesh?"
    )]
    ApoDoesNotCover {
        /// Texels that found a leaf.
        found: usize,
        /// Texels baked.
        total: usize,
        /// Required percentage.
        needed: f32,
    },
    /// A parameter outside its valid range.
    #[error("parameter `{name}` = {value}: expected {expected}")]
    InvalidParameter {
        /// Parameter name.
        name: &'static str,
        /// Value given.
        value: String,
        /// What was expected.
        expected: &'static str,
    },
    /// The octree needs more nodes than its 23-bit child pointers address.
    #[error(
        "the octree needs {nodes} nodes, more than the {max} its child pointers address; lower `max_depth` or raise `split_angle_deg`"
    )]
    TooManyNodes {
        /// Nodes needed.
        nodes: usize,
        /// Addressable nodes.
        max: usize,
    },
    /// The atlas cannot hold the mesh within the memory budget or texture limits.
    #[error("atlas: {reason}")]
    AtlasDoesNotFit {
        /// What did not fit.
        reason: String,
    },
    /// A file could not be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// A file that is not a valid detail file of this version.
    #[error("{}: {reason}", path.display())]
    BadFile {
        /// The file.
        path: PathBuf,
        /// What was wrong.
        reason: String,
    },
    /// A build step of one object failed (`step`: "full-mesh BVH", "APO", "atlas").
    #[error("object `{object}`: {step}: {source}")]
    Object {
        /// The object's name.
        object: String,
        /// The step that failed.
        step: &'static str,
        /// Why.
        source: Box<ApoError>,
    },
    /// The build was cancelled through its cancel flag.
    #[error("the detail build was cancelled")]
    Cancelled,
}

/// Shorthand for results of this crate.
pub type Result<T> = std::result::Result<T, ApoError>;

impl ApoError {
    pub(crate) fn io(path: &std::path::Path, source: std::io::Error) -> ApoError {
        ApoError::Io {
            path: path.to_path_buf(),
            source,
        }
    }

    pub(crate) fn bad_file(path: &std::path::Path, reason: impl Into<String>) -> ApoError {
        ApoError::BadFile {
            path: path.to_path_buf(),
            reason: reason.into(),
        }
    }

    pub(crate) fn param(
        name: &'static str,
        value: impl ToString,
        expected: &'static str,
    ) -> ApoError {
        ApoError::InvalidParameter {
            name,
            value: value.to_string(),
            expected,
        }
    }
}
