//! The self-contained HTML 3-D viewer.

use serde_json::json;

use crate::colour::{CURVATURE_COLOURS, CURVATURE_LABELS, GRASPABILITY_CLASSES, GROUND_COLOUR};
use crate::{InputFrame, TargetMark, ViewerPoint};

const TEMPLATE: &str = include_str!("viewer.html");
const SCRIPT: &str = include_str!("viewer.js");

/// Quantisation steps of positions (per axis, over the bounding box) and graspability:
/// 16 bits keep a 3 m map at 0.05 mm and G_P at 1.5e-5 while halving the inline data.
const STEPS: f64 = 65535.0;

/// Points the viewer embeds: those with finite coordinates and graspability.
fn embeddable(points: &[ViewerPoint]) -> impl Iterator<Item = &ViewerPoint> {
    points
        .iter()
        .filter(|p| p.terrain.is_finite() && p.graspability.is_finite())
}

fn quantise_gp(gp: f32) -> u16 {
    (f64::from(gp).clamp(0.0, 1.0) * STEPS).round() as u16
}

/// The number of points the viewer shows (its `data-visible-points`) at graspability
/// `threshold` with ground shown: ground points always, others when their 16-bit quantised
/// G_P reaches the threshold within half a quantisation step (so 0.8 passes 0.8). Points
/// with non-finite data are not embedded and not counted.
///
/// ```rust
/// use gtd_render::{viewer_visible_count, MapPoint};
/// use glam::DVec3;
/// let p = |gp: f32, ground| MapPoint { terrain: DVec3::ZERO, graspability: gp, ground, curvature_class: 0 };
/// let points = [p(0.8, false), p(0.79, false), p(0.1, true)];
/// assert_eq!(viewer_visible_count(&points, 0.8), 2);
/// assert_eq!(viewer_visible_count(&points, 0.0), 3);
/// ```
#[must_use]
pub fn viewer_visible_count(points: &[ViewerPoint], threshold: f64) -> usize {
    embeddable(points)
        .filter(|p| p.ground || f64::from(quantise_gp(p.graspability)) >= threshold * STEPS - 0.5)
        .count()
}

/// Standard base64 (RFC 4648, with padding).
fn base64(bytes: &[u8]) -> String {
    const ALPHABET: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let symbol = |index: u32| char::from(ALPHABET[(index & 63) as usize]);
    let mut out = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for chunk in bytes.chunks(3) {
        let b =
            [chunk.first(), chunk.get(1), chunk.get(2)].map(|b| u32::from(b.copied().unwrap_or(0)));
        let n = (b[0] << 16) | (b[1] << 8) | b[2];
        out.push(symbol(n >> 18));
        out.push(symbol(n >> 12));
        out.push(if chunk.len() > 1 { symbol(n >> 6) } else { '=' });
        out.push(if chunk.len() > 2 { symbol(n) } else { '=' });
    }
    out
}

fn escape_html(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            _ => out.push(c),
        }
    }
    out
}

/// Replaces each `{{NAME}}` of the template in one pass, so substituted text is never
/// re-scanned for placeholders.
fn fill(template: &str, value: impl Fn(&str) -> Option<String>) -> String {
    let mut out = String::with_capacity(template.len());
    let mut rest = template;
    while let Some(start) = rest.find("{{") {
        let Some(len) = rest.get(start + 2..).and_then(|tail| tail.find("}}")) else {
            break;
        };
        let name = rest.get(start + 2..start + 2 + len).unwrap_or_default();
        match value(name) {
            Some(v) => {
                out.push_str(rest.get(..start).unwrap_or_default());
                out.push_str(&v);
            }
            None => out.push_str(rest.get(..start + 4 + len).unwrap_or_default()),
        }
        rest = rest.get(start + 4 + len..).unwrap_or_default();
    }
    out.push_str(rest);
    out
}

/// One self-contained HTML file showing the map in 3-D: inline JavaScript, the points inline
/// as base64 16-bit typed arrays (positions quantised over the bounding box, G_P, a flag
/// byte), no network access and no external library.
///
/// The page draws all points with WebGL in a single `drawArrays` call, filtering by the
/// graspability threshold on the GPU through a uniform; without WebGL (or with
/// `?renderer=2d`) it falls back to a z-buffered canvas-2D renderer. Controls: drag to rotate,
/// shift- or right-drag to pan, wheel to zoom, double-click to reset; colour by graspability,
/// height or curvature (`#colour-mode`); threshold slider `#threshold` (ground points stay
/// visible unless "show ground" is cleared); the ranked target list, where clicking a target
/// centres the view on it. Test hooks: canvas `#view`, `#visible-count` and
/// `document.body.dataset.visiblePoints` (equal to [`viewer_visible_count`]), `dataset.renderer`
/// (`webgl` or `canvas2d`), `dataset.errors` (uncaught errors), `dataset.consoleErrors` (calls of `console.error`), `dataset.drawnPixels` with
/// `?probe`; `?threshold=0.8` and `?mode=height` set the initial controls.
///
/// Points with non-finite data are skipped.
///
/// ```rust
/// use gtd_render::{viewer_html, MapPoint, TargetMark};
/// use glam::DVec3;
/// let points: Vec<MapPoint> = (0..10)
///     .map(|i| MapPoint {
///         terrain: DVec3::new(f64::from(i) * 0.01, 0.0, 0.0),
///         graspability: i as f32 / 10.0,
///         ground: false,
///         curvature_class: 0,
///     })
///     .collect();
/// let target = TargetMark {
///     rank: 1,
///     terrain: DVec3::new(0.09, 0.0, 0.0),
///     score: 0.9,
///     approach: Some(DVec3::Z),
/// };
/// let html = viewer_html(&points, &[target], "demo <map>");
/// assert!(html.contains("demo &lt;map&gt;"));
/// assert!(html.contains("\"count\":10"));
/// assert!(!html.contains("https://"));
/// ```
#[must_use]
pub fn viewer_html(points: &[ViewerPoint], targets: &[TargetMark], title: &str) -> String {
    viewer_html_in_frame(points, targets, title, None)
}

/// [`viewer_html`] whose target list gives each target in the input frame too: `input` maps
/// terrain-frame positions to it. The list shows input-frame coordinates by default (as
/// `gtd detect` prints them and `targets.csv` holds them), terrain-frame ones when chosen
/// (`#target-frame`, `?frame=terrain`); the view is drawn in the terrain frame either way.
/// Without `input` the list is in the terrain frame, and says so.
///
/// ```rust
/// use gtd_render::{viewer_html_in_frame, InputFrame, MapPoint, TargetMark};
/// use glam::{DMat3, DVec3};
/// let points = [MapPoint { terrain: DVec3::ZERO, graspability: 1.0, ground: false, curvature_class: 0 }];
/// let target = TargetMark { rank: 1, terrain: DVec3::ZERO, score: 1.0, approach: None };
/// let frame = InputFrame { rotation: DMat3::IDENTITY, origin: DVec3::new(10.0, 0.0, 0.0) };
/// let html = viewer_html_in_frame(&points, &[target], "map", Some(&frame));
/// assert!(html.contains("\"input\":[10.0,0.0,0.0]"));
/// ```
#[must_use]
pub fn viewer_html_in_frame(
    points: &[ViewerPoint],
    targets: &[TargetMark],
    title: &str,
    input: Option<&InputFrame>,
) -> String {
    let kept: Vec<&ViewerPoint> = embeddable(points).collect();
    let mut min = [f64::INFINITY; 3];
    let mut max = [f64::NEG_INFINITY; 3];
    for p in &kept {
        for (k, c) in p.terrain.to_array().into_iter().enumerate() {
            min[k] = min[k].min(c);
            max[k] = max[k].max(c);
        }
    }
    if kept.is_empty() {
        (min, max) = ([0.0; 3], [0.0; 3]);
    }
    let extent = [0, 1, 2].map(|k| (max[k] - min[k]).max(1e-9));

    let mut pos = Vec::with_capacity(kept.len() * 6);
    let mut gp = Vec::with_capacity(kept.len() * 2);
    let mut flags = Vec::with_capacity(kept.len());
    for p in &kept {
        for (k, c) in p.terrain.to_array().into_iter().enumerate() {
            let q = ((c - min[k]) / extent[k] * STEPS).round().clamp(0.0, STEPS) as u16;
            pos.extend_from_slice(&q.to_le_bytes());
        }
        gp.extend_from_slice(&quantise_gp(p.graspability).to_le_bytes());
        let class = if p.curvature_class <= 2 {
            p.curvature_class
        } else {
            0
        };
        flags.push(u8::from(p.ground) | (class << 1));
    }

    // Point spacing for the on-screen point size: the side of the x-y area per point, which
    // is the voxel size for a single-layer surface map.
    let area = extent[0] * extent[1];
    let spacing = if kept.is_empty() {
        0.01
    } else {
        (area / kept.len() as f64)
            .sqrt()
            .max(extent[0].max(extent[1]) / 4000.0)
    };

    let meta = json!({
        "count": kept.len(),
        "min": min,
        "extent": extent,
        "spacing": spacing,
        "targets": targets
            .iter()
            .filter(|t| t.terrain.is_finite())
            .map(|t| json!({
                "rank": t.rank,
                "x": t.terrain.x,
                "y": t.terrain.y,
                "z": t.terrain.z,
                "input": input
                    .map(|f| f.rotation * t.terrain + f.origin)
                    .filter(|p| p.is_finite())
                    .map(|p| [p.x, p.y, p.z]),
                "score": if t.score.is_finite() { t.score } else { 0.0 },
                "approach": t.approach.filter(|a| a.is_finite()).map(|a| [a.x, a.y, a.z]),
            }))
            .collect::<Vec<_>>(),
        "classes": GRASPABILITY_CLASSES
            .iter()
            .map(|c| json!({ "lower": c.lower, "colour": c.colour, "label": c.label }))
            .collect::<Vec<_>>(),
        "inputFrame": input.is_some(),
        "groundColour": GROUND_COLOUR,
        "curvatureColours": CURVATURE_COLOURS,
        "curvatureLabels": CURVATURE_LABELS.map(str::to_lowercase),
    });
    // `<` only occurs inside JSON strings; escaping it keeps `</script>` out of the page.
    let meta = meta.to_string().replace('<', "\\u003c");
    let title = escape_html(title);
    let count = kept.len().to_string();

    fill(TEMPLATE, |name| {
        Some(match name {
            "TITLE" => title.clone(),
            "COUNT" => count.clone(),
            "META" => meta.clone(),
            "POS" => base64(&pos),
            "GP" => base64(&gp),
            "FLAGS" => base64(&flags),
            "SCRIPT" => SCRIPT.to_string(),
            _ => return None,
        })
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::MapPoint;
    use glam::DVec3;
    use proptest::prelude::*;

    fn grid(n: usize) -> Vec<MapPoint> {
        (0..n)
            .map(|i| MapPoint {
                terrain: DVec3::new(
                    (i % 100) as f64 * 0.01,
                    (i / 100) as f64 * 0.01,
                    ((i % 7) as f64) * 0.003,
                ),
                graspability: (i % 11) as f32 / 10.0,
                ground: i % 13 == 0,
                curvature_class: (i % 3) as u8,
            })
            .collect()
    }

    fn script_content<'a>(html: &'a str, id: &str) -> &'a str {
        let open = format!("id=\"{id}\">");
        let start = html.find(&open).unwrap() + open.len();
        let len = html[start..].find("</script>").unwrap();
        &html[start..start + len]
    }

    #[test]
    fn base64_matches_rfc_4648_vectors() {
        for (input, expected) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foobar", "Zm9vYmFy"),
        ] {
            assert_eq!(base64(input.as_bytes()), expected);
        }
        assert_eq!(base64(&[0xff, 0xfe, 0x00]), "//4A");
    }

    #[test]
    fn embeds_every_point_and_no_network_reference() {
        let points = grid(1234);
        let html = viewer_html(&points, &[], "t");
        assert!(!html.contains("http://") && !html.contains("https://"));
        assert!(!html.contains("{{"), "unfilled placeholder");
        let meta: serde_json::Value =
            serde_json::from_str(script_content(&html, "gtd-meta")).unwrap();
        assert_eq!(meta["count"], 1234);
        // Base64 sizes: 6 bytes of position, 2 of G_P, 1 flag byte per point.
        assert_eq!(
            script_content(&html, "gtd-pos").len(),
            (1234 * 6usize).div_ceil(3) * 4
        );
        assert_eq!(
            script_content(&html, "gtd-gp").len(),
            (1234 * 2usize).div_ceil(3) * 4
        );
        assert_eq!(
            script_content(&html, "gtd-flags").len(),
            1234usize.div_ceil(3) * 4
        );
        for id in [
            "id=\"view\"",
            "id=\"threshold\"",
            "id=\"visible-count\"",
            "id=\"colour-mode\"",
        ] {
            assert!(html.contains(id), "{id}");
        }
    }

    #[test]
    fn skips_non_finite_points() {
        let mut points = grid(10);
        points[2].terrain.x = f64::NAN;
        points[5].graspability = f32::INFINITY;
        let html = viewer_html(&points, &[], "t");
        assert!(html.contains("\"count\":8"));
        assert_eq!(viewer_visible_count(&points, 0.0), 8);
    }

    #[test]
    fn title_and_targets_cannot_break_out_of_the_page() {
        let target = TargetMark {
            rank: 1,
            terrain: DVec3::ZERO,
            score: 0.5,
            approach: None,
        };
        let html = viewer_html(
            &grid(3),
            &[target],
            "</script><script>alert(1)</script>{{SCRIPT}}",
        );
        assert_eq!(
            html.matches("<script").count(),
            5,
            "only the page's own script tags"
        );
        assert!(html.contains("&lt;/script&gt;"));
        assert!(
            html.contains("{{SCRIPT}}"),
            "title is not re-scanned for placeholders"
        );
    }

    #[test]
    fn empty_map_is_a_valid_page() {
        let html = viewer_html(&[], &[], "empty");
        assert!(html.contains("\"count\":0"));
        assert_eq!(viewer_visible_count(&[], 0.5), 0);
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        #[test]
        fn visible_count_falls_with_threshold(a in 0.0f64..1.0, b in 0.0f64..1.0) {
            let points = grid(300);
            let (lo, hi) = if a <= b { (a, b) } else { (b, a) };
            prop_assert!(viewer_visible_count(&points, hi) <= viewer_visible_count(&points, lo));
            let ground = points.iter().filter(|p| p.ground).count();
            prop_assert!(viewer_visible_count(&points, 1.0) >= ground);
        }
    }
}
