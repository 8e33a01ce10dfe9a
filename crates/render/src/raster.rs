//! RGB image, z-buffered disc splatting and the 2-D primitives of legends and markers.

use crate::font;

/// An 8-bit RGB image, rows top to bottom, `rgb.len() == width · height · 3`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Image {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Pixel data, row-major, 3 bytes per pixel.
    pub rgb: Vec<u8>,
}

impl Image {
    /// A `width × height` image filled with `colour`.
    #[must_use]
    pub fn filled(width: u32, height: u32, colour: [u8; 3]) -> Self {
        let pixels = width as usize * height as usize;
        let mut rgb = Vec::with_capacity(pixels * 3);
        for _ in 0..pixels {
            rgb.extend_from_slice(&colour);
        }
        Self { width, height, rgb }
    }

    /// Colour of pixel (`x`, `y`), `None` outside the image.
    #[must_use]
    pub fn pixel(&self, x: u32, y: u32) -> Option<[u8; 3]> {
        let offset = self.offset(i64::from(x), i64::from(y))?;
        let px = self.rgb.get(offset..offset + 3)?;
        Some([px[0], px[1], px[2]])
    }

    /// Byte offset of pixel (`x`, `y`), `None` outside the image.
    fn offset(&self, x: i64, y: i64) -> Option<usize> {
        let inside = x >= 0 && y >= 0 && x < i64::from(self.width) && y < i64::from(self.height);
        inside.then(|| (y as usize * self.width as usize + x as usize) * 3)
    }

    /// Sets pixel (`x`, `y`); pixels outside the image are ignored (clipping).
    pub fn put(&mut self, x: i64, y: i64, colour: [u8; 3]) {
        if let Some(offset) = self.offset(x, y) {
            if let Some(px) = self.rgb.get_mut(offset..offset + 3) {
                px.copy_from_slice(&colour);
            }
        }
    }

    /// Fills the rectangle `[x0, x1) × [y0, y1)` (clipped).
    pub fn fill_rect(&mut self, x0: i64, y0: i64, x1: i64, y1: i64, colour: [u8; 3]) {
        let (x0, x1) = (x0.max(0), x1.min(i64::from(self.width)));
        let (y0, y1) = (y0.max(0), y1.min(i64::from(self.height)));
        for y in y0..y1 {
            for x in x0..x1 {
                self.put(x, y, colour);
            }
        }
    }

    /// Outlines the rectangle `[x0, x1) × [y0, y1)` with a `thickness`-pixel border inside it.
    pub fn stroke_rect(
        &mut self,
        x0: i64,
        y0: i64,
        x1: i64,
        y1: i64,
        thickness: i64,
        colour: [u8; 3],
    ) {
        self.fill_rect(x0, y0, x1, y0 + thickness, colour);
        self.fill_rect(x0, y1 - thickness, x1, y1, colour);
        self.fill_rect(x0, y0, x0 + thickness, y1, colour);
        self.fill_rect(x1 - thickness, y0, x1, y1, colour);
    }

    /// Fills the disc of `radius` pixels around (`cx`, `cy`) — every pixel whose centre lies
    /// within the radius — without depth test.
    pub fn fill_disc(&mut self, cx: f64, cy: f64, radius: f64, colour: [u8; 3]) {
        for_disc_pixels(cx, cy, radius, self.width, self.height, |x, y| {
            self.put(x, y, colour)
        });
    }

    /// Draws the segment from (`x0`, `y0`) to (`x1`, `y1`) with round caps, `width` pixels wide.
    pub fn line(&mut self, from: (f64, f64), to: (f64, f64), width: f64, colour: [u8; 3]) {
        let (dx, dy) = (to.0 - from.0, to.1 - from.1);
        // One disc per half pixel of length; bounded for hostile coordinates by the clip below.
        let steps = ((dx * dx + dy * dy).sqrt() * 2.0).ceil().clamp(1.0, 1e5) as usize;
        for s in 0..=steps {
            let t = s as f64 / steps as f64;
            self.fill_disc(from.0 + t * dx, from.1 + t * dy, width / 2.0, colour);
        }
    }

    /// Draws the ring between radii `inner` and `outer` around (`cx`, `cy`).
    pub fn ring(&mut self, cx: f64, cy: f64, inner: f64, outer: f64, colour: [u8; 3]) {
        let inner_sq = inner * inner;
        for_disc_pixels(cx, cy, outer, self.width, self.height, |x, y| {
            let (dx, dy) = (x as f64 + 0.5 - cx, y as f64 + 0.5 - cy);
            if dx * dx + dy * dy >= inner_sq {
                self.put(x, y, colour);
            }
        });
    }

    /// Draws `text` with its top-left corner at (`x`, `y`), each font pixel `scale` image
    /// pixels wide.
    pub fn text(&mut self, x: i64, y: i64, text: &str, scale: u32, colour: [u8; 3]) {
        let s = i64::from(scale.max(1));
        for (i, c) in text.chars().enumerate() {
            let gx = x + i as i64 * i64::from(font::ADVANCE) * s;
            for row in 0..font::HEIGHT {
                for col in 0..font::ADVANCE - 1 {
                    if font::ink(c, col, row) {
                        let (px, py) = (gx + i64::from(col) * s, y + i64::from(row) * s);
                        self.fill_rect(px, py, px + s, py + s, colour);
                    }
                }
            }
        }
    }
}

/// Smallest disc radius in pixels: just over half a pixel diagonal (√2/2), the distance from
/// any point of a pixel to that pixel's centre.
pub const MIN_DISC_RADIUS: f64 = 0.7072;

/// Calls `visit(x, y)` for every pixel of a `width × height` image whose centre lies within
/// `radius` of (`cx`, `cy`). The radius is at least [`MIN_DISC_RADIUS`] so that a disc always
/// covers the pixel containing its centre and no point vanishes.
pub fn for_disc_pixels(
    cx: f64,
    cy: f64,
    radius: f64,
    width: u32,
    height: u32,
    mut visit: impl FnMut(i64, i64),
) {
    if !(cx.is_finite() && cy.is_finite() && radius.is_finite()) {
        return;
    }
    let radius = radius.max(MIN_DISC_RADIUS);
    let r_sq = radius * radius;
    let x0 = ((cx - radius).floor() as i64).max(0);
    let x1 = ((cx + radius).ceil() as i64).min(i64::from(width));
    let y0 = ((cy - radius).floor() as i64).max(0);
    let y1 = ((cy + radius).ceil() as i64).min(i64::from(height));
    for y in y0..y1 {
        let dy = y as f64 + 0.5 - cy;
        for x in x0..x1 {
            let dx = x as f64 + 0.5 - cx;
            if dx * dx + dy * dy <= r_sq {
                visit(x, y);
            }
        }
    }
}

/// An image with a depth buffer: splats keep the nearest (largest depth value) colour.
pub struct DepthCanvas {
    /// The colour image.
    pub image: Image,
    depth: Vec<f32>,
}

impl DepthCanvas {
    /// A canvas of `width × height` filled with `background`, depth −∞ everywhere.
    pub fn new(width: u32, height: u32, background: [u8; 3]) -> Self {
        let image = Image::filled(width, height, background);
        let depth = vec![f32::NEG_INFINITY; width as usize * height as usize];
        Self { image, depth }
    }

    /// Splats a disc at depth `depth` (larger = nearer the viewer); a pixel is overwritten
    /// only by a strictly nearer splat, so the first of equal depths wins (deterministic in
    /// input order).
    pub fn splat(&mut self, cx: f64, cy: f64, radius: f64, depth: f32, colour: [u8; 3]) {
        let (width, height) = (self.image.width, self.image.height);
        let Self { image, depth: zbuf } = self;
        for_disc_pixels(cx, cy, radius, width, height, |x, y| {
            let index = y as usize * width as usize + x as usize;
            if let Some(z) = zbuf.get_mut(index) {
                if depth > *z {
                    *z = depth;
                    image.put(x, y, colour);
                }
            }
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn count(image: &Image, colour: [u8; 3]) -> usize {
        image.rgb.chunks_exact(3).filter(|px| *px == colour).count()
    }

    #[test]
    fn disc_area_and_symmetry() {
        let mut image = Image::filled(64, 64, [0; 3]);
        image.fill_disc(32.0, 32.0, 10.0, [255; 3]);
        let area = count(&image, [255; 3]) as f64;
        assert!(
            (area - std::f64::consts::PI * 100.0).abs() < 0.05 * 314.0,
            "area {area}"
        );
        for (x, y) in [(31, 31), (22, 32), (41, 32), (32, 22), (32, 41)] {
            assert_eq!(image.pixel(x, y), Some([255; 3]), "({x},{y})");
        }
        assert_eq!(image.pixel(20, 20), Some([0; 3]));
        // Mirror symmetry about the centre x = 32.
        for y in 0..64 {
            for x in 0..32 {
                assert_eq!(image.pixel(x, y), image.pixel(63 - x, y));
            }
        }
    }

    #[test]
    fn tiny_disc_still_draws_one_pixel() {
        let mut image = Image::filled(4, 4, [0; 3]);
        image.fill_disc(1.5, 2.5, 0.01, [9; 3]);
        assert_eq!(count(&image, [9; 3]), 1);
        assert_eq!(image.pixel(1, 2), Some([9; 3]));
    }

    #[test]
    fn clipping_never_panics() {
        let mut image = Image::filled(8, 8, [0; 3]);
        image.fill_disc(-100.0, 4.0, 3.0, [1; 3]);
        image.fill_disc(f64::NAN, 4.0, 3.0, [1; 3]);
        image.fill_disc(7.9, 7.9, 1e6_f64.min(50.0), [1; 3]);
        image.fill_rect(-5, -5, 100, 2, [2; 3]);
        image.text(-3, 5, "12", 3, [3; 3]);
        assert_eq!(image.rgb.len(), 8 * 8 * 3);
    }

    #[test]
    fn depth_test_keeps_the_nearest() {
        let mut canvas = DepthCanvas::new(16, 16, [0; 3]);
        canvas.splat(8.0, 8.0, 4.0, 1.0, [10; 3]);
        canvas.splat(8.0, 8.0, 2.0, 0.5, [20; 3]); // behind: hidden
        assert_eq!(canvas.image.pixel(8, 8), Some([10; 3]));
        canvas.splat(8.0, 8.0, 2.0, 2.0, [30; 3]); // in front
        assert_eq!(canvas.image.pixel(8, 8), Some([30; 3]));
        assert_eq!(canvas.image.pixel(5, 8), Some([10; 3]));
    }

    #[test]
    fn text_draws_ink() {
        let mut image = Image::filled(40, 10, [0; 3]);
        image.text(1, 1, "1.5 m", 1, [255; 3]);
        assert!(count(&image, [255; 3]) > 20);
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        #[test]
        fn disc_pixels_lie_within_radius(cx in -5.0f64..25.0, cy in -5.0f64..25.0, r in 0.0f64..8.0) {
            let mut n = 0;
            for_disc_pixels(cx, cy, r, 20, 20, |x, y| {
                n += 1;
                let (dx, dy) = (x as f64 + 0.5 - cx, y as f64 + 0.5 - cy);
                assert!(dx * dx + dy * dy <= r.max(MIN_DISC_RADIUS).powi(2) + 1e-9);
                assert!((0..20).contains(&x) && (0..20).contains(&y));
            });
            // A centre inside the image always covers at least its own pixel.
            if (0.0..20.0).contains(&cx) && (0.0..20.0).contains(&cy) {
                prop_assert!(n >= 1);
            }
        }
    }
}
