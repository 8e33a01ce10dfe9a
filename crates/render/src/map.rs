//! Orthographic map images: top view and oblique view with legend, scale bar and ranked
//! target markers.

use std::collections::HashMap;

use glam::DVec3;

use crate::colour::{
    curvature_colour, graspability_colour, CURVATURE_COLOURS, CURVATURE_LABELS,
    GRASPABILITY_CLASSES, GROUND_COLOUR,
};
use crate::font;
use crate::raster::{DepthCanvas, Image};
use crate::{MapKind, MapPoint, RenderError, TargetMark};

/// Default long side of a rendered map, in pixels.
pub const DEFAULT_LONG_SIDE_PX: u32 = 1600;
/// Smallest accepted long side (the legend must fit).
pub const MIN_LONG_SIDE_PX: u32 = 256;
/// Largest accepted long side: bounds the allocation to 8192² pixels (plus a depth buffer).
pub const MAX_LONG_SIDE_PX: u32 = 8192;
/// Azimuth of the oblique view: the camera is turned this far about the terrain z axis.
pub const OBLIQUE_AZIMUTH_DEG: f64 = 30.0;
/// Elevation of the oblique view above the terrain plane (90° would be the top view).
pub const OBLIQUE_ELEVATION_DEG: f64 = 35.0;

/// Image background (light blue-grey, so white ground stays visible).
pub const BACKGROUND: [u8; 3] = [222, 226, 232];
const BLACK: [u8; 3] = [0, 0, 0];
const WHITE: [u8; 3] = [255, 255, 255];

/// An orthographic view: world → (u right, v up, depth towards the viewer), all in metres.
#[derive(Debug, Clone, Copy)]
struct View {
    cos_az: f64,
    sin_az: f64,
    cos_el: f64,
    sin_el: f64,
}

impl View {
    fn new(azimuth_deg: f64, elevation_deg: f64) -> Self {
        let (sin_az, cos_az) = azimuth_deg.to_radians().sin_cos();
        let (sin_el, cos_el) = elevation_deg.to_radians().sin_cos();
        Self {
            cos_az,
            sin_az,
            cos_el,
            sin_el,
        }
    }

    fn top() -> Self {
        Self {
            cos_az: 1.0,
            sin_az: 0.0,
            cos_el: 0.0,
            sin_el: 1.0,
        }
    }

    fn project(&self, p: DVec3) -> (f64, f64, f64) {
        // Turn the terrain by −azimuth, then tilt: y1 points away from the viewer.
        let x1 = self.cos_az * p.x + self.sin_az * p.y;
        let y1 = -self.sin_az * p.x + self.cos_az * p.y;
        let v = y1 * self.sin_el + p.z * self.cos_el;
        let depth = -y1 * self.cos_el + p.z * self.sin_el;
        (x1, v, depth)
    }

    /// A view-frame direction (x1 right, y1 away, z up) expressed in the terrain frame.
    fn direction_to_terrain(&self, d: DVec3) -> DVec3 {
        DVec3::new(
            self.cos_az * d.x - self.sin_az * d.y,
            self.sin_az * d.x + self.cos_az * d.y,
            d.z,
        )
    }
}

/// Checks the common arguments of the renderers.
fn validate(
    points: &[MapPoint],
    voxel_size: f64,
    targets: &[TargetMark],
    long_side_px: u32,
) -> Result<(), RenderError> {
    if !(voxel_size.is_finite() && voxel_size > 0.0) {
        return Err(RenderError::InvalidVoxelSize(voxel_size));
    }
    if !(MIN_LONG_SIDE_PX..=MAX_LONG_SIDE_PX).contains(&long_side_px) {
        return Err(RenderError::InvalidImageSize {
            long_side_px,
            min: MIN_LONG_SIDE_PX,
            max: MAX_LONG_SIDE_PX,
        });
    }
    if let Some(index) = points.iter().position(|p| !p.terrain.is_finite()) {
        return Err(RenderError::NonFinite {
            field: "points[].terrain",
            index,
        });
    }
    if let Some(index) = points.iter().position(|p| !p.graspability.is_finite()) {
        return Err(RenderError::NonFinite {
            field: "points[].graspability",
            index,
        });
    }
    if let Some(index) = targets.iter().position(|t| !t.terrain.is_finite()) {
        return Err(RenderError::NonFinite {
            field: "targets[].terrain",
            index,
        });
    }
    Ok(())
}

/// Legend rows: colour and label, top to bottom.
fn legend_rows(kind: MapKind) -> (&'static str, Vec<([u8; 3], &'static str)>) {
    match kind {
        MapKind::Graspability => {
            let mut rows: Vec<_> = GRASPABILITY_CLASSES
                .iter()
                .rev()
                .map(|c| (c.colour, c.label))
                .collect();
            rows.push((GROUND_COLOUR, "GROUND"));
            ("GRASPABILITY", rows)
        }
        MapKind::Curvature => (
            "CURVATURE",
            CURVATURE_COLOURS
                .iter()
                .copied()
                .zip(CURVATURE_LABELS)
                .collect(),
        ),
    }
}

/// Legend label of the target marker.
const TARGET_LABEL: &str = "TARGET RANK";
/// Legend label of the approach arrow (method `gtd`'s grasp pose: the gripper comes in along it).
const ARROW_LABEL: &str = "APPROACH";

/// Which target symbols an image shows, so the legend explains each one drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
struct Marks {
    /// Ranked target rings.
    targets: bool,
    /// Approach arrows.
    arrows: bool,
}

/// Pixel geometry of a map image.
struct Layout {
    /// Font scale (image pixels per font pixel).
    font_scale: u32,
    margin: i64,
    /// Pixels per metre.
    scale: f64,
    u_min: f64,
    v_max: f64,
    map_width: i64,
    map_height: i64,
    panel_width: i64,
    width: u32,
    height: u32,
}

impl Layout {
    fn to_pixel(&self, u: f64, v: f64) -> (f64, f64) {
        (
            self.margin as f64 + (u - self.u_min) * self.scale,
            self.margin as f64 + (self.v_max - v) * self.scale,
        )
    }
}

/// Lays out map area (extent `[u_min, u_max] × [v_min, v_max]` metres), legend panel on the
/// right and scale bar below, so that the image's long side is `long_side_px`.
fn layout(
    u_range: (f64, f64),
    v_range: (f64, f64),
    kind: MapKind,
    marks: Marks,
    long_side_px: u32,
) -> Layout {
    let long = i64::from(long_side_px);
    let font_scale = ((f64::from(long_side_px) / 550.0).round() as u32).max(1);
    let fs = i64::from(font_scale);
    let margin = (long / 50).max(8);
    let glyph_h = i64::from(font::HEIGHT) * fs;
    let (title, rows) = legend_rows(kind);
    let mut labels: Vec<&str> = rows.iter().map(|r| r.1).collect();
    if marks.targets {
        labels.push(TARGET_LABEL);
    }
    if marks.arrows {
        labels.push(ARROW_LABEL);
    }
    let label_w = labels
        .iter()
        .map(|l| i64::from(font::text_width(l)) * fs)
        .max()
        .unwrap_or(0);
    let swatch = 2 * glyph_h;
    let pad = glyph_h;
    let panel_width =
        (pad + swatch + pad + label_w + pad).max(pad * 2 + i64::from(font::text_width(title)) * fs);
    let legend_height = pad + glyph_h * 2 + (labels.len() as i64) * glyph_h * 2 + pad;
    let footer = glyph_h * 4;

    let map_u = (u_range.1 - u_range.0).max(1e-6);
    let map_v = (v_range.1 - v_range.0).max(1e-6);
    let avail_w = (long - 3 * margin - panel_width).max(16) as f64;
    let avail_h = (long - 2 * margin - footer).max(16) as f64;
    let scale = (avail_w / map_u).min(avail_h / map_v);
    let map_width = ((map_u * scale).ceil() as i64).clamp(1, avail_w as i64);
    let map_height = ((map_v * scale).ceil() as i64).clamp(1, avail_h as i64);
    let width = (map_width + 3 * margin + panel_width).clamp(1, long);
    let height = (map_height + 2 * margin + footer)
        .max(legend_height + 2 * margin)
        .clamp(1, long);
    Layout {
        font_scale,
        margin,
        scale,
        u_min: u_range.0,
        v_max: v_range.1,
        map_width,
        map_height,
        panel_width,
        width: u32::try_from(width).unwrap_or(long_side_px),
        height: u32::try_from(height).unwrap_or(long_side_px),
    }
}

/// Colour of a point in a map of `kind` (unshaded).
fn point_colour(point: &MapPoint, kind: MapKind) -> [u8; 3] {
    match kind {
        MapKind::Graspability => graspability_colour(f64::from(point.graspability), point.ground),
        MapKind::Curvature => curvature_colour(point.curvature_class),
    }
}

fn shade(colour: [u8; 3], factor: f64) -> [u8; 3] {
    colour.map(|c| (f64::from(c) * factor).round().clamp(0.0, 255.0) as u8)
}

/// Lambert shading factors of the points for the oblique view, from the height field of the
/// top-most point per voxel column (so heights read as relief).
fn shading(points: &[MapPoint], voxel_size: f64, view: &View) -> Vec<f64> {
    let column = |p: DVec3| {
        (
            (p.x / voxel_size).floor() as i64,
            (p.y / voxel_size).floor() as i64,
        )
    };
    // Lookup only; iteration order never reaches the output.
    let mut top: HashMap<(i64, i64), f64> = HashMap::new();
    for p in points {
        let entry = top.entry(column(p.terrain)).or_insert(f64::NEG_INFINITY);
        *entry = entry.max(p.terrain.z);
    }
    // Light from the viewer's upper left.
    let light = view
        .direction_to_terrain(DVec3::new(-0.5, -0.6, 0.9))
        .normalize();
    // Central differences over ±2 columns smooth the voxel staircase; ±1 and one-sided
    // differences where neighbours are missing.
    let slope = |(i, j): (i64, i64), (di, dj): (i64, i64), h: f64| {
        let at = |k: i64| top.get(&(i + k * di, j + k * dj)).copied();
        match (at(2), at(-2), at(1), at(-1)) {
            (Some(a), Some(b), _, _) => (a - b) / (4.0 * voxel_size),
            (_, _, Some(a), Some(b)) => (a - b) / (2.0 * voxel_size),
            (_, _, Some(a), None) => (a - h) / voxel_size,
            (_, _, None, Some(b)) => (h - b) / voxel_size,
            _ => 0.0,
        }
    };
    points
        .iter()
        .map(|p| {
            let cell = column(p.terrain);
            let h = top.get(&cell).copied().unwrap_or(p.terrain.z);
            if p.terrain.z < h - 0.5 * voxel_size {
                return 0.6; // a wall voxel below the column top: seen from the side
            }
            let normal =
                DVec3::new(-slope(cell, (1, 0), h), -slope(cell, (0, 1), h), 1.0).normalize();
            0.45 + 0.55 * normal.dot(light).max(0.0)
        })
        .collect()
}

/// A round number (1, 2 or 5 × 10^k metres) of about a quarter of `extent`, and its label.
fn scale_bar_length(extent: f64) -> (f64, String) {
    let target = (extent / 4.0).max(1e-6);
    let exponent = target.log10().floor() as i32;
    let (mut mantissa, mut exp) = (1u32, exponent);
    for m in [1u32, 2, 5, 10] {
        if f64::from(m) * 10f64.powi(exponent) <= target {
            (mantissa, exp) = if m == 10 {
                (1, exponent + 1)
            } else {
                (m, exponent)
            };
        }
    }
    let length = f64::from(mantissa) * 10f64.powi(exp);
    let label = if exp >= 0 {
        format!("{mantissa}{} m", "0".repeat(exp.unsigned_abs() as usize))
    } else {
        format!(
            "0.{}{mantissa} m",
            "0".repeat(exp.unsigned_abs() as usize - 1)
        )
    };
    (length, label)
}

fn draw_legend(image: &mut Image, layout: &Layout, kind: MapKind, marks: Marks) {
    let fs = i64::from(layout.font_scale);
    let glyph_h = i64::from(font::HEIGHT) * fs;
    let x0 = layout.margin * 2 + layout.map_width;
    let y0 = layout.margin;
    let (title, rows) = legend_rows(kind);
    let n_rows = rows.len() as i64 + i64::from(marks.targets) + i64::from(marks.arrows);
    let height = glyph_h + glyph_h * 2 + n_rows * glyph_h * 2 + glyph_h;
    image.fill_rect(x0, y0, x0 + layout.panel_width, y0 + height, WHITE);
    image.stroke_rect(
        x0,
        y0,
        x0 + layout.panel_width,
        y0 + height,
        fs.max(1),
        BLACK,
    );
    image.text(x0 + glyph_h, y0 + glyph_h, title, layout.font_scale, BLACK);
    let swatch = 2 * glyph_h;
    let mut y = y0 + glyph_h * 3;
    for (colour, label) in rows {
        let sx = x0 + glyph_h;
        image.fill_rect(sx, y, sx + swatch, y + glyph_h * 3 / 2, BLACK);
        image.fill_rect(
            sx + fs,
            y + fs,
            sx + swatch - fs,
            y + glyph_h * 3 / 2 - fs,
            colour,
        );
        image.text(
            sx + swatch + glyph_h,
            y + glyph_h / 4,
            label,
            layout.font_scale,
            BLACK,
        );
        y += glyph_h * 2;
    }
    if marks.targets {
        let (cx, cy) = (
            (x0 + glyph_h + swatch / 2) as f64,
            (y + glyph_h * 3 / 4) as f64,
        );
        // The ring alone: the rank box would overlap the row above.
        let fs = f64::from(layout.font_scale);
        image.ring(cx, cy, 3.0 * fs, 6.0 * fs, WHITE);
        image.ring(cx, cy, 4.0 * fs, 5.0 * fs, BLACK);
        image.text(
            x0 + glyph_h + swatch + glyph_h,
            y + glyph_h / 4,
            TARGET_LABEL,
            layout.font_scale,
            BLACK,
        );
        y += glyph_h * 2;
    }
    if marks.arrows {
        // The arrow as drawn on the map: across the swatch, head on the right.
        let mid = (y + glyph_h * 3 / 4) as f64;
        let sx = (x0 + glyph_h) as f64;
        let tip = sx + swatch as f64 + 5.0 * f64::from(layout.font_scale);
        draw_arrow(image, layout, (sx, mid), (tip, mid));
        image.text(
            x0 + glyph_h + swatch + glyph_h,
            y + glyph_h / 4,
            ARROW_LABEL,
            layout.font_scale,
            BLACK,
        );
    }
}

fn draw_scale_bar(image: &mut Image, layout: &Layout) {
    let fs = i64::from(layout.font_scale);
    let glyph_h = i64::from(font::HEIGHT) * fs;
    let (length, label) = scale_bar_length(layout.map_width as f64 / layout.scale);
    let px = (length * layout.scale).round() as i64;
    let x0 = layout.margin;
    let y = layout.margin + layout.map_height + glyph_h * 2;
    let thickness = fs.max(1) * 2;
    image.fill_rect(x0, y, x0 + px, y + thickness, BLACK);
    image.fill_rect(x0, y - glyph_h / 2, x0 + thickness, y + thickness, BLACK);
    image.fill_rect(
        x0 + px - thickness,
        y - glyph_h / 2,
        x0 + px,
        y + thickness,
        BLACK,
    );
    image.text(
        x0 + px + glyph_h,
        y - glyph_h / 2,
        &label,
        layout.font_scale,
        BLACK,
    );
}

/// Longest approach arrow in the terrain (SCAR-E's reach).
const APPROACH_ARROW_M: f64 = 0.12;
/// An approach arrow is at most this share of the map's larger extent, so that on a small
/// gripper's map (HubRobo's holds, 0.4 m across) it stays at the features' scale (a few
/// centimetres) and inside the picture.
const APPROACH_ARROW_SHARE: f64 = 0.08;

/// The approach arrow: from `tail` (above the surface) to the target at `tip`, black on a white
/// outline, with a head at the tip; nothing when it projects to under two pixels (seen from
/// straight above, an approach along +z is a point and the ring marks it).
fn draw_arrow(image: &mut Image, layout: &Layout, tail: (f64, f64), tip: (f64, f64)) {
    let fs = f64::from(layout.font_scale);
    let (dx, dy) = (tip.0 - tail.0, tip.1 - tail.1);
    let length = (dx * dx + dy * dy).sqrt();
    if !(length >= 2.0 && length.is_finite()) {
        return;
    }
    let (ux, uy) = (dx / length, dy / length);
    // Stop at the marker's ring so the rank stays readable.
    let end = (tip.0 - ux * 5.0 * fs, tip.1 - uy * 5.0 * fs);
    let head = 4.0 * fs;
    let wings = [(-uy, ux), (uy, -ux)].map(|(nx, ny)| {
        (
            end.0 - ux * head * 1.5 + nx * head,
            end.1 - uy * head * 1.5 + ny * head,
        )
    });
    for (width, colour) in [(3.0 * fs, WHITE), (fs, BLACK)] {
        image.line(tail, end, width, colour);
        for w in wings {
            image.line(w, end, width, colour);
        }
    }
}

/// A target marker's ring, black on white.
fn draw_ring(image: &mut Image, layout: &Layout, cx: f64, cy: f64) {
    let fs = f64::from(layout.font_scale);
    let outer = 5.0 * fs;
    image.ring(cx, cy, outer - 2.0 * fs, outer + fs, WHITE);
    image.ring(cx, cy, outer - fs, outer, BLACK);
}

/// A rank label's box in pixels: `[x0, y0, x1, y1)`, its border included.
type LabelBox = [i64; 4];

fn boxes_overlap(a: &LabelBox, b: &LabelBox) -> bool {
    a[0] < b[2] && b[0] < a[2] && a[1] < b[3] && b[1] < a[3]
}

/// Places each rank label (`sizes`: text width and height in pixels) next to its ring at
/// `anchors`, in the order given (best rank first, so it keeps the nearest place): the first
/// of the eight places around the ring, then the same ever farther out, whose box meets no
/// box placed before it and that lies inside `area` (the image left of the legend); after
/// `MAX_RINGS` rounds the nearest place. `outer` is the ring's outer radius, `pad` the box's
/// border.
fn place_labels(
    anchors: &[(f64, f64)],
    sizes: &[(i64, i64)],
    outer: f64,
    pad: i64,
    area: &LabelBox,
) -> Vec<LabelBox> {
    const MAX_RINGS: i64 = 12;
    let mut placed: Vec<LabelBox> = Vec::with_capacity(anchors.len());
    for (&(cx, cy), &(tw, th)) in anchors.iter().zip(sizes) {
        let (w, h) = (tw + 2 * pad, th + 2 * pad);
        let gap = outer.ceil() as i64 + pad;
        let (cx, cy) = (cx.round() as i64, cy.round() as i64);
        // Upper right first (where the label always was), then around the ring.
        let at = |step: i64, place: usize| -> LabelBox {
            let d = gap + step * (h + pad);
            let (x0, y0) = match place {
                0 => (cx + d, cy - d - h),
                1 => (cx - d - w, cy - d - h),
                2 => (cx + d, cy + d),
                3 => (cx - d - w, cy + d),
                4 => (cx + d, cy - h / 2),
                5 => (cx - d - w, cy - h / 2),
                6 => (cx - w / 2, cy - d - h),
                _ => (cx - w / 2, cy + d),
            };
            [x0, y0, x0 + w, y0 + h]
        };
        let free = (0..MAX_RINGS)
            .flat_map(|step| (0..8).map(move |place| (step, place)))
            .map(|(step, place)| at(step, place))
            .find(|b| {
                b[0] >= area[0]
                    && b[1] >= area[1]
                    && b[2] <= area[2]
                    && b[3] <= area[3]
                    && placed.iter().all(|p| !boxes_overlap(b, p))
            });
        placed.push(free.unwrap_or_else(|| at(0, 0)));
    }
    placed
}

/// A rank label: the text in a white box with a black border at `b`, and a thin leader line
/// from the ring when the box had to move away from it.
fn draw_label(image: &mut Image, layout: &Layout, ring: (f64, f64), b: &LabelBox, text: &str) {
    let fs = f64::from(layout.font_scale);
    let pad = i64::from(layout.font_scale) * 2;
    let near = |lo: i64, hi: i64, c: f64| c.clamp(lo as f64, hi as f64);
    let (nx, ny) = (near(b[0], b[2], ring.0), near(b[1], b[3], ring.1));
    let (dx, dy) = (nx - ring.0, ny - ring.1);
    let distance = (dx * dx + dy * dy).sqrt();
    if distance > 12.0 * fs {
        let start = (
            ring.0 + dx / distance * 6.0 * fs,
            ring.1 + dy / distance * 6.0 * fs,
        );
        image.line(start, (nx, ny), 2.0 * fs, WHITE);
        image.line(start, (nx, ny), fs, BLACK);
    }
    image.fill_rect(b[0], b[1], b[2], b[3], BLACK);
    image.fill_rect(
        b[0] + pad / 2,
        b[1] + pad / 2,
        b[2] - pad / 2,
        b[3] - pad / 2,
        WHITE,
    );
    image.text(b[0] + pad, b[1] + pad, text, layout.font_scale, BLACK);
}

fn render(
    points: &[MapPoint],
    voxel_size: f64,
    targets: &[TargetMark],
    kind: MapKind,
    long_side_px: u32,
    view: &View,
    oblique: bool,
) -> Result<Image, RenderError> {
    validate(points, voxel_size, targets, long_side_px)?;
    let projected: Vec<(f64, f64, f64)> = points.iter().map(|p| view.project(p.terrain)).collect();
    // Disc radius covering a voxel: half its face diagonal from above, half its space
    // diagonal from an oblique angle — so neighbouring voxels close the surface.
    let radius_m = voxel_size * if oblique { 3f64.sqrt() } else { 2f64.sqrt() } / 2.0;
    let mut u_range = (f64::INFINITY, f64::NEG_INFINITY);
    let mut v_range = (f64::INFINITY, f64::NEG_INFINITY);
    let target_uv = targets.iter().map(|t| view.project(t.terrain));
    for (u, v, _) in projected.iter().copied().chain(target_uv) {
        u_range = (u_range.0.min(u), u_range.1.max(u));
        v_range = (v_range.0.min(v), v_range.1.max(v));
    }
    if !u_range.0.is_finite() {
        (u_range, v_range) = ((-0.5, 0.5), (-0.5, 0.5));
    }
    let pad = radius_m;
    let u_range = (u_range.0 - pad, u_range.1 + pad);
    let v_range = (v_range.0 - pad, v_range.1 + pad);
    let arrow_m = APPROACH_ARROW_M
        .min(APPROACH_ARROW_SHARE * (u_range.1 - u_range.0).max(v_range.1 - v_range.0));
    // The legend explains the arrow only when one shows (2 px or more; the scale does not
    // depend on the legend's rows).
    let scale = layout(u_range, v_range, kind, Marks::default(), long_side_px).scale;
    let marks = Marks {
        targets: !targets.is_empty(),
        arrows: targets.iter().any(|t| {
            t.approach.filter(|a| a.is_finite()).is_some_and(|a| {
                let (u0, v0, _) = view.project(t.terrain);
                let (u1, v1, _) = view.project(t.terrain + a * arrow_m);
                (u1 - u0).hypot(v1 - v0) * scale >= 2.0
            })
        }),
    };
    let layout = layout(u_range, v_range, kind, marks, long_side_px);

    let mut canvas = DepthCanvas::new(layout.width, layout.height, BACKGROUND);
    let shades = if oblique {
        shading(points, voxel_size, view)
    } else {
        Vec::new()
    };
    let radius_px = radius_m * layout.scale;
    for (i, (point, &(u, v, depth))) in points.iter().zip(&projected).enumerate() {
        let mut colour = point_colour(point, kind);
        if let Some(&factor) = shades.get(i) {
            colour = shade(colour, factor);
        }
        let (x, y) = layout.to_pixel(u, v);
        canvas.splat(x, y, radius_px, depth as f32, colour);
    }
    let mut image = canvas.image;

    // Worst rank first so the best target's ring ends on top; then the labels, best first,
    // each where it meets no label placed before it.
    let mut order: Vec<&TargetMark> = targets.iter().collect();
    order.sort_by_key(|t| std::cmp::Reverse(t.rank));
    let mut rings = Vec::with_capacity(order.len());
    for target in &order {
        let (u, v, _) = view.project(target.terrain);
        let (x, y) = layout.to_pixel(u, v);
        if let Some(approach) = target.approach.filter(|a| a.is_finite()) {
            let (au, av, _) = view.project(target.terrain + approach * arrow_m);
            let (tx, ty) = layout.to_pixel(au, av);
            // Inside the picture: the tail is pulled back along the arrow onto the canvas.
            let (w, h) = (f64::from(layout.width - 1), f64::from(layout.height - 1));
            let mut t = 1.0f64;
            for (tail, tip, max) in [(tx, x, w), (ty, y, h)] {
                if tail < 0.0 && tip > tail {
                    t = t.min(tip / (tip - tail));
                } else if tail > max && tip < tail {
                    t = t.min((max - tip) / (tail - tip));
                }
            }
            let t = t.clamp(0.0, 1.0);
            let tail = (x + (tx - x) * t, y + (ty - y) * t);
            draw_arrow(&mut image, &layout, tail, (x, y));
        }
        draw_ring(&mut image, &layout, x, y);
        rings.push((x, y));
    }
    order.reverse();
    rings.reverse();
    let texts: Vec<String> = order.iter().map(|t| t.rank.to_string()).collect();
    let glyph_h = i64::from(font::HEIGHT * layout.font_scale);
    let sizes: Vec<(i64, i64)> = texts
        .iter()
        .map(|t| (i64::from(font::text_width(t) * layout.font_scale), glyph_h))
        .collect();
    let fs = f64::from(layout.font_scale);
    let area = [
        0,
        0,
        layout.margin * 2 + layout.map_width,
        i64::from(layout.height),
    ];
    let boxes = place_labels(
        &rings,
        &sizes,
        6.0 * fs,
        i64::from(layout.font_scale) * 2,
        &area,
    );
    for ((ring, b), text) in rings.iter().zip(&boxes).zip(&texts) {
        draw_label(&mut image, &layout, *ring, b, text);
    }
    draw_legend(&mut image, &layout, kind, marks);
    draw_scale_bar(&mut image, &layout);
    Ok(image)
}

/// Orthographic top view of a map in the terrain frame (x right, y up in the image): each
/// point a disc covering its voxel, the top-most point of a column winning (z-buffer), a
/// colour legend on the right, a metre scale bar below and the targets marked with their
/// rank. Colours are the flat legend colours ([`crate::graspability_colour`] or the curvature
/// classes). The image's long side is `long_side_px` ([`DEFAULT_LONG_SIDE_PX`] is 1600).
///
/// # Errors
/// [`RenderError::InvalidVoxelSize`], [`RenderError::InvalidImageSize`] (outside
/// [`MIN_LONG_SIDE_PX`]…[`MAX_LONG_SIDE_PX`]) and [`RenderError::NonFinite`] naming the field.
///
/// ```rust
/// use gtd_render::{render_top, MapKind, MapPoint, TargetMark};
/// use glam::DVec3;
/// let points: Vec<MapPoint> = (0..100)
///     .map(|i| MapPoint {
///         terrain: DVec3::new(f64::from(i % 10) * 0.01, f64::from(i / 10) * 0.01, 0.0),
///         graspability: i as f32 / 100.0,
///         ground: false,
///         curvature_class: 0,
///     })
///     .collect();
/// let target = TargetMark {
///     rank: 1,
///     terrain: DVec3::new(0.05, 0.05, 0.0),
///     score: 0.9,
///     approach: Some(DVec3::Z),
/// };
/// let image = render_top(&points, 0.01, &[target], MapKind::Graspability, 400)?;
/// assert_eq!(image.width.max(image.height), 400);
/// assert_eq!(image.rgb.len(), (image.width * image.height * 3) as usize);
/// # Ok::<(), gtd_render::RenderError>(())
/// ```
pub fn render_top(
    points: &[MapPoint],
    voxel_size: f64,
    targets: &[TargetMark],
    kind: MapKind,
    long_side_px: u32,
) -> Result<Image, RenderError> {
    render(
        points,
        voxel_size,
        targets,
        kind,
        long_side_px,
        &View::top(),
        false,
    )
}

/// Oblique orthographic view (azimuth [`OBLIQUE_AZIMUTH_DEG`], elevation
/// [`OBLIQUE_ELEVATION_DEG`]) with depth ordering and Lambert shading from the height field,
/// so relief reads; legend, scale bar (valid for horizontal image distances) and target
/// markers as in [`render_top`].
///
/// # Errors
/// As [`render_top`].
///
/// ```rust
/// use gtd_render::{render_oblique, MapKind, MapPoint};
/// use glam::DVec3;
/// let dome: Vec<MapPoint> = (0..400)
///     .map(|i| {
///         let (x, y) = (f64::from(i % 20) * 0.01 - 0.1, f64::from(i / 20) * 0.01 - 0.1);
///         MapPoint {
///             terrain: DVec3::new(x, y, (0.02 - x * x - y * y).max(0.0)),
///             graspability: 0.5,
///             ground: false,
///             curvature_class: 1,
///         }
///     })
///     .collect();
/// let image = render_oblique(&dome, 0.01, &[], MapKind::Curvature, 300)?;
/// assert_eq!(image.width.max(image.height), 300);
/// # Ok::<(), gtd_render::RenderError>(())
/// ```
pub fn render_oblique(
    points: &[MapPoint],
    voxel_size: f64,
    targets: &[TargetMark],
    kind: MapKind,
    long_side_px: u32,
) -> Result<Image, RenderError> {
    let view = View::new(OBLIQUE_AZIMUTH_DEG, OBLIQUE_ELEVATION_DEG);
    render(points, voxel_size, targets, kind, long_side_px, &view, true)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn count(image: &Image, colour: [u8; 3]) -> usize {
        image.rgb.chunks_exact(3).filter(|px| *px == colour).count()
    }

    /// A 1 m × 0.5 m flat patch at 1 cm whose graspability ramps with x.
    fn ramp() -> Vec<MapPoint> {
        let mut points = Vec::new();
        for j in 0..50 {
            for i in 0..100 {
                points.push(MapPoint {
                    terrain: DVec3::new(f64::from(i) * 0.01, f64::from(j) * 0.01, 0.0),
                    graspability: i as f32 / 99.0,
                    ground: j < 5,
                    curvature_class: (i % 3) as u8,
                });
            }
        }
        points
    }

    /// The layout `render_top` uses for [`ramp`].
    fn ramp_layout(kind: MapKind, has_targets: bool, long_side_px: u32) -> Layout {
        let r = 0.01 * 2f64.sqrt() / 2.0;
        layout(
            (-r, 0.99 + r),
            (-r, 0.49 + r),
            kind,
            Marks {
                targets: has_targets,
                arrows: false,
            },
            long_side_px,
        )
    }

    #[test]
    fn top_view_has_every_legend_colour_in_the_map_area() {
        let image = render_top(&ramp(), 0.01, &[], MapKind::Graspability, 800).unwrap();
        assert_eq!(image.width, 800);
        let layout = ramp_layout(MapKind::Graspability, false, 800);
        let map_right = (layout.margin + layout.map_width) as u32;
        let map_only = |colour: [u8; 3]| {
            (0..image.height)
                .flat_map(|y| (0..map_right).map(move |x| (x, y)))
                .filter(|&(x, y)| image.pixel(x, y) == Some(colour))
                .count()
        };
        for class in &GRASPABILITY_CLASSES {
            assert!(
                map_only(class.colour) > 100,
                "{} missing from map",
                class.label
            );
            assert!(
                count(&image, class.colour) > map_only(class.colour),
                "{} missing from legend",
                class.label
            );
        }
        assert!(map_only(GROUND_COLOUR) > 100);
    }

    #[test]
    fn surface_is_closed() {
        // Inside the patch no background pixel may show between the discs.
        let image = render_top(&ramp(), 0.01, &[], MapKind::Curvature, 800).unwrap();
        let layout = layout(
            (-0.00707, 0.99707),
            (-0.00707, 0.49707),
            MapKind::Curvature,
            Marks::default(),
            800,
        );
        let (x0, y0) = layout.to_pixel(0.0, 0.49);
        let (x1, y1) = layout.to_pixel(0.99, 0.0);
        for y in y0 as u32..y1 as u32 {
            for x in x0 as u32..x1 as u32 {
                assert_ne!(image.pixel(x, y), Some(BACKGROUND), "hole at ({x},{y})");
            }
        }
        for colour in CURVATURE_COLOURS {
            assert!(count(&image, colour) > 100);
        }
    }

    #[test]
    fn top_of_a_column_wins() {
        let low = MapPoint {
            terrain: DVec3::ZERO,
            graspability: 0.0,
            ground: false,
            curvature_class: 0,
        };
        let high = MapPoint {
            terrain: DVec3::new(0.0, 0.0, 0.05),
            graspability: 1.0,
            ..low
        };
        for order in [[low, high], [high, low]] {
            let image = render_top(&order, 0.01, &[], MapKind::Graspability, 256).unwrap();
            assert!(
                count(&image, GRASPABILITY_CLASSES[5].colour)
                    > count(&image, GRASPABILITY_CLASSES[0].colour)
            );
        }
    }

    #[test]
    fn portrait_maps_keep_the_long_side() {
        let tall: Vec<MapPoint> = ramp()
            .into_iter()
            .map(|p| MapPoint {
                terrain: DVec3::new(p.terrain.y, p.terrain.x, 0.0),
                ..p
            })
            .collect();
        let image = render_top(&tall, 0.01, &[], MapKind::Graspability, 600).unwrap();
        assert_eq!(image.height, 600);
        assert!(image.width < 600);
    }

    #[test]
    fn approach_arrows_are_drawn_in_the_oblique_view_only_when_they_show() {
        let mark = |approach| TargetMark {
            rank: 1,
            terrain: DVec3::new(0.5, 0.25, 0.0),
            score: 1.0,
            approach,
        };
        let render = |t: TargetMark| {
            render_oblique(&ramp(), 0.01, &[t], MapKind::Graspability, 800).unwrap()
        };
        let black = |image: &Image| {
            (0..image.height)
                .flat_map(|y| (0..image.width).map(move |x| (x, y)))
                .filter(|&(x, y)| image.pixel(x, y) == Some(BLACK))
                .count()
        };
        let without = black(&render(mark(None)));
        let tilted = black(&render(mark(Some(DVec3::new(0.6, 0.0, 0.8)))));
        assert!(tilted > without + 20, "{tilted} vs {without}");
        // Seen from straight above, an approach along +z is a point: no arrow.
        let top = |t| render_top(&ramp(), 0.01, &[t], MapKind::Graspability, 800).unwrap();
        assert_eq!(black(&top(mark(Some(DVec3::Z)))), black(&top(mark(None))));
    }

    #[test]
    fn targets_are_marked() {
        let target = TargetMark {
            rank: 7,
            terrain: DVec3::new(0.5, 0.25, 0.0),
            score: 0.95,
            approach: None,
        };
        let with = render_top(&ramp(), 0.01, &[target], MapKind::Graspability, 800).unwrap();
        let without = render_top(&ramp(), 0.01, &[], MapKind::Graspability, 800).unwrap();
        let black_near = |image: &Image, layout: &Layout| {
            let (cx, cy) = layout.to_pixel(0.5, 0.25);
            let reach = 20 * i64::from(layout.font_scale);
            let mut n = 0;
            for y in (cy as i64 - reach)..(cy as i64 + reach) {
                for x in (cx as i64 - reach)..(cx as i64 + reach) {
                    let px = u32::try_from(x)
                        .ok()
                        .zip(u32::try_from(y).ok())
                        .and_then(|(x, y)| image.pixel(x, y));
                    n += usize::from(px == Some(BLACK));
                }
            }
            n
        };
        let with_black = black_near(&with, &ramp_layout(MapKind::Graspability, true, 800));
        let without_black = black_near(&without, &ramp_layout(MapKind::Graspability, false, 800));
        assert_eq!(without_black, 0);
        assert!(with_black > 50, "{with_black}");
    }

    #[test]
    fn oblique_is_shaded_and_deterministic() {
        let dome: Vec<MapPoint> = (0..1600)
            .map(|i| {
                let (x, y) = (
                    f64::from(i % 40) * 0.01 - 0.2,
                    f64::from(i / 40) * 0.01 - 0.2,
                );
                MapPoint {
                    terrain: DVec3::new(x, y, (0.04 - x * x - y * y).max(0.0) * 2.0),
                    graspability: 1.0,
                    ground: false,
                    curvature_class: 0,
                }
            })
            .collect();
        let a = render_oblique(&dome, 0.01, &[], MapKind::Graspability, 400).unwrap();
        let b = render_oblique(&dome, 0.01, &[], MapKind::Graspability, 400).unwrap();
        assert_eq!(a, b);
        // Shading produces several tones of the single class colour.
        let green = GRASPABILITY_CLASSES[5].colour;
        let mut tones: Vec<[u8; 3]> = a
            .rgb
            .chunks_exact(3)
            .map(|p| [p[0], p[1], p[2]])
            .filter(|p| p[0] == 0 && p[2] <= green[2] && p[1] > 10 && p[1] <= green[1])
            .collect();
        tones.sort_unstable();
        tones.dedup();
        assert!(tones.len() > 5, "{} tones", tones.len());
    }

    #[test]
    fn bad_input_is_a_typed_error() {
        let p = ramp();
        assert_eq!(
            render_top(&p, 0.0, &[], MapKind::Graspability, 800),
            Err(RenderError::InvalidVoxelSize(0.0))
        );
        assert!(matches!(
            render_top(&p, 0.01, &[], MapKind::Graspability, 100_000),
            Err(RenderError::InvalidImageSize { .. })
        ));
        let mut bad = p.clone();
        bad[3].graspability = f32::NAN;
        let err = render_oblique(&bad, 0.01, &[], MapKind::Graspability, 800).unwrap_err();
        assert!(err.to_string().contains("points[3].graspability"), "{err}");
        let t = TargetMark {
            rank: 1,
            terrain: DVec3::NAN,
            score: 0.0,
            approach: None,
        };
        assert!(render_top(&p, 0.01, &[t], MapKind::Curvature, 800).is_err());
    }

    #[test]
    fn empty_map_still_renders_legend() {
        let image = render_top(&[], 0.01, &[], MapKind::Graspability, 300).unwrap();
        assert_eq!(image.width.max(image.height), 300);
        assert!(count(&image, GRASPABILITY_CLASSES[0].colour) > 0);
    }

    #[test]
    fn clustered_rank_labels_do_not_overlap() {
        // Twenty targets within a few pixels of each other, as on a cluster of holds.
        let anchors: Vec<(f64, f64)> = (0..20)
            .map(|i| {
                (
                    400.0 + f64::from(i % 5) * 3.0,
                    300.0 + f64::from(i / 5) * 2.0,
                )
            })
            .collect();
        let sizes: Vec<(i64, i64)> = (1..=20)
            .map(|rank: u32| (i64::from(font::text_width(&rank.to_string())), 7))
            .collect();
        let area = [0, 0, 1000, 1000];
        let boxes = place_labels(&anchors, &sizes, 6.0, 2, &area);
        for (i, a) in boxes.iter().enumerate() {
            for b in &boxes[i + 1..] {
                assert!(!boxes_overlap(a, b), "{a:?} overlaps {b:?}");
            }
        }
        // A lone target keeps the place above right of its ring.
        let lone = place_labels(&[(100.0, 100.0)], &[(5, 7)], 6.0, 2, &area);
        assert!(lone[0][0] > 100 && lone[0][3] < 100, "{lone:?}");
        // At the top edge it goes below rather than out of the image.
        let top = place_labels(&[(100.0, 3.0)], &[(5, 7)], 6.0, 2, &area);
        assert!(top[0][1] >= 0, "{top:?}");
        for b in &boxes {
            assert!(
                b[0] >= 0 && b[1] >= 0 && b[2] <= 1000 && b[3] <= 1000,
                "{b:?}"
            );
        }
    }

    #[test]
    fn the_legend_explains_the_approach_arrow_when_one_is_drawn() {
        let target = |approach| TargetMark {
            rank: 1,
            terrain: DVec3::new(0.5, 0.25, 0.0),
            score: 1.0,
            approach,
        };
        let legend_pixels = |approach| {
            let image = render_top(
                &ramp(),
                0.01,
                &[target(approach)],
                MapKind::Graspability,
                800,
            )
            .unwrap();
            // "APPROACH" is narrower than "TARGET RANK": the panel starts at the same column.
            let layout = ramp_layout(MapKind::Graspability, true, 800);
            let x0 = (layout.margin * 2 + layout.map_width) as u32;
            (0..image.height)
                .flat_map(|y| (x0..image.width).map(move |x| (x, y)))
                .filter(|&(x, y)| image.pixel(x, y) != Some(BACKGROUND))
                .count()
        };
        // One more legend row (swatch arrow and label) when an arrow is drawn.
        let with = legend_pixels(Some(DVec3::new(0.6, 0.0, 0.8)));
        let without = legend_pixels(None);
        assert!(
            with > without,
            "{with} <= {without}: no legend row for the arrow"
        );
    }

    #[test]
    fn scale_bar_lengths_are_round() {
        assert_eq!(scale_bar_length(1.0), (0.2, "0.2 m".to_string()));
        assert_eq!(scale_bar_length(3.0), (0.5, "0.5 m".to_string()));
        assert_eq!(scale_bar_length(4.0).1, "1 m");
        assert_eq!(scale_bar_length(0.3).1, "0.05 m");
        assert_eq!(scale_bar_length(100.0).1, "20 m");
    }
}
