//! Raster images: plain buffers for the rest of the workspace, and the only PNG encoder and
//! PNG/JPEG decoder.
//!
//! Every other crate hands in and takes out [`Raster`] buffers (row-major, interleaved
//! channels, row 0 at the top). Encoding keeps each caller's settings bit for bit:
//! [`PngCompression::Default`] is the `image` crate's default (what `save_with_format` and
//! `write_to` use), [`PngCompression::Best`] is best compression with adaptive filters,
//! [`PngCompression::Frames`] fast compression with the Up filter (quick to decode).

use crate::error::{FormatError, IoError};
use ::image::codecs::png::{CompressionType, FilterType, PngEncoder};
use ::image::{
    ColorType, DynamicImage, ExtendedColorType, ImageDecoder, ImageEncoder, ImageReader,
};
use std::io::Cursor;
use std::path::Path;

/// Channel layout of interleaved samples.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum PixelLayout {
    /// One grey channel.
    Gray,
    /// Grey and alpha.
    GrayAlpha,
    /// Red, green, blue.
    Rgb,
    /// Red, green, blue, alpha.
    Rgba,
}

impl PixelLayout {
    /// Samples per pixel.
    pub fn channels(self) -> usize {
        match self {
            Self::Gray => 1,
            Self::GrayAlpha => 2,
            Self::Rgb => 3,
            Self::Rgba => 4,
        }
    }

    /// Whether the layout has colour (not grey).
    pub fn has_color(self) -> bool {
        matches!(self, Self::Rgb | Self::Rgba)
    }
}

/// An owned image: `width × height` pixels of `layout.channels()` samples each, row-major,
/// row 0 at the top.
#[derive(Debug, Clone, PartialEq)]
pub struct Raster<T> {
    /// Columns (px).
    pub width: usize,
    /// Rows (px).
    pub height: usize,
    /// Channel layout.
    pub layout: PixelLayout,
    /// `width · height · channels` samples.
    pub data: Vec<T>,
}

impl<T> Raster<T> {
    /// Whether `data` holds exactly `width · height · channels` samples.
    pub fn is_consistent(&self) -> bool {
        self.width
            .checked_mul(self.height)
            .and_then(|n| n.checked_mul(self.layout.channels()))
            == Some(self.data.len())
    }
}

/// The samples of an image to encode, borrowed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SampleSlice<'a> {
    /// 8-bit samples.
    U8(&'a [u8]),
    /// 16-bit samples (the values as they are, e.g. a 12-bit DN 0 … 4095).
    U16(&'a [u16]),
}

/// An image to encode, borrowed: the same layout rules as [`Raster`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImageRef<'a> {
    /// Columns (px).
    pub width: usize,
    /// Rows (px).
    pub height: usize,
    /// Channel layout.
    pub layout: PixelLayout,
    /// The samples.
    pub samples: SampleSlice<'a>,
}

impl<'a> From<&'a Raster<u8>> for ImageRef<'a> {
    fn from(r: &'a Raster<u8>) -> Self {
        Self {
            width: r.width,
            height: r.height,
            layout: r.layout,
            samples: SampleSlice::U8(&r.data),
        }
    }
}

impl<'a> From<&'a Raster<u16>> for ImageRef<'a> {
    fn from(r: &'a Raster<u16>) -> Self {
        Self {
            width: r.width,
            height: r.height,
            layout: r.layout,
            samples: SampleSlice::U16(&r.data),
        }
    }
}

/// PNG encoder settings (the written bytes depend on them).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PngCompression {
    /// The `image` crate's default compression and filter (`fdeflate`, adaptive filters: solver
    /// outputs, glTF textures written by the scene builder).
    #[default]
    Default,
    /// Best compression with adaptive filters (the evaluation scenes' textures).
    Best,
    /// The default's fast DEFLATE (`fdeflate`) with the Up filter on every row (rendered stack
    /// frames): the files are read far more often than written, and Up rows unfilter in a few
    /// vector operations where the adaptive choice mostly picks Paeth, which unfilters a pixel
    /// at a time. On the 80 × 640×480 RGB card stack: 523 KiB and 1.27 ms to decode a frame
    /// against 492 KiB and 1.89 ms (`cargo run --release -p lcdepth-io --example png_reencode`).
    Frames,
}

fn extended_color(layout: PixelLayout, sixteen: bool) -> ExtendedColorType {
    match (layout, sixteen) {
        (PixelLayout::Gray, false) => ExtendedColorType::L8,
        (PixelLayout::GrayAlpha, false) => ExtendedColorType::La8,
        (PixelLayout::Rgb, false) => ExtendedColorType::Rgb8,
        (PixelLayout::Rgba, false) => ExtendedColorType::Rgba8,
        (PixelLayout::Gray, true) => ExtendedColorType::L16,
        (PixelLayout::GrayAlpha, true) => ExtendedColorType::La16,
        (PixelLayout::Rgb, true) => ExtendedColorType::Rgb16,
        (PixelLayout::Rgba, true) => ExtendedColorType::Rgba16,
    }
}

/// Encodes an 8- or 16-bit image as PNG bytes.
pub fn encode_png(img: ImageRef<'_>, compression: PngCompression) -> Result<Vec<u8>, FormatError> {
    let (w, h) = (
        u32::try_from(img.width).map_err(|_| FormatError::new("image too wide for PNG"))?,
        u32::try_from(img.height).map_err(|_| FormatError::new("image too tall for PNG"))?,
    );
    let (len, sixteen) = match img.samples {
        SampleSlice::U8(d) => (d.len(), false),
        SampleSlice::U16(d) => (d.len(), true),
    };
    let want = img
        .width
        .checked_mul(img.height)
        .and_then(|n| n.checked_mul(img.layout.channels()));
    if want != Some(len) {
        return Err(FormatError::new("image buffer does not match its size"));
    }
    // The encoder takes 16-bit samples as native-endian bytes (and writes them big-endian).
    let wide: Vec<u8>;
    let bytes: &[u8] = match img.samples {
        SampleSlice::U8(d) => d,
        SampleSlice::U16(d) => {
            wide = d.iter().flat_map(|v| v.to_ne_bytes()).collect();
            &wide
        }
    };
    let mut out = Vec::new();
    let color = extended_color(img.layout, sixteen);
    let written = match compression {
        PngCompression::Default => PngEncoder::new(&mut out).write_image(bytes, w, h, color),
        PngCompression::Best => {
            PngEncoder::new_with_quality(&mut out, CompressionType::Best, FilterType::Adaptive)
                .write_image(bytes, w, h, color)
        }
        PngCompression::Frames => {
            PngEncoder::new_with_quality(&mut out, CompressionType::Fast, FilterType::Up)
                .write_image(bytes, w, h, color)
        }
    };
    written.map_err(FormatError::new)?;
    Ok(out)
}

/// Encodes an image as PNG and writes it to `path` (not atomically: for files inside a
/// [`crate::StagingDir`] or written with [`crate::write_file_atomic`] by the caller).
pub fn write_png(
    path: &Path,
    img: ImageRef<'_>,
    compression: PngCompression,
) -> Result<(), IoError> {
    let bytes = encode_png(img, compression).map_err(|e| e.at(path))?;
    std::fs::write(path, bytes).map_err(|e| IoError::new(path, e))
}

/// What an image file holds, from its header.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ImageHeader {
    /// Columns (px).
    pub width: usize,
    /// Rows (px).
    pub height: usize,
    /// Channel layout.
    pub layout: PixelLayout,
    /// Bits per sample: 8, 16 or 32 (float).
    pub bits_per_sample: u16,
}

fn header_of(color: ColorType, (w, h): (u32, u32)) -> ImageHeader {
    let layout = match (color.has_color(), color.has_alpha()) {
        (false, false) => PixelLayout::Gray,
        (false, true) => PixelLayout::GrayAlpha,
        (true, false) => PixelLayout::Rgb,
        (true, true) => PixelLayout::Rgba,
    };
    ImageHeader {
        width: w as usize,
        height: h as usize,
        layout,
        bits_per_sample: color.bits_per_pixel() / color.channel_count() as u16,
    }
}

/// A decoded PNG or JPEG image in the file's own layout and bit depth, with the `image`
/// crate's conversions to other layouts.
#[derive(Debug, Clone, PartialEq)]
pub struct DecodedImage(DynamicImage);

impl DecodedImage {
    /// Size and layout.
    pub fn header(&self) -> ImageHeader {
        header_of(self.0.color(), (self.0.width(), self.0.height()))
    }

    /// The samples as stored (alpha kept) if they are 8-bit; otherwise the image back.
    pub fn into_u8(self) -> Result<Raster<u8>, Self> {
        let h = self.header();
        let data = match self.0 {
            DynamicImage::ImageLuma8(b) => b.into_raw(),
            DynamicImage::ImageLumaA8(b) => b.into_raw(),
            DynamicImage::ImageRgb8(b) => b.into_raw(),
            DynamicImage::ImageRgba8(b) => b.into_raw(),
            other => return Err(Self(other)),
        };
        Ok(raster(h, data))
    }

    /// The samples as stored (alpha kept) if they are 16-bit; otherwise the image back.
    pub fn into_u16(self) -> Result<Raster<u16>, Self> {
        let h = self.header();
        let data = match self.0 {
            DynamicImage::ImageLuma16(b) => b.into_raw(),
            DynamicImage::ImageLumaA16(b) => b.into_raw(),
            DynamicImage::ImageRgb16(b) => b.into_raw(),
            DynamicImage::ImageRgba16(b) => b.into_raw(),
            other => return Err(Self(other)),
        };
        Ok(raster(h, data))
    }

    /// Converted to 8-bit RGB (alpha dropped).
    pub fn to_rgb8(&self) -> Raster<u8> {
        let h = self.header();
        raster_as(h, PixelLayout::Rgb, self.0.to_rgb8().into_raw())
    }

    /// Converted to 8-bit RGBA.
    pub fn to_rgba8(&self) -> Raster<u8> {
        let h = self.header();
        raster_as(h, PixelLayout::Rgba, self.0.to_rgba8().into_raw())
    }

    /// Converted to 16-bit grey (alpha dropped; 8-bit values scaled by 257).
    pub fn to_gray16(&self) -> Raster<u16> {
        let h = self.header();
        raster_as(h, PixelLayout::Gray, self.0.to_luma16().into_raw())
    }

    /// Converted to 16-bit RGB (alpha dropped; 8-bit values scaled by 257).
    pub fn to_rgb16(&self) -> Raster<u16> {
        let h = self.header();
        raster_as(h, PixelLayout::Rgb, self.0.to_rgb16().into_raw())
    }

    /// Converted to 16-bit RGBA.
    pub fn to_rgba16(&self) -> Raster<u16> {
        let h = self.header();
        raster_as(h, PixelLayout::Rgba, self.0.to_rgba16().into_raw())
    }
}

/// The samples of a frame file without alpha, at the file's bit depth: 8-bit or 16-bit, gray
/// or RGB.
#[derive(Debug, Clone, PartialEq)]
pub enum OpaqueSamples {
    /// 8-bit gray or RGB.
    U8(Raster<u8>),
    /// 16-bit gray or RGB.
    U16(Raster<u16>),
}

/// `data` with every `channels`-th sample (the alpha of each pixel) removed.
fn drop_alpha<T: Copy>(data: Vec<T>, channels: usize) -> Vec<T> {
    data.chunks_exact(channels)
        .flat_map(|p| p[..channels - 1].iter().copied())
        .collect()
}

impl DecodedImage {
    /// The samples at the file's own bit depth with alpha dropped (gray + alpha → gray, RGBA →
    /// RGB); `Err` with the image back for other sample types (32-bit float).
    pub fn into_opaque(self) -> Result<OpaqueSamples, Self> {
        let h = self.header();
        let (layout, alpha) = match h.layout {
            PixelLayout::Gray | PixelLayout::GrayAlpha => {
                (PixelLayout::Gray, h.layout.channels() == 2)
            }
            PixelLayout::Rgb | PixelLayout::Rgba => (PixelLayout::Rgb, h.layout.channels() == 4),
        };
        let strip = |n: usize| if alpha { n + 1 } else { n };
        let nc = strip(layout.channels());
        match self.into_u8() {
            Ok(r) if alpha => Ok(OpaqueSamples::U8(raster_as(
                h,
                layout,
                drop_alpha(r.data, nc),
            ))),
            Ok(r) => Ok(OpaqueSamples::U8(r)),
            Err(img) => match img.into_u16() {
                Ok(r) if alpha => Ok(OpaqueSamples::U16(raster_as(
                    h,
                    layout,
                    drop_alpha(r.data, nc),
                ))),
                Ok(r) => Ok(OpaqueSamples::U16(r)),
                Err(img) => Err(img),
            },
        }
    }
}

/// Encodes an 8-bit gray or RGB image as baseline JPEG of `quality` (1–100).
pub fn encode_jpeg(img: ImageRef<'_>, quality: u8) -> Result<Vec<u8>, FormatError> {
    let SampleSlice::U8(d) = img.samples else {
        return Err(FormatError::new("JPEG takes 8-bit samples"));
    };
    let color = match img.layout {
        PixelLayout::Gray => ExtendedColorType::L8,
        PixelLayout::Rgb => ExtendedColorType::Rgb8,
        _ => return Err(FormatError::new("JPEG takes gray or RGB samples")),
    };
    if img
        .width
        .checked_mul(img.height)
        .and_then(|n| n.checked_mul(img.layout.channels()))
        != Some(d.len())
    {
        return Err(FormatError::new("image buffer does not match its size"));
    }
    let (w, h) = (
        u32::try_from(img.width).map_err(|_| FormatError::new("image too wide for JPEG"))?,
        u32::try_from(img.height).map_err(|_| FormatError::new("image too tall for JPEG"))?,
    );
    let mut out = Vec::new();
    ::image::codecs::jpeg::JpegEncoder::new_with_quality(&mut out, quality.clamp(1, 100))
        .write_image(d, w, h, color)
        .map_err(FormatError::new)?;
    Ok(out)
}

fn raster<T>(h: ImageHeader, data: Vec<T>) -> Raster<T> {
    raster_as(h, h.layout, data)
}

fn raster_as<T>(h: ImageHeader, layout: PixelLayout, data: Vec<T>) -> Raster<T> {
    Raster {
        width: h.width,
        height: h.height,
        layout,
        data,
    }
}

fn reader_for(path: &Path) -> Result<ImageReader<std::io::BufReader<std::fs::File>>, IoError> {
    ImageReader::open(path)
        .map_err(|e| IoError::new(path, e))?
        .with_guessed_format()
        .map_err(|e| IoError::new(path, e))
}

/// Reads the header of a PNG or JPEG file (the format is sniffed from the content).
pub fn read_image_header(path: &Path) -> Result<ImageHeader, IoError> {
    let decoder = reader_for(path)?
        .into_decoder()
        .map_err(|e| IoError::new(path, e))?;
    Ok(header_of(decoder.color_type(), decoder.dimensions()))
}

/// Decodes a PNG or JPEG file (the format is sniffed from the content; the `image` crate's
/// default limits apply). The message is the decoder's.
pub fn read_image(path: &Path) -> Result<DecodedImage, IoError> {
    let img = reader_for(path)?
        .decode()
        .map_err(|e| IoError::new(path, e))?;
    Ok(DecodedImage(img))
}

/// Decodes PNG or JPEG bytes (the format is sniffed; the `image` crate's default limits).
pub fn decode_image(bytes: &[u8]) -> Result<DecodedImage, FormatError> {
    ::image::load_from_memory(bytes)
        .map(DecodedImage)
        .map_err(FormatError::new)
}

/// Decodes an 8-bit image file whose layout is one of `accept` straight into `buf` (resized,
/// its allocation reused) and returns its header; `Ok(None)` for any other layout or bit
/// depth (nothing decoded). The fast path of the solver's frame loading.
pub fn read_u8_into(
    path: &Path,
    accept: &[PixelLayout],
    buf: &mut Vec<u8>,
) -> Result<Option<ImageHeader>, IoError> {
    let bytes = std::fs::read(path).map_err(|e| IoError::new(path, e))?;
    let decoder = ImageReader::new(Cursor::new(bytes))
        .with_guessed_format()
        .map_err(|e| IoError::new(path, e))?
        .into_decoder()
        .map_err(|e| IoError::new(path, e))?;
    let header = header_of(decoder.color_type(), decoder.dimensions());
    if header.bits_per_sample != 8 || !accept.contains(&header.layout) {
        return Ok(None);
    }
    let n = usize::try_from(decoder.total_bytes())
        .map_err(|_| IoError::new(path, "image too large"))?;
    buf.resize(n, 0);
    decoder.read_image(buf).map_err(|e| IoError::new(path, e))?;
    Ok(Some(header))
}

/// Size limits of an untrusted image (e.g. a texture inside a glTF file).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DecodeLimits {
    /// Largest width and height (px).
    pub max_side: u32,
    /// Largest allocation of the decoder (bytes).
    pub max_alloc_bytes: u64,
}

/// Decodes PNG or JPEG bytes, rejecting sizes outside `1 ..= limits.max_side` per side from
/// the header, before decoding, and decoding under `limits`. Messages: `cannot read: …`,
/// `not a PNG or JPEG image`, `image is W×H px; the limit is 1..=N per side`,
/// `cannot decode: …`.
pub fn decode_image_limited(
    bytes: &[u8],
    limits: &DecodeLimits,
) -> Result<DecodedImage, FormatError> {
    let reader = ImageReader::new(Cursor::new(bytes))
        .with_guessed_format()
        .map_err(|e| FormatError::new(format!("cannot read: {e}")))?;
    if reader.format().is_none() {
        return Err(FormatError::new("not a PNG or JPEG image"));
    }
    let (w, h) = reader
        .into_dimensions()
        .map_err(|e| FormatError::new(format!("cannot decode: {e}")))?;
    let max = limits.max_side;
    if w == 0 || h == 0 || w > max || h > max {
        return Err(FormatError::new(format!(
            "image is {w}×{h} px; the limit is 1..={max} per side"
        )));
    }
    let mut reader = ImageReader::new(Cursor::new(bytes))
        .with_guessed_format()
        .map_err(|e| FormatError::new(format!("cannot read: {e}")))?;
    let mut l = ::image::Limits::default();
    l.max_image_width = Some(max);
    l.max_image_height = Some(max);
    l.max_alloc = Some(limits.max_alloc_bytes);
    reader.limits(l);
    reader
        .decode()
        .map(DecodedImage)
        .map_err(|e| FormatError::new(format!("cannot decode: {e}")))
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    fn gradient(layout: PixelLayout, w: usize, h: usize) -> Raster<u8> {
        let n = w * h * layout.channels();
        Raster {
            width: w,
            height: h,
            layout,
            data: (0..n).map(|i| (i * 37 % 256) as u8).collect(),
        }
    }

    #[test]
    fn png_roundtrips_8_and_16_bit_gray_and_rgb() {
        for layout in [PixelLayout::Gray, PixelLayout::Rgb, PixelLayout::Rgba] {
            let r8 = gradient(layout, 5, 3);
            let r16 = Raster {
                width: r8.width,
                height: r8.height,
                layout,
                data: r8.data.iter().map(|&v| v as u16 * 257 + 3).collect(),
            };
            for c in [
                PngCompression::Default,
                PngCompression::Best,
                PngCompression::Frames,
            ] {
                let png = encode_png((&r8).into(), c).unwrap();
                let back = decode_image(&png).unwrap();
                assert_eq!(back.header().layout, layout);
                assert_eq!(back.into_u8().unwrap(), r8);
                let png = encode_png((&r16).into(), c).unwrap();
                let back = decode_image(&png).unwrap();
                assert_eq!(back.header().bits_per_sample, 16);
                assert_eq!(back.into_u16().unwrap(), r16);
            }
        }
    }

    #[test]
    fn encoder_settings_match_the_image_crate() {
        let r = gradient(PixelLayout::Rgb, 17, 9);
        let img = ::image::RgbImage::from_raw(17, 9, r.data.clone()).unwrap();
        let mut default = Cursor::new(Vec::new());
        img.write_to(&mut default, ::image::ImageFormat::Png)
            .unwrap();
        assert_eq!(
            encode_png((&r).into(), PngCompression::Default).unwrap(),
            default.into_inner()
        );
        let mut best = Vec::new();
        PngEncoder::new_with_quality(&mut best, CompressionType::Best, FilterType::Adaptive)
            .write_image(&r.data, 17, 9, ExtendedColorType::Rgb8)
            .unwrap();
        assert_eq!(encode_png((&r).into(), PngCompression::Best).unwrap(), best);
        let wide = ::image::ImageBuffer::<::image::Luma<u16>, _>::from_raw(
            17,
            9,
            (0..153u16).map(|v| v * 400).collect::<Vec<u16>>(),
        )
        .unwrap();
        let mut default16 = Cursor::new(Vec::new());
        wide.write_to(&mut default16, ::image::ImageFormat::Png)
            .unwrap();
        let r16 = Raster {
            width: 17,
            height: 9,
            layout: PixelLayout::Gray,
            data: wide.into_raw(),
        };
        assert_eq!(
            encode_png((&r16).into(), PngCompression::Default).unwrap(),
            default16.into_inner()
        );
    }

    #[test]
    fn size_mismatch_and_limits_are_errors() {
        let mut r = gradient(PixelLayout::Rgb, 4, 4);
        r.data.pop();
        assert!(!r.is_consistent());
        let e = encode_png((&r).into(), PngCompression::Default).unwrap_err();
        assert_eq!(e.to_string(), "image buffer does not match its size");
        let png = encode_png(
            (&gradient(PixelLayout::Gray, 8, 2)).into(),
            PngCompression::Best,
        )
        .unwrap();
        let limits = DecodeLimits {
            max_side: 4,
            max_alloc_bytes: 1 << 20,
        };
        let e = decode_image_limited(&png, &limits).unwrap_err().to_string();
        assert_eq!(e, "image is 8×2 px; the limit is 1..=4 per side");
        let e = decode_image_limited(b"GIF89a...", &limits).unwrap_err();
        assert!(
            e.0.starts_with("not a PNG") || e.0.starts_with("cannot"),
            "{e}"
        );
        assert_eq!(
            decode_image_limited(b"plain text", &limits).unwrap_err().0,
            "not a PNG or JPEG image"
        );
    }

    #[test]
    fn alpha_is_dropped_at_the_files_bit_depth_and_jpeg_roundtrips_closely() {
        let rgba = gradient(PixelLayout::Rgba, 5, 3);
        let png = encode_png((&rgba).into(), PngCompression::Default).unwrap();
        let OpaqueSamples::U8(rgb) = decode_image(&png).unwrap().into_opaque().unwrap() else {
            panic!("8-bit")
        };
        assert_eq!(rgb.layout, PixelLayout::Rgb);
        let want: Vec<u8> = (0..15)
            .flat_map(|p| rgba.data[p * 4..p * 4 + 3].to_vec())
            .collect();
        assert_eq!(rgb.data, want);
        let ga = Raster {
            width: 4,
            height: 2,
            layout: PixelLayout::GrayAlpha,
            data: (0..16u16).map(|v| v * 4000).collect::<Vec<u16>>(),
        };
        let png = encode_png((&ga).into(), PngCompression::Default).unwrap();
        let OpaqueSamples::U16(g) = decode_image(&png).unwrap().into_opaque().unwrap() else {
            panic!("16-bit")
        };
        assert_eq!(g.layout, PixelLayout::Gray);
        assert_eq!(g.data, (0..8u16).map(|v| v * 8000).collect::<Vec<u16>>());
        let smooth = Raster {
            width: 16,
            height: 16,
            layout: PixelLayout::Rgb,
            data: (0..768)
                .map(|i| ((i / 3) % 16 * 8 + (i % 3) * 20) as u8)
                .collect(),
        };
        let jpg = encode_jpeg((&smooth).into(), 95).unwrap();
        assert!(jpg.starts_with(&[0xFF, 0xD8]), "JPEG SOI marker");
        let back = decode_image(&jpg).unwrap().into_u8().unwrap();
        let worst = back
            .data
            .iter()
            .zip(&smooth.data)
            .map(|(a, b)| (*a as i32 - *b as i32).abs())
            .max()
            .unwrap();
        assert!(worst <= 12, "JPEG q95 error {worst}");
    }

    #[test]
    fn u8_fast_path_decodes_only_accepted_layouts() {
        let dir = std::env::temp_dir().join(format!("lcdepth-io-u8-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let g = gradient(PixelLayout::Gray, 6, 4);
        let p = dir.join("g.png");
        write_png(&p, (&g).into(), PngCompression::Default).unwrap();
        let mut buf = vec![9; 100];
        let h = read_u8_into(&p, &[PixelLayout::Gray], &mut buf)
            .unwrap()
            .unwrap();
        assert_eq!((h.width, h.height, h.layout), (6, 4, PixelLayout::Gray));
        assert_eq!(buf, g.data);
        assert_eq!(
            read_u8_into(&p, &[PixelLayout::Rgb], &mut buf).unwrap(),
            None
        );
        assert_eq!(read_image_header(&p).unwrap(), h);
        assert_eq!(
            read_image(&p).unwrap().to_gray16().data[1],
            g.data[1] as u16 * 257
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
