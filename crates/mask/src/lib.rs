//! Gripper mask (SRL-GTD stage 6) — crate docs to be completed by the mask implementation.
mod grid;
pub use grid::GripperMask;

/// Errors of mask construction; each names the parameter or field at fault.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum MaskError {
    /// The cell arrays do not describe a valid mask.
    #[error("invalid mask shape: {0}")]
    Shape(String),
}
