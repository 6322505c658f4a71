//! The viewer's error type.
//!
//! The viewer's own failures (a thread that would not start or died, no
//! cache folder, a refinement round that does not fit) and the libraries'
//! errors it passes on (scene loading, baking, detail structures,
//! rendering, cache files), so the app can tell a cancel from a failure by
//! its variant ([`ViewerError::is_cancelled`]) rather than by its text.
//! Library errors are shown as the library words them: they already name
//! the file, object or setting concerned.

use std::path::PathBuf;

/// Everything a background job, the cache or the app can fail at.
#[derive(Debug, thiserror::Error)]
pub enum ViewerError {
    /// The scene file could not be read or is not a scene.
    #[error(transparent)]
    Scene(#[from] ivg_scene::SceneError),
    /// Baking failed.
    #[error(transparent)]
    Bake(#[from] ivg_bake::BakeError),
    /// Reading or writing a grid folder failed.
    #[error(transparent)]
    Grid(#[from] ivg_grid::GridError),
    /// Building, reading or writing detail structures (APO, atlas) failed.
    #[error(transparent)]
    Apo(#[from] ivg_apo::ApoError),
    /// The renderer refused grids, detail or a readback.
    #[error(transparent)]
    Render(#[from] ivg_render::RenderError),
    /// A cache folder could not be created or renamed.
    #[error("{}: {source}", path.display())]
    Io {
        /// The folder concerned.
        path: PathBuf,
        /// The operating system's reason.
        source: std::io::Error,
    },
    /// The operating system would not start a background thread.
    #[error("cannot start the {name} thread: {source}")]
    ThreadStart {
        /// The job's name.
        name: String,
        /// The operating system's reason.
        source: std::io::Error,
    },
    /// A background thread ended without a result (a panic in a library).
    #[error("the {stage} thread stopped without a result (see the log)")]
    ThreadDied {
        /// The job's stage when it died.
        stage: String,
    },
    /// Neither `XDG_CACHE_HOME` nor `HOME` is set, so nothing is cached.
    #[error("no cache folder (neither XDG_CACHE_HOME nor HOME is set)")]
    NoCacheFolder,
    /// GPU work was asked for before a scene was shown.
    #[error("no GPU state")]
    NoGpuState,
    /// `--screenshot` asked for the image before a frame was drawn.
    #[error("no scene image has been drawn yet")]
    NoImage,
    /// The scene image read back is smaller than its size says.
    #[error("read back fewer bytes than the image holds")]
    ShortImage,
    /// A refinement round failed (or was cancelled).
    #[error("refinement round {round}: {source}")]
    Round {
        /// The round, 1 for the preview.
        round: usize,
        /// Why.
        source: Box<ViewerError>,
    },
    /// The refinement stopped with an error (its rounds so far stay).
    #[error("refinement failed: {0}")]
    Refinement(Box<ViewerError>),
}

impl ViewerError {
    /// Whether the work stopped because it was asked to (a cancel flag),
    /// not because something failed.
    pub fn is_cancelled(&self) -> bool {
        match self {
            ViewerError::Bake(ivg_bake::BakeError::Cancelled)
            | ViewerError::Apo(ivg_apo::ApoError::Cancelled) => true,
            ViewerError::Round { source, .. } => source.is_cancelled(),
            ViewerError::Refinement(source) => source.is_cancelled(),
            _ => false,
        }
    }
}

/// The viewer's result type.
pub type Result<T, E = ViewerError> = std::result::Result<T, E>;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cancels_are_told_from_failures_through_the_wrapping() {
        let cancelled = ViewerError::Round {
            round: 2,
            source: Box::new(ivg_bake::BakeError::Cancelled.into()),
        };
        assert!(cancelled.is_cancelled());
        assert_eq!(
            cancelled.to_string(),
            "refinement round 2: the bake was cancelled"
        );
        assert!(ViewerError::from(ivg_apo::ApoError::Cancelled).is_cancelled());
        let failed = ViewerError::Round {
            round: 2,
            source: Box::new(ViewerError::NoCacheFolder),
        };
        assert!(!failed.is_cancelled());
        assert!(
            !ViewerError::ThreadDied {
                stage: "bake".into()
            }
            .is_cancelled()
        );
    }
}
