//! The CLI's error type: a message that names what is at fault, and the exit code.

use std::path::Path;

/// An error reported to the user.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    /// Bad input or a processing failure (exit 1).
    #[error("{0}")]
    Input(String),
    /// A usage error not caught by the argument parser (exit 2).
    #[error("{0}")]
    Usage(String),
}

impl CliError {
    /// Process exit code: 1 for input/processing errors, 2 for usage errors.
    pub fn exit_code(&self) -> u8 {
        match self {
            CliError::Input(_) => 1,
            CliError::Usage(_) => 2,
        }
    }
    /// An input error about `path`.
    pub fn file(path: &Path, what: impl std::fmt::Display) -> Self {
        CliError::Input(format!("{}: {what}", path.display()))
    }
    /// A reader's error (it names the file itself).
    pub fn io(e: gtd_io::IoError) -> Self {
        CliError::Input(e.to_string())
    }
}

impl From<gtd_report::ReportError> for CliError {
    fn from(e: gtd_report::ReportError) -> Self {
        use gtd_report::ReportError as R;
        match e {
            R::WouldOverwriteInput { .. } | R::BadName { .. } | R::Render { .. } => {
                CliError::Usage(e.to_string())
            }
            other => CliError::Input(other.to_string()),
        }
    }
}

impl From<gtd_pipeline::PipelineError> for CliError {
    fn from(e: gtd_pipeline::PipelineError) -> Self {
        CliError::Input(e.to_string())
    }
}
