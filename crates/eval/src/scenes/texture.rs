//! Procedural, print-like textures (8-bit sRGB), periodic in both directions so a `REPEAT`
//! sampler continues them without a seam. Every value is a pure function of (seed, texel).

use crate::error::{EvalError, Result};
use std::path::Path;

/// An 8-bit sRGB RGB texture.
#[derive(Debug, Clone, PartialEq)]
pub struct Texture {
    /// Width (texels).
    pub width: usize,
    /// Height (texels).
    pub height: usize,
    /// Row-major RGB bytes, row 0 at the top (glTF v = 0).
    pub rgb: Vec<u8>,
}

impl Texture {
    fn new(width: usize, height: usize) -> Self {
        Self {
            width,
            height,
            rgb: vec![0; width * height * 3],
        }
    }

    fn set(&mut self, x: usize, y: usize, c: [f64; 3]) {
        let i = 3 * (y * self.width + x);
        for (k, v) in c.iter().enumerate() {
            self.rgb[i + k] = v.round().clamp(0.0, 255.0) as u8;
        }
    }

    /// Luma (Rec. 601 weights on the 8-bit values) of texel (x, y).
    pub fn luma(&self, x: usize, y: usize) -> f64 {
        let i = 3 * (y * self.width + x);
        0.299 * self.rgb[i] as f64 + 0.587 * self.rgb[i + 1] as f64 + 0.114 * self.rgb[i + 2] as f64
    }

    /// PNG bytes (8-bit RGB, best compression, adaptive filters: the same bytes every run).
    pub fn png_bytes(&self, path_for_errors: &Path) -> Result<Vec<u8>> {
        use image::ImageEncoder;
        use image::codecs::png::{CompressionType, FilterType, PngEncoder};
        let mut out = Vec::new();
        PngEncoder::new_with_quality(&mut out, CompressionType::Best, FilterType::Adaptive)
            .write_image(
                &self.rgb,
                self.width as u32,
                self.height as u32,
                image::ExtendedColorType::Rgb8,
            )
            .map_err(|e| EvalError::io(path_for_errors, e))?;
        Ok(out)
    }
}

/// SplitMix64 finaliser: a good 64-bit mix.
fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Hash of (seed, a, b, c) to 64 bits.
fn hash(seed: u64, a: u64, b: u64, c: u64) -> u64 {
    mix(seed ^ mix(a ^ mix(b ^ mix(c))))
}

/// Hash to a uniform number in [0, 1).
fn unit(h: u64) -> f64 {
    (h >> 11) as f64 / (1u64 << 53) as f64
}

/// Periodic value noise in [0, 1): lattice of `cell` texels, wrapping every `period_x × period_y`
/// texels (both multiples of `cell`), smoothstep-interpolated.
fn value_noise(seed: u64, x: f64, y: f64, cell: usize, period_x: usize, period_y: usize) -> f64 {
    let (nx, ny) = ((period_x / cell) as i64, (period_y / cell) as i64);
    let (fx, fy) = (x / cell as f64, y / cell as f64);
    let (ix, iy) = (fx.floor() as i64, fy.floor() as i64);
    let (tx, ty) = (fx - ix as f64, fy - iy as f64);
    let s = |t: f64| t * t * (3.0 - 2.0 * t);
    let at = |i: i64, j: i64| {
        unit(hash(
            seed,
            i.rem_euclid(nx) as u64,
            j.rem_euclid(ny) as u64,
            cell as u64,
        ))
    };
    let (sx, sy) = (s(tx), s(ty));
    let top = at(ix, iy) * (1.0 - sx) + at(ix + 1, iy) * sx;
    let bottom = at(ix, iy + 1) * (1.0 - sx) + at(ix + 1, iy + 1) * sx;
    top * (1.0 - sy) + bottom * sy
}

/// Sum of value-noise octaves of the given cell sizes, equal weights, in [0, 1).
fn fbm(seed: u64, x: f64, y: f64, cells: &[usize], px: usize, py: usize) -> f64 {
    cells
        .iter()
        .map(|&c| value_noise(seed, x, y, c, px, py))
        .sum::<f64>()
        / cells.len() as f64
}

/// Stretch a sum of noise octaves (which clusters around 0.5) to fill [0, 1].
fn contrast(v: f64, gain: f64) -> f64 {
    (0.5 + (v - 0.5) * gain).clamp(0.0, 1.0)
}

/// A 5×7 glyph bitmap (random, about half the cells inked; never empty).
fn glyph_bit(seed: u64, glyph: u64, gx: usize, gy: usize) -> bool {
    let bits = hash(seed, glyph, 0x617, 0) & ((1u64 << 35) - 1);
    let bits = if bits.count_ones() < 8 {
        bits | 0x1F0_0000
    } else {
        bits
    };
    (bits >> (gy * 5 + gx)) & 1 == 1
}

fn lerp3(a: [f64; 3], b: [f64; 3], t: f64) -> [f64; 3] {
    [
        a[0] + (b[0] - a[0]) * t,
        a[1] + (b[1] - a[1]) * t,
        a[2] + (b[2] - a[2]) * t,
    ]
}

/// Kinds of print in a block of a card.
#[derive(Clone, Copy)]
enum Print {
    Text { scale: usize },
    Halftone { pitch: usize },
    Noise,
    Bars,
}

/// A printed card: a grid of `block × block` texel blocks, each holding text-like glyph lines
/// (1- and 2-texel strokes), a halftone (dot pitch 4–8 texels), multi-scale noise (2–32 texel
/// octaves) or bar codes (1–6 texel bars), ink on a slightly textured paper of colour `paper`
/// (8-bit sRGB). Dark ink ≈ 30, paper ≈ 220, so every block has strong contrast at 1–32 texel
/// scales.
pub fn printed_card(
    seed: u64,
    width: usize,
    height: usize,
    block: usize,
    paper: [f64; 3],
) -> Texture {
    let inks = [[28.0, 28.0, 32.0], [30.0, 40.0, 92.0], [96.0, 30.0, 34.0]];
    let mut t = Texture::new(width, height);
    for y in 0..height {
        for x in 0..width {
            let (bx, by) = (x / block, y / block);
            let (lx, ly) = (x % block, y % block);
            let hb = hash(seed, bx as u64, by as u64, 1);
            let kind = match hb % 4 {
                0 => Print::Text {
                    scale: 1 + (hb >> 8) as usize % 2,
                },
                1 => Print::Halftone {
                    pitch: [4, 6, 8][(hb >> 8) as usize % 3],
                },
                2 => Print::Noise,
                _ => Print::Bars,
            };
            let ink = inks[(hb >> 16) as usize % inks.len()];
            let grain =
                10.0 * (value_noise(seed ^ 0xA5, x as f64, y as f64, 2, width, height) - 0.5);
            let base = [paper[0] + grain, paper[1] + grain, paper[2] + grain];
            // A 2-texel paper margin around every block.
            let inside = lx >= 2 && ly >= 2 && lx < block - 2 && ly < block - 2;
            let c = if !inside {
                base
            } else {
                match kind {
                    Print::Text { scale } => {
                        let (cw, ch) = (6 * scale, 10 * scale);
                        let (col, line) = ((lx - 2) / cw, (ly - 2) / ch);
                        let (gx, gy) = (((lx - 2) % cw) / scale, ((ly - 2) % ch) / scale);
                        let glyph = hash(seed, (bx * 64 + col) as u64, (by * 64 + line) as u64, 2);
                        let space = glyph.is_multiple_of(7);
                        if !space && gx < 5 && gy < 7 && glyph_bit(seed, glyph, gx, gy) {
                            ink
                        } else {
                            base
                        }
                    }
                    Print::Halftone { pitch } => {
                        let tone = contrast(
                            fbm(seed ^ 0x33, x as f64, y as f64, &[16, 32], width, height),
                            2.5,
                        );
                        let (cx, cy) = ((lx % pitch) as f64 + 0.5, (ly % pitch) as f64 + 0.5);
                        let h = 0.5 * pitch as f64;
                        let r = h * 1.3 * tone.sqrt();
                        if (cx - h).powi(2) + (cy - h).powi(2) < r * r {
                            ink
                        } else {
                            base
                        }
                    }
                    Print::Noise => {
                        let v = contrast(
                            fbm(
                                seed ^ 0x77,
                                x as f64,
                                y as f64,
                                &[2, 4, 8, 16, 32],
                                width,
                                height,
                            ),
                            3.0,
                        );
                        lerp3(ink, base, v)
                    }
                    Print::Bars => {
                        // Bars 1..6 texels wide, the widths drawn per bar index.
                        let mut edge = 2;
                        let mut k = 0u64;
                        let mut dark = false;
                        while edge <= lx {
                            edge += 1 + (hash(seed, hb, k, 3) % 6) as usize;
                            dark = !dark;
                            k += 1;
                        }
                        if dark { ink } else { base }
                    }
                }
            };
            t.set(x, y, c);
        }
    }
    t
}

/// A wallpaper tile: a half-drop lattice of mirror-symmetric motifs (12×12 cells of 4 texels,
/// outlined) on a mottled ground (value noise with 2–16 texel octaves) with thin pinstripes.
/// Periodic in `width × height` (width a multiple of 128, height of 64).
pub fn wallpaper(seed: u64, width: usize, height: usize) -> Texture {
    let ground_a = [206.0, 196.0, 160.0];
    let ground_b = [120.0, 128.0, 96.0];
    let ink = [92.0, 26.0, 40.0];
    let (pitch, cell, cells) = (64usize, 4usize, 12usize);
    let motif_size = cell * cells; // 48 texels
    let mut t = Texture::new(width, height);
    let motif_bit = |mx: usize, my: usize| -> bool {
        // Mirror symmetric about both axes: 6 × 6 free cells.
        let mx = if mx >= cells / 2 { cells - 1 - mx } else { mx };
        let my = if my >= cells / 2 { cells - 1 - my } else { my };
        (hash(seed, mx as u64, my as u64, 9) % 100) < 60
    };
    for y in 0..height {
        for x in 0..width {
            let mottle = contrast(
                fbm(seed, x as f64, y as f64, &[2, 4, 8, 16], width, height),
                2.5,
            );
            let mut c = lerp3(ground_b, ground_a, mottle);
            if x % 32 < 2 {
                c = lerp3(c, ink, 0.5);
            }
            // Half-drop: every other column of motifs is shifted down by half a pitch.
            let col = x / pitch;
            let yy = (y + if col % 2 == 1 { pitch / 2 } else { 0 }) % height;
            let (lx, ly) = (x % pitch, yy % pitch);
            let o = (pitch - motif_size) / 2;
            if lx >= o && ly >= o && lx < o + motif_size && ly < o + motif_size {
                let (mx, my) = ((lx - o) / cell, (ly - o) / cell);
                let (ix, iy) = ((lx - o) % cell, (ly - o) % cell);
                if motif_bit(mx, my) {
                    // Filled cell with a 1-texel light outline where a neighbour is empty.
                    let edge_l = ix == 0 && (mx == 0 || !motif_bit(mx - 1, my));
                    let edge_r = ix == cell - 1 && (mx == cells - 1 || !motif_bit(mx + 1, my));
                    let edge_t = iy == 0 && (my == 0 || !motif_bit(mx, my - 1));
                    let edge_b = iy == cell - 1 && (my == cells - 1 || !motif_bit(mx, my + 1));
                    c = if edge_l || edge_r || edge_t || edge_b {
                        [236.0, 230.0, 210.0]
                    } else {
                        ink
                    };
                }
            }
            t.set(x, y, c);
        }
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Mean |second difference| of luma along x and y: the 1-texel contrast the ML focus
    /// measure sees, in 8-bit units.
    fn mean_ml(t: &Texture) -> f64 {
        let mut s = 0.0;
        let mut n = 0.0;
        for y in 1..t.height - 1 {
            for x in 1..t.width - 1 {
                let c = 2.0 * t.luma(x, y);
                s += (c - t.luma(x - 1, y) - t.luma(x + 1, y)).abs()
                    + (c - t.luma(x, y - 1) - t.luma(x, y + 1)).abs();
                n += 1.0;
            }
        }
        s / n
    }

    #[test]
    fn textures_are_deterministic_and_have_strong_fine_contrast() {
        let a = printed_card(7, 128, 128, 64, [222.0, 220.0, 214.0]);
        assert_eq!(a, printed_card(7, 128, 128, 64, [222.0, 220.0, 214.0]));
        assert_ne!(a, printed_card(8, 128, 128, 64, [222.0, 220.0, 214.0]));
        let w = wallpaper(3, 128, 128);
        assert_eq!(w, wallpaper(3, 128, 128));
        for (name, t) in [("card", &a), ("wallpaper", &w)] {
            let ml = mean_ml(t);
            assert!(ml > 20.0, "{name}: mean ML {ml}");
            let (lo, hi) = t
                .rgb
                .iter()
                .fold((255u8, 0u8), |(l, h), &v| (l.min(v), h.max(v)));
            assert!(lo < 60 && hi > 190, "{name}: range {lo}..{hi}");
        }
    }

    #[test]
    fn value_noise_is_periodic() {
        for &(x, y) in &[(0.3, 0.7), (5.5, 17.25), (63.9, 1.0)] {
            let a = value_noise(1, x, y, 8, 64, 32);
            let b = value_noise(1, x + 64.0, y + 32.0, 8, 64, 32);
            assert!((a - b).abs() < 1e-12);
        }
    }
}
