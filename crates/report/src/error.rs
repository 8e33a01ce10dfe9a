//! The error type of the report library.

use std::path::PathBuf;

/// Everything that can go wrong while building, writing or reading a run's outputs. Every
/// variant names the file or parameter at fault.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ReportError {
    /// The operating system refused a file operation.
    #[error("{}: {what}: {source}", path.display())]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// What was being done.
        what: String,
        /// The OS error.
        source: std::io::Error,
    },
    /// Another process holds the output folder's lock.
    #[error("{}: another gtd run ({holder}) is writing into this folder; wait for it or choose another output folder", dir.display())]
    Locked {
        /// The folder.
        dir: PathBuf,
        /// Who holds it, as the lock file says (`pid N`).
        holder: String,
    },
    /// The output path exists and is not a folder.
    #[error("{}: the output folder is an existing file", path.display())]
    NotADirectory {
        /// The path.
        path: PathBuf,
    },
    /// An output would overwrite a file the run reads.
    #[error("output {} would overwrite the input file {}", output.display(), input.display())]
    WouldOverwriteInput {
        /// The output.
        output: PathBuf,
        /// The input it names.
        input: PathBuf,
    },
    /// An artifact name that is not a plain file name.
    #[error("output name `{name}` is not a plain file name")]
    BadName {
        /// The name.
        name: String,
    },
    /// A PLY/PNG encoder refused the data.
    #[error("encoding {what}: {source}")]
    Encode {
        /// The output being encoded.
        what: String,
        /// The encoder's error.
        source: gtd_io::IoError,
    },
    /// The renderer refused its parameters (e.g. the image size).
    #[error("{parameter}: {source}")]
    Render {
        /// The parameter (`png_size`).
        parameter: String,
        /// The renderer's error.
        source: gtd_render::RenderError,
    },
    /// A map folder file that cannot be read back.
    #[error("{}: {message}", path.display())]
    Corrupt {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// A map folder file that cannot be read at all.
    #[error("{}", read_message(path, source))]
    Read {
        /// The file.
        path: PathBuf,
        /// The reader's error.
        source: gtd_io::IoError,
    },
}

/// `path: error`, without naming the file twice when the reader's error already does.
fn read_message(path: &std::path::Path, source: &gtd_io::IoError) -> String {
    if source.path().is_some() {
        source.to_string()
    } else {
        format!("{}: {source}", path.display())
    }
}
