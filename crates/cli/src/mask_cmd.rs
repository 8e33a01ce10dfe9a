//! `gtd mask`: the gripper mask for a gripper and voxel size, as text, JSON or CSV.

use clap::{Args, ValueEnum};
use gtd_mask::{GripperMask, GripperParams};
use serde_json::json;

use crate::CliError;
use gtd_pipeline::MaskModel;

/// Output format of `gtd mask`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum MaskFormat {
    /// Parameters in voxels and an ASCII slice per layer.
    Text,
    /// One JSON object: side, height, h_add, solid, layers, …
    Json,
    /// The solid voxels as `x,y,d` lines.
    Csv,
}

/// Arguments of `gtd mask`.
#[derive(Debug, Args)]
pub struct MaskArgs {
    /// Gripper preset: scar-e, hubrobo or limbero.
    #[arg(long, default_value = "scar-e")]
    pub gripper: String,
    /// Voxel size in metres.
    #[arg(
        long,
        value_name = "M",
        default_value_t = 0.01,
        allow_negative_numbers = true
    )]
    pub voxel_size: f64,
    /// Mask model.
    #[arg(long, value_enum, default_value = "thesis")]
    pub model: MaskModel,
    /// Cylindrical model: leave cells outside R_u,o out of SSV and GSV (Sec. 5.1.2).
    #[arg(long)]
    pub exclude_outside: bool,
    /// Void layers above the pivot (H_add).
    #[arg(long, value_name = "N", default_value_t = 0)]
    pub h_add: usize,
    /// Output format.
    #[arg(long, value_enum, default_value = "text")]
    pub format: MaskFormat,
}

/// Runs `gtd mask`.
pub fn run(a: &MaskArgs) -> Result<(), CliError> {
    if !(a.voxel_size.is_finite() && a.voxel_size > 0.0) {
        return Err(CliError::Usage(format!(
            "--voxel-size must be a positive length in metres, got {}",
            a.voxel_size
        )));
    }
    let params = GripperParams::preset(&a.gripper)
        .map_err(|e| CliError::Usage(format!("--gripper: {e}")))?;
    let gripper = gtd_mask::preset_name(&a.gripper).unwrap_or(&a.gripper);
    let model = a.model.with_exclude_outside(a.exclude_outside);
    let mask = GripperMask::generate(&params, a.voxel_size, model, a.h_add)
        .map_err(|e| CliError::Input(format!("mask: {e}")))?;
    let dims = gtd_mask::dimensions(&params, a.voxel_size)
        .map_err(|e| CliError::Input(format!("mask: {e}")))?;
    let model_name = model.family();
    match a.format {
        MaskFormat::Json => {
            let v = json!({
                "gripper": gripper,
                "voxel_size": a.voxel_size,
                "model": model_name,
                "side": mask.side(),
                "half": mask.half(),
                "height": mask.height(),
                "h_add": mask.h_add(),
                "h_cl": dims.h_cl,
                "r_t": dims.r_t,
                "r_b": dims.r_b,
                "solid": mask.solid_count(),
                "layers": mask.layer_solid_counts(),
            });
            println!("{}", serde_json::to_string_pretty(&v).unwrap_or_default());
        }
        MaskFormat::Csv => print!("{}", mask.to_voxel_csv()),
        MaskFormat::Text => {
            println!(
                "gripper {} at {} m, model {model_name}: side {} (half {}), height {}, H_add {}, H_cl {}, R_T {}, R_B {} voxels; {} solid",
                gripper,
                a.voxel_size,
                mask.side(),
                mask.half(),
                mask.height(),
                mask.h_add(),
                dims.h_cl,
                dims.r_t,
                dims.r_b,
                mask.solid_count()
            );
            print!("{}", mask.ascii_slices());
        }
    }
    Ok(())
}
