//! The depth-image input of `gtd detect --rig … --depth …`: a rig TOML and a 16-bit depth PNG.
//!
//! Input layout: `<rig TOML> 0x00 <PNG bytes>` (split at the first 0 byte; without one the
//! whole input is the rig and the PNG is empty). Rig text is parsed with
//! `gtd_io::rig_file::parse_rig` (non-UTF-8 is decoded lossily), the PNG with
//! `gtd_io::read_depth_png`; when both parse, the image is wrapped in a
//! `gtd_camera::DepthImage` and back-projected with every camera of the rig whose size matches
//! (then moved to the robot frame with the camera's pose, and merged when all cameras match).
//! Errors are fine, a panic is a bug.
#![no_main]

use gtd_camera::DepthImage;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let (rig_bytes, png_bytes) = match data.iter().position(|&b| b == 0) {
        Some(i) => (&data[..i], &data[i + 1..]),
        None => (data, &data[data.len()..]),
    };
    let rig_text = String::from_utf8_lossy(rig_bytes);
    let rig = gtd_io::rig_file::parse_rig(&rig_text);
    let png = gtd_io::read_depth_png(png_bytes);
    if let Ok((w, h, raw)) = &png {
        assert_eq!(
            raw.len() as u64,
            u64::from(*w) * u64::from(*h),
            "PNG sample count"
        );
    }
    let (Ok(rig), Ok((width, height, raw))) = (rig, png) else {
        return;
    };
    assert_eq!(rig.images.len(), rig.rig.cameras.len());
    let Ok(image) = DepthImage::new(width, height, raw) else {
        return;
    };
    let mut all_match = true;
    for mounted in &rig.rig.cameras {
        let k = &mounted.camera.intrinsics;
        if (k.width, k.height) != (width, height) {
            all_match = false;
            // A size mismatch must be an error, never a panic.
            assert!(mounted.camera.back_project(&image).is_err());
            continue;
        }
        if let Ok(points) = mounted.camera.back_project(&image) {
            for p in points {
                let _ = mounted.pose.transform_point(p);
            }
        }
    }
    if all_match && rig.rig.cameras.len() <= 4 {
        let images = vec![image; rig.rig.cameras.len()];
        let _ = gtd_merge::merge(&rig.rig, &images);
    }
});
