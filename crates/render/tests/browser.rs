//! Browser check of the HTML viewer in headless Chromium (Debian `chromium`; override the
//! binary with `CHROMIUM=/path`). Run with `crates/render/tests/browser_check.sh` or
//! `cargo test -p gtd-render --test browser -- --ignored`. Fails if Chromium is missing.
//!
//! For both renderers (WebGL via SwiftShader where available, and the forced canvas-2D
//! fallback) it checks: the page reports no uncaught error and no `console.error`; the
//! visible-point count at `?threshold=0` and `?threshold=0.8` equals
//! `viewer_visible_count` and differs between the two; a screenshot shows the map (many
//! non-background pixels in the canvas area).
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::process::Command;

use glam::DVec3;
use gtd_render::{
    viewer_html, viewer_html_in_frame, viewer_visible_count, InputFrame, MapPoint, TargetMark,
};

const WIDTH: u32 = 1000;
const HEIGHT: u32 = 700;
/// The viewer's side panel is 300 px wide; the canvas fills the rest.
const CANVAS_WIDTH: u32 = WIDTH - 300;
const PAGE_BACKGROUND: [u8; 3] = [33, 36, 41];

fn chromium() -> String {
    std::env::var("CHROMIUM").unwrap_or_else(|_| "chromium".to_string())
}

/// A 1.2 m square with a dome, 1 cm spacing, G_P rising towards the dome top, a ground rim.
fn scene() -> (Vec<MapPoint>, Vec<TargetMark>) {
    let mut points = Vec::new();
    for j in 0..120 {
        for i in 0..120 {
            let (x, y) = (f64::from(i) * 0.01 - 0.6, f64::from(j) * 0.01 - 0.6);
            let d = (x * x + y * y).sqrt() / 0.4;
            let z = if d < 1.0 {
                0.2 * (1.0 - d * d).sqrt()
            } else {
                0.0
            };
            points.push(MapPoint {
                terrain: DVec3::new(x, y, z),
                graspability: (1.0 - d).clamp(0.0, 1.0) as f32,
                ground: d >= 1.0,
                curvature_class: u8::from(d < 0.3),
            });
        }
    }
    let targets = vec![TargetMark {
        rank: 1,
        terrain: DVec3::new(0.0, 0.0, 0.2),
        score: 1.0,
        approach: Some(DVec3::new(0.6, 0.0, 0.8)),
    }];
    (points, targets)
}

struct Run {
    dom: String,
    stderr: String,
}

fn run_chromium(dir: &Path, extra: &[String], url: &str) -> Run {
    let profile = dir.join(format!("profile-{}", extra.len()));
    let output = Command::new(chromium())
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-background-networking",
            "--disable-component-update",
            "--no-first-run",
            "--enable-unsafe-swiftshader",
            "--enable-logging=stderr",
            "--v=0",
            "--virtual-time-budget=10000",
            &format!("--window-size={WIDTH},{HEIGHT}"),
            &format!("--user-data-dir={}", profile.display()),
        ])
        .args(extra)
        .arg(url)
        .output()
        .unwrap_or_else(|e| {
            panic!(
                "cannot run {} ({e}); install chromium or set CHROMIUM",
                chromium()
            )
        });
    assert!(
        output.status.success(),
        "chromium failed: {}",
        String::from_utf8_lossy(&output.stderr)
    );
    Run {
        dom: String::from_utf8_lossy(&output.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&output.stderr).into_owned(),
    }
}

/// Value of attribute `name` of the `<body>` tag in the dumped DOM.
fn body_attribute(dom: &str, name: &str) -> Option<String> {
    let start = dom.find("<body")?;
    let tag = &dom[start..start + dom[start..].find('>')?];
    let key = format!("{name}=\"");
    let value_start = tag.find(&key)? + key.len();
    Some(tag[value_start..value_start + tag[value_start..].find('"')?].to_string())
}

fn non_background_pixels(png_path: &Path) -> (usize, usize) {
    let file = std::io::BufReader::new(std::fs::File::open(png_path).unwrap());
    let mut reader = png::Decoder::new(file).read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    let channels = info.color_type.samples();
    let mut count = 0;
    let mut total = 0;
    for y in 0..info.height.min(HEIGHT) {
        for x in 0..info.width.min(CANVAS_WIDTH) {
            let offset = (y as usize * info.width as usize + x as usize) * channels;
            let px = &buf[offset..offset + 3];
            total += 1;
            let differs = px
                .iter()
                .zip(PAGE_BACKGROUND)
                .any(|(&a, b)| a.abs_diff(b) > 8);
            count += usize::from(differs);
        }
    }
    (count, total)
}

/// Loads `url` (with `&probe`) headless and checks the page finished with no uncaught error,
/// no `console.error` and a drawn map; returns the dumped DOM and the visible-point count.
fn load_page(dir: &Path, url: &str) -> (String, usize) {
    let run = run_chromium(dir, &["--dump-dom".to_string()], url);
    let attr =
        |name: &str| body_attribute(&run.dom, name).unwrap_or_else(|| panic!("no {name} in {url}"));
    assert_eq!(attr("data-ready"), "1", "{url}: page did not finish");
    assert_eq!(attr("data-errors"), "0", "{url}: uncaught errors");
    assert_eq!(
        attr("data-console-errors"),
        "0",
        "{url}: console.error calls"
    );
    assert!(!run.stderr.contains("Uncaught"), "{url}: {}", run.stderr);
    let drawn: usize = attr("data-drawn-pixels").parse().unwrap();
    assert!(drawn > 10_000, "{url}: only {drawn} pixels drawn");
    let visible = attr("data-visible-points").parse().unwrap();
    (run.dom, visible)
}

#[test]
#[ignore = "needs chromium; run by crates/render/tests/browser_check.sh"]
fn viewer_works_in_headless_chromium() {
    let dir = std::env::temp_dir().join(format!("gtd-render-browser-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (points, targets) = scene();
    let html_path: PathBuf = dir.join("viewer.html");
    std::fs::write(&html_path, viewer_html(&points, &targets, "browser check")).unwrap();
    let base = format!("file://{}", html_path.display());

    let mut renderers_seen = Vec::new();
    for renderer in ["", "&renderer=2d"] {
        let mut counts = Vec::new();
        for threshold in [0.0, 0.8] {
            let url = format!("{base}?threshold={threshold}{renderer}&probe");
            let (dom, visible) = load_page(&dir, &url);
            assert_eq!(visible, viewer_visible_count(&points, threshold), "{url}");
            assert!(
                dom.contains(&format!("id=\"visible-count\">{visible}<")),
                "{url}: #visible-count"
            );
            counts.push(visible);
            renderers_seen.push(body_attribute(&dom, "data-renderer").unwrap_or_default());
        }
        assert!(
            counts[1] < counts[0],
            "threshold does not change the visible count: {counts:?}"
        );

        let shot = dir.join(format!("shot{}.png", renderer.len()));
        run_chromium(
            &dir,
            &[format!("--screenshot={}", shot.display())],
            &format!("{base}?threshold=0{renderer}"),
        );
        let (lit, total) = non_background_pixels(&shot);
        assert!(
            lit * 20 > total,
            "{renderer}: only {lit} of {total} canvas pixels show the map"
        );
        eprintln!(
            "renderer {:?}: visible {counts:?}, {lit}/{total} canvas pixels lit",
            renderers_seen.last()
        );
    }
    assert!(renderers_seen.iter().any(|r| r == "canvas2d"));

    // The target list: input-frame coordinates by default (as stdout and targets.csv), the
    // terrain frame on request; without an input frame, the terrain frame.
    let frame = InputFrame {
        rotation: glam::DMat3::IDENTITY,
        origin: DVec3::new(10.0, 20.0, 0.0),
    };
    let framed = dir.join("framed.html");
    std::fs::write(
        &framed,
        viewer_html_in_frame(&points, &targets, "frames", Some(&frame)),
    )
    .unwrap();
    let framed = format!("file://{}", framed.display());
    for (url, frame, listed) in [
        (
            format!("{framed}?probe"),
            "input",
            "(10.000, 20.000, 0.200)",
        ),
        (
            format!("{framed}?frame=terrain&probe"),
            "terrain",
            "(0.000, 0.000, 0.200)",
        ),
        (format!("{base}?probe"), "terrain", "(0.000, 0.000, 0.200)"),
    ] {
        let (dom, _) = load_page(&dir, &url);
        assert_eq!(
            body_attribute(&dom, "data-target-frame").as_deref(),
            Some(frame),
            "{url}"
        );
        assert!(dom.contains(listed), "{url}: no target listed at {listed}");
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// The viewers `cargo xtask realdata` generated from real maps (artificial_rocks, the demo
/// scene): `GTD_VIEWER_PAGES` lists their paths. Each must load without errors, draw the map,
/// and show fewer points at threshold 0.8 than at 0.
#[test]
#[ignore = "needs chromium and GTD_VIEWER_PAGES; run by cargo xtask realdata"]
fn generated_viewer_pages_work() {
    let pages = std::env::var_os("GTD_VIEWER_PAGES")
        .expect("GTD_VIEWER_PAGES is not set: run this test through `cargo xtask realdata`");
    let dir = std::env::temp_dir().join(format!("gtd-render-pages-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let paths: Vec<PathBuf> = std::env::split_paths(&pages).collect();
    assert!(!paths.is_empty(), "GTD_VIEWER_PAGES is empty");
    for (n, page) in paths.iter().enumerate() {
        assert!(page.is_file(), "{} does not exist", page.display());
        let base = format!("file://{}", page.display());
        let mut counts = Vec::new();
        for threshold in [0.0, 0.8] {
            let url = format!("{base}?threshold={threshold}&probe");
            counts.push(load_page(&dir, &url).1);
        }
        assert!(
            counts[1] < counts[0],
            "{}: the slider does not change the visible count: {counts:?}",
            page.display()
        );
        let shot = dir.join(format!("page{n}.png"));
        run_chromium(
            &dir,
            &[format!("--screenshot={}", shot.display())],
            &format!("{base}?threshold=0"),
        );
        let (lit, total) = non_background_pixels(&shot);
        assert!(
            lit * 20 > total,
            "{}: only {lit} of {total} canvas pixels show the map",
            page.display()
        );
        eprintln!(
            "{}: visible {counts:?}, {lit}/{total} canvas pixels lit",
            page.display()
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}
