use std::path::PathBuf;
use thiserror::Error;

#[derive(Debug, Error)]
pub enum Error {
    /// The io error is in the message and deliberately not a `source`, so that `{:#}` does not
    /// print it twice.
    #[error("{path}: cannot read: {cause}")]
    Read { path: PathBuf, cause: std::io::Error },
    /// A problem in a scene file, with the line where it is and what to do.
    #[error("{path}{}: {message}", line.map(|l| format!(":{l}")).unwrap_or_default())]
    Scene { path: PathBuf, line: Option<usize>, message: String },
    #[error("{path}{}: {message}", line.map(|l| format!(":{l}")).unwrap_or_default())]
    Mesh { path: PathBuf, line: Option<usize>, message: String },
    /// A photometric file that cannot be used; the message names the file and line.
    #[error("{0}")]
    Profile(String),
    #[error("{path}: {message}")]
    Image { path: PathBuf, message: String },
    /// An output that may not be written, or could not be.
    #[error("{path}: {message}")]
    Output { path: PathBuf, message: String },
    /// Pixels whose shader ran out of loop iterations (lavapipe's budget) or whose cell walk
    /// reached its cap: no image was made.
    #[error(
        "{pixels} pixel(s) could not be finished: their shader ran out of loop iterations (lavapipe ends every loop of an \
         invocation after 65535 iterations in all, LP_MAX_TGSI_LOOP_ITERATIONS) or a cell walk reached its cap; no image was \
         made rather than a wrong one. Use --method table (the default) for profile lights, a coarser profile web, fewer \
         lights, or a GPU"
    )]
    Unfinished { pixels: usize },
    #[error(
        "{pixels} pixel(s) could not be finished: the frame asked for {asked} cell walks, more than its walk list's {room}, \
         so those pixels walked their remaining profile lights whole and ran out of lavapipe's loop iterations (65535 per \
         invocation); no image was made rather than a wrong one. The list has grown: submit the frame again (Renderer::render \
         does), or start with a larger RendererOptions::walk_items"
    )]
    WalkListFull { pixels: usize, asked: u64, room: u64 },
    #[error(transparent)]
    Vulkan(#[from] brume_vk::Error),
    #[error("{0}")]
    Other(String),
}

impl From<ash::vk::Result> for Error {
    fn from(e: ash::vk::Result) -> Self {
        Error::Vulkan(e.into())
    }
}

pub type Result<T> = std::result::Result<T, Error>;
