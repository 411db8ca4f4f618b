//! Re-encodes a folder of 8-bit RGB PNG frames with other DEFLATE settings and PNG filters, and
//! prints each variant's size and the time [`read_u8_into`] takes to decode it (best of five
//! passes over all frames, one thread). A measuring aid for the solver's frame decoding.
//!
//! `cargo run --release -p lcdepth-io --example png_reencode -- FRAMES_DIR OUT_DIR`
//!
//! Writes `OUT_DIR/<variant>/<frame>.png` for every variant, so that other decoders can be
//! timed on the same files.
use image::ImageEncoder;
use image::codecs::png::{CompressionType, FilterType, PngEncoder};
use lcdepth_io::raster::{PixelLayout, PngCompression, Raster, encode_png, read_u8_into};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// How a variant is encoded.
#[derive(Clone, Copy)]
enum Encoding {
    /// With the project's encoder ([`encode_png`]).
    Project(PngCompression),
    /// With the `image` crate's encoder at these settings.
    Other(CompressionType, FilterType),
}

/// Best-of-five time (s) to decode every file of `names` in `dir`.
fn decode_time(dir: &Path, names: &[PathBuf]) -> f64 {
    let mut buf = Vec::new();
    let mut best = f64::MAX;
    for _ in 0..5 {
        let t = Instant::now();
        for n in names {
            read_u8_into(&dir.join(n), &[PixelLayout::Rgb], &mut buf)
                .expect("decode")
                .expect("an 8-bit RGB PNG");
        }
        best = best.min(t.elapsed().as_secs_f64());
    }
    best
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let [_, src, out] = &args[..] else {
        panic!("usage: png_reencode FRAMES_DIR OUT_DIR");
    };
    let (src, out) = (Path::new(src), Path::new(out));
    let mut names: Vec<PathBuf> = std::fs::read_dir(src)
        .expect("read FRAMES_DIR")
        .map(|e| PathBuf::from(e.expect("entry").file_name()))
        .filter(|n| n.extension().is_some_and(|e| e == "png"))
        .collect();
    names.sort();
    let per_frame = |t: f64| 1e3 * t / names.len() as f64;
    let size_of = |dir: &Path| -> f64 {
        let bytes: u64 = names
            .iter()
            .map(|n| std::fs::metadata(dir.join(n)).expect("stat").len())
            .sum();
        bytes as f64 / 1024.0 / names.len() as f64
    };
    println!(
        "{} frames: as written   {:6.0} KiB/frame, decode {:.2} ms/frame",
        names.len(),
        size_of(src),
        per_frame(decode_time(src, &names))
    );
    let images: Vec<Raster<u8>> = names
        .iter()
        .map(|n| {
            let mut data = Vec::new();
            let h = read_u8_into(&src.join(n), &[PixelLayout::Rgb], &mut data)
                .expect("decode")
                .expect("an 8-bit RGB PNG");
            Raster {
                width: h.width,
                height: h.height,
                layout: PixelLayout::Rgb,
                data,
            }
        })
        .collect();
    // The project's own settings (the renderer's frames, the solver's outputs), then other
    // DEFLATE levels and filters of the same encoder.
    let encodings: [(&str, Encoding); 5] = [
        ("frames", Encoding::Project(PngCompression::Frames)),
        ("default", Encoding::Project(PngCompression::Default)),
        (
            "balanced-adaptive",
            Encoding::Other(CompressionType::Default, FilterType::Adaptive),
        ),
        (
            "balanced-up",
            Encoding::Other(CompressionType::Default, FilterType::Up),
        ),
        (
            "fast-sub",
            Encoding::Other(CompressionType::Fast, FilterType::Sub),
        ),
    ];
    for (variant, encoding) in encodings {
        let dir = out.join(variant);
        std::fs::create_dir_all(&dir).expect("create OUT_DIR");
        for (n, img) in names.iter().zip(&images) {
            let png = match encoding {
                Encoding::Project(c) => encode_png(img.into(), c).expect("encode"),
                Encoding::Other(compression, filter) => {
                    let mut png = Vec::new();
                    PngEncoder::new_with_quality(&mut png, compression, filter)
                        .write_image(
                            &img.data,
                            img.width as u32,
                            img.height as u32,
                            image::ExtendedColorType::Rgb8,
                        )
                        .expect("encode");
                    png
                }
            };
            std::fs::write(dir.join(n), png).expect("write");
        }
        println!(
            "{variant:<18} {:6.0} KiB/frame, decode {:.2} ms/frame",
            size_of(&dir),
            per_frame(decode_time(&dir, &names))
        );
    }
}
