//! 16-bit grayscale depth PNGs (read and write) and 8-bit RGB PNGs (write, for rendered maps).
//!
//! Only 16-bit grayscale is accepted as depth: 8-bit or colour PNGs are almost always
//! visualisations whose values are not depth units, and silently widening them would turn a
//! preview image into wrong metres, so they are refused with an error naming what was found.

use std::io::{Cursor, Write};

use crate::IoError;

/// Largest image (width × height) the readers and writers accept: 8192 × 8192 pixels
/// (128 MiB of 16-bit depth), far above any depth camera.
pub const MAX_IMAGE_PIXELS: u64 = 8192 * 8192;

fn png_err(message: impl Into<String>) -> IoError {
    IoError::Png {
        message: message.into(),
    }
}

fn check_dimensions(width: u32, height: u32) -> Result<usize, IoError> {
    let pixels = u64::from(width) * u64::from(height);
    if width == 0 || height == 0 {
        return Err(IoError::invalid(
            "width/height",
            format!("{width} × {height}: a PNG needs at least one pixel"),
        ));
    }
    if pixels > MAX_IMAGE_PIXELS {
        return Err(IoError::invalid(
            "width/height",
            format!("{width} × {height} = {pixels} pixels exceeds the limit of {MAX_IMAGE_PIXELS}"),
        ));
    }
    usize::try_from(pixels)
        .map_err(|_| IoError::invalid("width/height", "too large for this machine"))
}

/// The `(width, height)` a PNG header declares, without decoding any pixel: lets a caller
/// check sizes (a rig's pixel budget, a camera's resolution) before decoding.
///
/// ```rust
/// let mut png = Vec::new();
/// gtd_io::write_depth_png(&mut png, 3, 2, &[0; 6])?;
/// assert_eq!(gtd_io::read_png_dimensions(&png)?, (3, 2));
/// # Ok::<(), gtd_io::IoError>(())
/// ```
///
/// # Errors
/// [`IoError::Png`] when the header cannot be read.
pub fn read_png_dimensions(bytes: &[u8]) -> Result<(u32, u32), IoError> {
    let mut decoder = png::Decoder::new(Cursor::new(bytes));
    decoder.set_limits(png::Limits {
        bytes: 4 * MAX_IMAGE_PIXELS as usize,
    });
    let info = decoder
        .read_header_info()
        .map_err(|e| png_err(format!("cannot read the header: {e}")))?;
    Ok((info.width, info.height))
}

/// Reads a 16-bit grayscale PNG: `(width, height, row-major raw values)`.
///
/// The image size is checked against [`MAX_IMAGE_PIXELS`] from the header, before the pixel
/// buffer is allocated. Colour, palette, alpha and 1/2/4/8-bit images are refused.
///
/// ```rust
/// let mut png = Vec::new();
/// gtd_io::write_depth_png(&mut png, 3, 2, &[0, 1, 2, 1000, 20000, 65535])?;
/// let (w, h, depth) = gtd_io::read_depth_png(&png)?;
/// assert_eq!((w, h), (3, 2));
/// assert_eq!(depth, vec![0, 1, 2, 1000, 20000, 65535]);
/// # Ok::<(), gtd_io::IoError>(())
/// ```
pub fn read_depth_png(bytes: &[u8]) -> Result<(u32, u32, Vec<u16>), IoError> {
    let mut decoder = png::Decoder::new(Cursor::new(bytes));
    // Bounds the decoder's own intermediate buffers too.
    decoder.set_limits(png::Limits {
        bytes: 4 * MAX_IMAGE_PIXELS as usize,
    });
    let info = decoder
        .read_header_info()
        .map_err(|e| png_err(format!("cannot read the header: {e}")))?;
    let (width, height) = (info.width, info.height);
    let (color, depth) = (info.color_type, info.bit_depth);
    if color != png::ColorType::Grayscale || depth != png::BitDepth::Sixteen {
        return Err(png_err(format!(
            "a depth image must be 16-bit grayscale, this one is {color:?} with {} bits per sample",
            depth as u8
        )));
    }
    let pixels = check_dimensions(width, height).map_err(|e| png_err(e.to_string()))?;
    let mut reader = decoder
        .read_info()
        .map_err(|e| png_err(format!("cannot read the image info: {e}")))?;
    let size = reader
        .output_buffer_size()
        .filter(|&s| s == 2 * pixels)
        .ok_or_else(|| png_err("unexpected output buffer size"))?;
    let mut buf = vec![0u8; size];
    reader
        .next_frame(&mut buf)
        .map_err(|e| png_err(format!("corrupt image data: {e}")))?;
    // PNG stores 16-bit samples big-endian.
    let data = buf
        .chunks_exact(2)
        .map(|b| {
            u16::from_be_bytes([
                b.first().copied().unwrap_or(0),
                b.get(1).copied().unwrap_or(0),
            ])
        })
        .collect();
    Ok((width, height, data))
}

/// Writes a 16-bit grayscale PNG from row-major raw values (`data.len() == width × height`).
pub fn write_depth_png<W: Write>(
    w: W,
    width: u32,
    height: u32,
    data: &[u16],
) -> Result<(), IoError> {
    let pixels = check_dimensions(width, height)?;
    if data.len() != pixels {
        return Err(IoError::invalid(
            "data",
            format!("{} values for a {width} × {height} image", data.len()),
        ));
    }
    let bytes: Vec<u8> = data.iter().flat_map(|v| v.to_be_bytes()).collect();
    encode(
        w,
        width,
        height,
        png::ColorType::Grayscale,
        png::BitDepth::Sixteen,
        &bytes,
    )
}

/// Writes an 8-bit RGB PNG from row-major `r g b` triples (`rgb.len() == 3 × width × height`).
///
/// ```rust
/// let mut png = Vec::new();
/// gtd_io::write_rgb_png(&mut png, 2, 1, &[255, 0, 0, 0, 128, 0])?;
/// assert!(png.starts_with(b"\x89PNG"));
/// # Ok::<(), gtd_io::IoError>(())
/// ```
pub fn write_rgb_png<W: Write>(w: W, width: u32, height: u32, rgb: &[u8]) -> Result<(), IoError> {
    let pixels = check_dimensions(width, height)?;
    if rgb.len() != 3 * pixels {
        return Err(IoError::invalid(
            "rgb",
            format!(
                "{} bytes for a {width} × {height} image (needs {})",
                rgb.len(),
                3 * pixels
            ),
        ));
    }
    encode(
        w,
        width,
        height,
        png::ColorType::Rgb,
        png::BitDepth::Eight,
        rgb,
    )
}

fn encode<W: Write>(
    w: W,
    width: u32,
    height: u32,
    color: png::ColorType,
    depth: png::BitDepth,
    bytes: &[u8],
) -> Result<(), IoError> {
    let mut encoder = png::Encoder::new(w, width, height);
    encoder.set_color(color);
    encoder.set_depth(depth);
    let mut writer = encoder
        .write_header()
        .map_err(|e| png_err(format!("cannot write the header: {e}")))?;
    writer
        .write_image_data(bytes)
        .map_err(|e| png_err(format!("cannot write the image: {e}")))?;
    writer
        .finish()
        .map_err(|e| png_err(format!("cannot finish the file: {e}")))
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;

    fn encode_png(
        width: u32,
        height: u32,
        color: png::ColorType,
        depth: png::BitDepth,
        bytes: &[u8],
    ) -> Vec<u8> {
        let mut out = Vec::new();
        encode(&mut out, width, height, color, depth, bytes).unwrap();
        out
    }

    #[test]
    fn depth_round_trip() {
        let (w, h) = (7u32, 5u32);
        let data: Vec<u16> = (0..w * h).map(|i| (i * 1871 % 65536) as u16).collect();
        let mut out = Vec::new();
        write_depth_png(&mut out, w, h, &data).unwrap();
        assert_eq!(read_depth_png(&out).unwrap(), (w, h, data));
    }

    #[test]
    fn refuses_non_depth_images() {
        let gray8 = encode_png(
            2,
            2,
            png::ColorType::Grayscale,
            png::BitDepth::Eight,
            &[0; 4],
        );
        let m = read_depth_png(&gray8).unwrap_err().to_string();
        assert!(
            m.contains("must be 16-bit grayscale, this one is Grayscale with 8 bits"),
            "{m}"
        );
        let rgb = encode_png(2, 2, png::ColorType::Rgb, png::BitDepth::Eight, &[0; 12]);
        let m = read_depth_png(&rgb).unwrap_err().to_string();
        assert!(m.contains("this one is Rgb"), "{m}");
        let rgb16 = encode_png(1, 1, png::ColorType::Rgb, png::BitDepth::Sixteen, &[0; 6]);
        assert!(read_depth_png(&rgb16).is_err());
        assert!(read_depth_png(b"not a png")
            .unwrap_err()
            .to_string()
            .starts_with("PNG: cannot read the header"));
    }

    /// CRC-32 (PNG chunk checksum), to forge headers in tests.
    fn crc32(bytes: &[u8]) -> u32 {
        let mut crc = !0u32;
        for &b in bytes {
            crc ^= u32::from(b);
            for _ in 0..8 {
                crc = if crc & 1 != 0 {
                    (crc >> 1) ^ 0xedb8_8320
                } else {
                    crc >> 1
                };
            }
        }
        !crc
    }

    #[test]
    fn huge_declared_dimensions_fail_before_allocating() {
        let mut file = encode_png(
            1,
            1,
            png::ColorType::Grayscale,
            png::BitDepth::Sixteen,
            &[0, 0],
        );
        // IHDR data starts at byte 16 (8 signature + 4 length + 4 type); CRC covers type + data.
        file[16..20].copy_from_slice(&100_000u32.to_be_bytes());
        file[20..24].copy_from_slice(&100_000u32.to_be_bytes());
        let crc = crc32(&file[12..29]);
        file[29..33].copy_from_slice(&crc.to_be_bytes());
        let m = read_depth_png(&file).unwrap_err().to_string();
        assert!(m.contains("exceeds the limit"), "{m}");
    }

    #[test]
    fn writers_check_lengths_and_dimensions() {
        let m = write_depth_png(Vec::new(), 2, 2, &[0; 3])
            .unwrap_err()
            .to_string();
        assert_eq!(m, "invalid argument `data`: 3 values for a 2 × 2 image");
        assert!(write_depth_png(Vec::new(), 0, 2, &[]).is_err());
        assert!(write_depth_png(Vec::new(), 100_000, 100_000, &[])
            .unwrap_err()
            .to_string()
            .contains("exceeds"));
        let m = write_rgb_png(Vec::new(), 2, 1, &[0; 5])
            .unwrap_err()
            .to_string();
        assert!(m.starts_with("invalid argument `rgb`"), "{m}");
        let mut out = Vec::new();
        write_rgb_png(&mut out, 2, 1, &[1, 2, 3, 4, 5, 6]).unwrap();
        let mut reader = png::Decoder::new(Cursor::new(&out)).read_info().unwrap();
        let mut buf = vec![0; reader.output_buffer_size().unwrap()];
        reader.next_frame(&mut buf).unwrap();
        assert_eq!(buf, vec![1, 2, 3, 4, 5, 6]);
    }
}
