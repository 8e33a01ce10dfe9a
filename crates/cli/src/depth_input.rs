//! Depth-image input: a rig file plus one 16-bit PNG per camera.

use std::path::{Path, PathBuf};

use gtd_camera::DepthImage;
use gtd_merge::Rig;

use crate::CliError;

/// Reads the rig file and every camera's depth PNG from `depth_dir`.
/// Returns the rig, the images in rig order and the image paths.
pub fn load(
    rig_path: &Path,
    depth_dir: &Path,
) -> Result<(Rig, Vec<DepthImage>, Vec<PathBuf>), CliError> {
    let text = std::fs::read_to_string(rig_path).map_err(|e| CliError::file(rig_path, e))?;
    let rig_file = crate::rig_file::parse_rig(&text).map_err(|e| CliError::file(rig_path, e))?;
    let mut images = Vec::with_capacity(rig_file.images.len());
    let mut paths = Vec::with_capacity(rig_file.images.len());
    for (cam, name) in rig_file.rig.cameras.iter().zip(&rig_file.images) {
        let path = depth_dir.join(name);
        let bytes = std::fs::read(&path).map_err(|e| CliError::file(&path, e))?;
        let (w, h, data) = gtd_io::read_depth_png(&bytes).map_err(|e| CliError::file(&path, e))?;
        let intr = &cam.camera.intrinsics;
        if (w, h) != (intr.width, intr.height) {
            return Err(CliError::file(
                &path,
                format!(
                    "image is {w}x{h} but camera `{}` in {} is {}x{}",
                    cam.name,
                    rig_path.display(),
                    intr.width,
                    intr.height
                ),
            ));
        }
        images.push(DepthImage::new(w, h, data).map_err(|e| CliError::file(&path, e))?);
        paths.push(path);
    }
    Ok((rig_file.rig, images, paths))
}
