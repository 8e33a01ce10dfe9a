//! Pictures of a run drawn from the in-memory maps: the PNG views and the HTML viewer. Nothing
//! is read back from files; `gtd render` / `gtd view` on a map folder load it into the same
//! [`MapData`] first ([`crate::load_map_dir`]).

use gtd_render::{MapKind, MapPoint, TargetMark};

use crate::maps::MapData;
use crate::output::OutputSet;
use crate::ReportError;

/// The PNG file names, in the order rendered.
pub const PNG_NAMES: [&str; 3] = [
    "graspability_top.png",
    "graspability_oblique.png",
    "curvature_top.png",
];

/// The viewer's file name in a map folder.
pub const VIEWER_NAME: &str = "view.html";

/// Graspability-map voxels as render points (terrain frame).
pub fn voxel_points(data: &MapData) -> Vec<MapPoint> {
    data.voxels
        .iter()
        .map(|r| MapPoint {
            terrain: r.terrain,
            graspability: r.graspability as f32,
            ground: r.ground,
            curvature_class: r.kind.code(),
        })
        .collect()
}

/// Curvature-map surface points as render points (the voxels when there is no surface).
pub fn surface_points(data: &MapData) -> Vec<MapPoint> {
    if data.surface.is_empty() {
        return voxel_points(data);
    }
    data.surface
        .iter()
        .map(|r| MapPoint {
            terrain: r.terrain,
            graspability: 0.0,
            ground: false,
            curvature_class: r.kind.code(),
        })
        .collect()
}

/// Target markers at the best voxel, terrain frame.
pub fn target_marks(data: &MapData) -> Vec<TargetMark> {
    data.targets
        .iter()
        .map(|t| TargetMark {
            rank: t.rank,
            terrain: t.terrain.best.into(),
            score: t.score,
            approach: t.pose.as_ref().map(|p| p.terrain.approach.into()),
        })
        .collect()
}

/// Checks a PNG size before anything runs (the renderer's own range).
///
/// # Errors
/// [`ReportError::Render`] naming `png_size`.
pub fn check_png_size(size: u32) -> Result<(), ReportError> {
    if (gtd_render::MIN_LONG_SIDE_PX..=gtd_render::MAX_LONG_SIDE_PX).contains(&size) {
        Ok(())
    } else {
        Err(ReportError::Render {
            parameter: "png_size".into(),
            source: gtd_render::RenderError::InvalidImageSize {
                long_side_px: size,
                min: gtd_render::MIN_LONG_SIDE_PX,
                max: gtd_render::MAX_LONG_SIDE_PX,
            },
        })
    }
}

/// The three PNG views of `data` with a long side of `size` pixels.
///
/// # Errors
/// [`ReportError::Render`] for an invalid size or non-finite data, [`ReportError::Encode`].
pub fn render_pngs(data: &MapData, size: u32) -> Result<OutputSet, ReportError> {
    let render_err = |source| ReportError::Render {
        parameter: "png_size".into(),
        source,
    };
    let encode = |name: &str, image: &gtd_render::Image| {
        gtd_render::encode_png(image).map_err(|e| ReportError::Render {
            parameter: name.to_string(),
            source: e,
        })
    };
    let voxels = voxel_points(data);
    let marks = target_marks(data);
    let cs = data.report.grid.voxel_size;
    let mut out = OutputSet::default();
    let top = gtd_render::render_top(&voxels, cs, &marks, MapKind::Graspability, size)
        .map_err(render_err)?;
    out.add(PNG_NAMES[0], encode(PNG_NAMES[0], &top)?);
    let oblique = gtd_render::render_oblique(&voxels, cs, &marks, MapKind::Graspability, size)
        .map_err(render_err)?;
    out.add(PNG_NAMES[1], encode(PNG_NAMES[1], &oblique)?);
    let curv = gtd_render::render_top(&surface_points(data), cs, &marks, MapKind::Curvature, size)
        .map_err(render_err)?;
    out.add(PNG_NAMES[2], encode(PNG_NAMES[2], &curv)?);
    Ok(out)
}

/// The self-contained HTML viewer of `data`.
pub fn viewer_html(data: &MapData) -> String {
    let title = if data.report.input.is_empty() {
        "gtd graspability map".to_string()
    } else {
        format!("gtd — {}", data.report.input)
    };
    let frame = &data.report.terrain_frame;
    let input = gtd_render::InputFrame {
        rotation: frame.rotation(),
        origin: glam::DVec3::from_array(frame.origin),
    };
    gtd_render::viewer_html_in_frame(
        &voxel_points(data),
        &target_marks(data),
        &title,
        Some(&input),
    )
}

/// The pictures a run asked for: the PNGs when `png_size` is given, the viewer when `html`.
///
/// # Errors
/// As [`render_pngs`].
pub fn pictures(
    data: &MapData,
    png_size: Option<u32>,
    html: bool,
) -> Result<OutputSet, ReportError> {
    let mut out = match png_size {
        Some(size) => render_pngs(data, size)?,
        None => OutputSet::default(),
    };
    if html {
        out.add(VIEWER_NAME, viewer_html(data).into_bytes());
    }
    Ok(out)
}
