//! The renderer's error type.

use std::path::PathBuf;

/// Everything the renderer can fail at. Messages name the object, material,
/// texture or file involved and what was expected.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// No graphics adapter exists (no GPU driver, no Vulkan loader, no lavapipe).
    #[error("no graphics adapter found: {0}")]
    NoAdapter(String),
    /// The adapter refused to create a device.
    #[error("could not create a device on `{adapter}`: {message}")]
    RequestDevice {
        /// Adapter name.
        adapter: String,
        /// wgpu's message.
        message: String,
    },
    /// wgpu reported a validation or out-of-memory error inside an error scope.
    #[error("wgpu error while {during}: {message}")]
    Wgpu {
        /// What the renderer was doing.
        during: String,
        /// wgpu's message.
        message: String,
    },
    /// Reading a texture back to the CPU failed.
    #[error("reading back the {what}: {message}")]
    Readback {
        /// What was read.
        what: String,
        /// Why it failed.
        message: String,
    },
    /// The scene holds something the renderer cannot draw.
    #[error("scene: {element}: {message}")]
    InvalidScene {
        /// The object, material or texture.
        element: String,
        /// What was expected.
        message: String,
    },
    /// A baked grid that does not fit the scene or the device.
    #[error("grid of object `{object}`: {message}")]
    Grid {
        /// The object the grid names.
        object: String,
        /// What was expected.
        message: String,
    },
    /// A surface bake that does not fit the object's mesh or the device.
    #[error("surface bake of object `{object}`: {message}")]
    Surface {
        /// The object the bake names.
        object: String,
        /// What was expected.
        message: String,
    },
    /// An APO or atlas that does not fit the object it is given to.
    #[error("detail of object `{object}`: {message}")]
    Detail {
        /// The object.
        object: String,
        /// What was expected.
        message: String,
    },
    /// An `.apo` or `.atlas` file that does not read (the message names it).
    #[error(transparent)]
    DetailRead(#[from] ivg_apo::ApoError),
    /// A size, format or option outside what the renderer supports.
    #[error("{0}")]
    Unsupported(String),
    /// Writing an image file failed.
    #[error("writing {path}: {message}")]
    WriteImage {
        /// The file.
        path: PathBuf,
        /// Why.
        message: String,
    },
}

/// Shorthand for results of this crate.
pub type Result<T, E = RenderError> = std::result::Result<T, E>;
