//! The one error type of the IO and validation boundary.
//!
//! Kernels (geometry, traversal, sampling, marching) never fail; everything that reads files,
//! checks user input or writes output returns [`Error`]. Every variant names the file or input
//! it is about, so a message alone tells the user what to fix.

use std::path::Path;

/// Result alias for the fallible edges of the library.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// What went wrong, and with which file or input.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The operating system refused a read or write.
    #[error("{path}: {source}")]
    Io {
        /// File the operation was about.
        path: String,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// The file is not a well-formed file of its format (truncated, bad magic, bad syntax).
    #[error("{path}: malformed file: {detail}")]
    Parse {
        /// File being read.
        path: String,
        /// What is malformed.
        detail: String,
    },
    /// The file parsed, but the mesh it holds is not usable (NaN coordinate, index out of range,
    /// no triangles).
    #[error("{path}: invalid mesh: {detail}")]
    InvalidMesh {
        /// File (or `<memory>`) the mesh came from.
        path: String,
        /// What is wrong, naming the vertex or triangle.
        detail: String,
    },
    /// The file uses a feature sdfbake does not implement (Draco, meshopt, unknown version).
    #[error("{path}: not supported: {detail}")]
    Unsupported {
        /// File being read.
        path: String,
        /// The unsupported feature.
        detail: String,
    },
    /// A resource the file refers to is missing (external `.bin` buffer).
    #[error("{path}: missing resource: {detail}")]
    MissingResource {
        /// File that refers to the resource.
        path: String,
        /// The missing resource and where it was looked for.
        detail: String,
    },
    /// A parameter is out of its valid range (resolution, band, camera, format name).
    #[error("invalid argument: {0}")]
    InvalidArgument(String),
    /// The requested work would exceed a resource limit (memory for a grid, image size).
    #[error("too large: {0}")]
    TooLarge(String),
}

impl Error {
    /// Wraps an IO error with the path it concerns.
    pub fn io(path: impl AsRef<Path>, source: std::io::Error) -> Self {
        Error::Io {
            path: path.as_ref().display().to_string(),
            source,
        }
    }

    /// A malformed-file error for `path`.
    pub fn parse(path: impl AsRef<Path>, detail: impl Into<String>) -> Self {
        Error::Parse {
            path: path.as_ref().display().to_string(),
            detail: detail.into(),
        }
    }

    /// An unusable-mesh error for `path`.
    pub fn invalid_mesh(path: impl AsRef<Path>, detail: impl Into<String>) -> Self {
        Error::InvalidMesh {
            path: path.as_ref().display().to_string(),
            detail: detail.into(),
        }
    }

    /// An unsupported-feature error for `path`.
    pub fn unsupported(path: impl AsRef<Path>, detail: impl Into<String>) -> Self {
        Error::Unsupported {
            path: path.as_ref().display().to_string(),
            detail: detail.into(),
        }
    }

    /// A missing-resource error for `path`.
    pub fn missing(path: impl AsRef<Path>, detail: impl Into<String>) -> Self {
        Error::MissingResource {
            path: path.as_ref().display().to_string(),
            detail: detail.into(),
        }
    }

    /// Replaces the path of a path-carrying error (used when a kernel-level check such as
    /// [`crate::mesh::TriMesh::new`] runs before the caller knows the file name).
    #[must_use]
    pub fn with_path(self, new_path: impl AsRef<Path>) -> Self {
        let p = new_path.as_ref().display().to_string();
        match self {
            Error::Io { source, .. } => Error::Io { path: p, source },
            Error::Parse { detail, .. } => Error::Parse { path: p, detail },
            Error::InvalidMesh { detail, .. } => Error::InvalidMesh { path: p, detail },
            Error::Unsupported { detail, .. } => Error::Unsupported { path: p, detail },
            Error::MissingResource { detail, .. } => Error::MissingResource { path: p, detail },
            other => other,
        }
    }
}
