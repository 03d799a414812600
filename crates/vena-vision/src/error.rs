//! What can go wrong reading an image or a model, or finding a site.

/// An error of vena-vision.
#[derive(Debug, thiserror::Error)]
pub enum VisionError {
    /// The bytes are not a PNG image (or a damaged one).
    #[error("not a PNG image: {0}")]
    NotPng(String),
    /// The image is smaller or larger than allowed (checked from the header, before decoding).
    #[error("the image is {width} x {height} px: it must be {min} to {max} px on each side")]
    Size {
        /// Width in the header, in px.
        width: u64,
        /// Height in the header, in px.
        height: u64,
        /// Smallest side allowed, in px.
        min: usize,
        /// Largest side allowed, in px.
        max: usize,
    },
    /// The file is larger than any image of the allowed size can be.
    #[error("the file is larger than {max_mb} MB")]
    FileTooLarge {
        /// Limit, in MB.
        max_mb: u64,
    },
    /// A mask and its image differ in size, or a folder is not of the dataset's layout.
    #[error("{0}")]
    Layout(String),
    /// The image could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// Why.
        source: std::io::Error,
    },
    /// The path is missing, or is not a regular file (a folder, a FIFO, a device): bad input.
    #[error("{what}")]
    NotAFile {
        /// The path given (the caller names it in its message, as for the other errors).
        path: String,
        /// What it is instead.
        what: &'static str,
    },
    /// The model file is not valid.
    #[error("model: {0}")]
    Model(String),
    /// A parameter is out of its range.
    #[error("{0}")]
    Invalid(String),
}

impl VisionError {
    /// Whether the error is the input's fault (a bad file or value) rather than the system's.
    pub fn is_bad_input(&self) -> bool {
        !matches!(self, Self::Io { .. })
    }
}
