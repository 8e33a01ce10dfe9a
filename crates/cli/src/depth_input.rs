//! Depth-image input: a rig file plus one 16-bit PNG per camera.

use std::path::{Path, PathBuf};

use gtd_camera::DepthImage;
use gtd_merge::Rig;

use crate::CliError;

/// Reads the rig file and every camera's depth PNG from `depth_dir`.
/// Returns the rig, the images in rig order and the image paths.
///
/// The rig's total pixel count (each pixel may become a point) is checked against
/// `limits.max_points` from the rig file, and each image's size against its camera from the PNG
/// header, before any pixel is decoded; FIFOs and devices are refused before opening.
pub fn load(
    rig_path: &Path,
    depth_dir: &Path,
    limits: &gtd_io::ReadLimits,
) -> Result<(Rig, Vec<DepthImage>, Vec<PathBuf>), CliError> {
    let text = gtd_io::read_regular_text(rig_path).map_err(CliError::io)?;
    let rig_file = gtd_io::rig_file::parse_rig(&text).map_err(|e| CliError::file(rig_path, e))?;
    let pixels: u64 = rig_file
        .rig
        .cameras
        .iter()
        .map(|c| u64::from(c.camera.intrinsics.width) * u64::from(c.camera.intrinsics.height))
        .sum();
    limits
        .check_points("depth pixels of the rig", pixels)
        .map_err(|e| CliError::file(rig_path, e))?;
    let mut images = Vec::with_capacity(rig_file.images.len());
    let mut paths = Vec::with_capacity(rig_file.images.len());
    for (cam, name) in rig_file.rig.cameras.iter().zip(&rig_file.images) {
        let path = depth_dir.join(name);
        let bytes = gtd_io::read_regular_file(&path).map_err(CliError::io)?;
        let intr = &cam.camera.intrinsics;
        // The header's size is checked before decoding (bounded allocation), the decoded one after.
        let check_size = |w: u32, h: u32| {
            if (w, h) == (intr.width, intr.height) {
                Ok(())
            } else {
                Err(CliError::file(
                    &path,
                    format!(
                        "image is {w}x{h} but camera `{}` in {} is {}x{}",
                        cam.name,
                        rig_path.display(),
                        intr.width,
                        intr.height
                    ),
                ))
            }
        };
        let (w, h) = gtd_io::read_png_dimensions(&bytes).map_err(|e| CliError::file(&path, e))?;
        check_size(w, h)?;
        let (w, h, data) = gtd_io::read_depth_png(&bytes).map_err(|e| CliError::file(&path, e))?;
        check_size(w, h)?;
        images.push(DepthImage::new(w, h, data).map_err(|e| CliError::file(&path, e))?);
        paths.push(path);
    }
    Ok((rig_file.rig, images, paths))
}
