//! Map rendering: the Graspability Map and the Curvature Map of SRL-GTD as PNG images, and a
//! self-contained HTML 3-D viewer (thesis Sec. 3.2.7, docs/METHOD.md "Maps").
//!
//! The renderers take plain data — [`MapPoint`]s in the terrain frame and ranked
//! [`TargetMark`]s — so the caller decides where maps come from:
//! - [`render_top`]: orthographic top view (terrain x right, y up), each voxel a disc sized
//!   to close the surface, z-buffered so the top of a column wins, with a colour legend, a
//!   metre scale bar and numbered target markers (drawn with a built-in bitmap font).
//! - [`render_oblique`]: the same from azimuth 30°, elevation 35°, depth-ordered and
//!   Lambert-shaded from the height field so relief reads.
//! - [`encode_png`]: 8-bit RGB PNG bytes of an [`Image`].
//! - [`viewer_html`]: one HTML file with inline JavaScript and inline base64 data (no network,
//!   no libraries): WebGL points in one draw call with a canvas-2D fallback, rotate / pan /
//!   zoom, colour by graspability, height or curvature, a graspability threshold slider and
//!   the ranked target list.
//!
//! Colours (docs/METHOD.md "Maps"): graspability in discrete classes from red (not graspable) through
//! orange and yellow to dark green (fully graspable), ground white
//! ([`GRASPABILITY_CLASSES`], [`graspability_colour`]); curvature map: surface grey, convex
//! peaks blue, combined points dark green ([`CURVATURE_COLOURS`]).
//!
//! ```rust
//! use gtd_render::{encode_png, render_top, MapKind, MapPoint, DEFAULT_LONG_SIDE_PX};
//! use glam::DVec3;
//! let points = [MapPoint {
//!     terrain: DVec3::new(0.0, 0.0, 0.0),
//!     graspability: 0.9,
//!     ground: false,
//!     curvature_class: 0,
//! }];
//! let image = render_top(&points, 0.01, &[], MapKind::Graspability, DEFAULT_LONG_SIDE_PX)?;
//! let png = encode_png(&image)?;
//! assert_eq!(&png[1..4], b"PNG");
//! # Ok::<(), gtd_render::RenderError>(())
//! ```

mod colour;
mod font;
mod map;
mod raster;
mod viewer;

use glam::DVec3;

pub use colour::{
    curvature_colour, graspability_class, graspability_colour, LegendClass, CLASS_EPSILON,
    CURVATURE_COLOURS, CURVATURE_LABELS, GRASPABILITY_CLASSES, GROUND_COLOUR,
};
pub use map::{
    render_oblique, render_top, BACKGROUND, DEFAULT_LONG_SIDE_PX, MAX_LONG_SIDE_PX,
    MIN_LONG_SIDE_PX, OBLIQUE_AZIMUTH_DEG, OBLIQUE_ELEVATION_DEG,
};
pub use raster::Image;
pub use viewer::{viewer_html, viewer_html_in_frame, viewer_visible_count};

/// One evaluated voxel of a map.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MapPoint {
    /// Voxel centre in the terrain frame, metres.
    pub terrain: DVec3,
    /// Penalised graspability G_P in [0, 1].
    pub graspability: f32,
    /// Below the zero-plane threshold: drawn white in the graspability map.
    pub ground: bool,
    /// Curvature map class: 0 other surface, 1 convex peak, 2 combined criterion.
    pub curvature_class: u8,
}

/// The viewer shows the same per-voxel data as the images.
pub type ViewerPoint = MapPoint;

/// A detected target to mark on a map.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TargetMark {
    /// Rank, 1 = best; drawn as the marker's label.
    pub rank: usize,
    /// Target position in the terrain frame, metres.
    pub terrain: DVec3,
    /// Score shown in the viewer's target list (e.g. the best voxel's G_P).
    pub score: f64,
    /// Approach direction of the grasp pose (terrain frame, unit, out of the surface), drawn as
    /// an arrow pointing down along it onto the target; `None`: no arrow (method `thesis`).
    pub approach: Option<DVec3>,
}

/// The input frame of a map, for listing targets in it: `p_input = rotation · p_terrain + origin`
/// (the terrain frame's axes as the rotation's columns, its origin in the input frame).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InputFrame {
    /// Terrain → input rotation.
    pub rotation: glam::DMat3,
    /// Origin of the terrain frame in the input frame \[m\].
    pub origin: DVec3,
}

/// Which map to draw.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum MapKind {
    /// Graspability Map: colour by G_P class, ground white.
    #[default]
    Graspability,
    /// Curvature Map: surface grey, convex peaks blue, combined points dark green.
    Curvature,
}

/// Errors of the renderers; each message names the argument at fault.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// The voxel size is not a positive finite number.
    #[error("voxel_size must be positive and finite, got {0}")]
    InvalidVoxelSize(f64),
    /// The requested image size is outside the supported range.
    #[error("long_side_px must be in {min}..={max}, got {long_side_px}")]
    InvalidImageSize {
        /// The requested long side.
        long_side_px: u32,
        /// Smallest accepted value.
        min: u32,
        /// Largest accepted value.
        max: u32,
    },
    /// A coordinate or score is NaN or infinite.
    #[error("{} must be finite", indexed_field(.field, .index))]
    NonFinite {
        /// The field, e.g. `points[].terrain`.
        field: &'static str,
        /// Index into the slice.
        index: usize,
    },
    /// `Image::rgb` does not hold `width · height · 3` bytes.
    #[error("image.rgb has {actual} bytes, expected width·height·3 = {expected}")]
    ImageBufferSize {
        /// `width · height · 3`.
        expected: usize,
        /// `rgb.len()`.
        actual: usize,
    },
    /// The PNG encoder failed.
    #[error("PNG encoding failed: {0}")]
    Png(#[from] png::EncodingError),
}

impl PartialEq for RenderError {
    fn eq(&self, other: &Self) -> bool {
        // Compare by message: the PNG error is not comparable itself, and the messages carry
        // every field.
        self.to_string() == other.to_string()
    }
}

/// `points[].terrain` with index 4 → `points[4].terrain`.
fn indexed_field(field: &str, index: &usize) -> String {
    field.replacen("[]", &format!("[{index}]"), 1)
}

/// Encodes an [`Image`] as an 8-bit RGB PNG.
///
/// # Errors
/// [`RenderError::ImageBufferSize`] if `rgb` does not match the dimensions (also for a zero
/// dimension), [`RenderError::Png`] if the encoder fails.
///
/// ```rust
/// use gtd_render::{encode_png, Image};
/// let png = encode_png(&Image { width: 2, height: 1, rgb: vec![255, 0, 0, 0, 0, 255] })?;
/// assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
/// # Ok::<(), gtd_render::RenderError>(())
/// ```
pub fn encode_png(image: &Image) -> Result<Vec<u8>, RenderError> {
    let expected = (image.width as usize)
        .checked_mul(image.height as usize)
        .and_then(|n| n.checked_mul(3))
        .unwrap_or(usize::MAX);
    if expected != image.rgb.len() || expected == 0 {
        return Err(RenderError::ImageBufferSize {
            expected,
            actual: image.rgb.len(),
        });
    }
    let mut bytes = Vec::new();
    {
        let mut encoder = png::Encoder::new(&mut bytes, image.width, image.height);
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
        let mut writer = encoder.write_header()?;
        writer.write_image_data(&image.rgb)?;
        writer.finish()?;
    }
    Ok(bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn png_round_trip() {
        let points: Vec<MapPoint> = (0..50)
            .map(|i| MapPoint {
                terrain: DVec3::new(f64::from(i) * 0.01, 0.0, 0.0),
                graspability: i as f32 / 50.0,
                ground: false,
                curvature_class: 0,
            })
            .collect();
        let image = render_top(&points, 0.01, &[], MapKind::Graspability, 500).unwrap();
        let png_bytes = encode_png(&image).unwrap();
        let decoder = png::Decoder::new(std::io::Cursor::new(&png_bytes));
        let mut reader = decoder.read_info().unwrap();
        let mut buf = vec![0; reader.output_buffer_size().unwrap()];
        let info = reader.next_frame(&mut buf).unwrap();
        assert_eq!((info.width, info.height), (image.width, image.height));
        assert_eq!(info.color_type, png::ColorType::Rgb);
        assert_eq!(&buf[..info.buffer_size()], &image.rgb[..]);
    }

    #[test]
    fn png_rejects_inconsistent_buffer() {
        let err = encode_png(&Image {
            width: 2,
            height: 2,
            rgb: vec![0; 5],
        })
        .unwrap_err();
        assert!(err.to_string().contains("image.rgb"));
        assert!(encode_png(&Image {
            width: 0,
            height: 0,
            rgb: vec![]
        })
        .is_err());
    }

    #[test]
    fn non_finite_message_names_the_index() {
        let e = RenderError::NonFinite {
            field: "points[].terrain",
            index: 4,
        };
        assert!(e.to_string().contains("points[4].terrain"), "{e}");
    }
}
