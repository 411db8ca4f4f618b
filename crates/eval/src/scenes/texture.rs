//! Procedural, print-like textures (8-bit sRGB), periodic in both directions so a `REPEAT`
//! sampler continues them without a seam. Every value is a pure function of (seed, texel).

use crate::error::{EvalError, Result};
use lcdepth_io::raster::{ImageRef, PixelLayout, PngCompression, SampleSlice, encode_png};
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
        let img = ImageRef {
            width: self.width,
            height: self.height,
            layout: PixelLayout::Rgb,
            samples: SampleSlice::U8(&self.rgb),
        };
        encode_png(img, PngCompression::Best).map_err(|e| EvalError::io(path_for_errors, e))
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

/// Ink and paper of the evaluation scenes' prints (8-bit sRGB): near-black inks on white card,
/// the full contrast a print offers (linear reflectance ≈ 0.007–0.015 against ≈ 0.9).
const SCENE_INKS: [[f64; 3]; 3] = [[16.0, 16.0, 20.0], [18.0, 22.0, 58.0], [58.0, 16.0, 20.0]];

/// Kinds of print on an evaluation card; every one has its structure at 3–4 texel strokes or
/// 6–7 texel periods.
#[derive(Clone, Copy)]
enum CardPrint {
    /// Text-like lines of random 5 × 7 glyphs drawn with 3-texel strokes.
    Text,
    /// An amplitude-modulated halftone screen (dot pitch 6 or 7 texels).
    Halftone { pitch: usize },
    /// Bar codes of 3- and 4-texel bars, vertical or horizontal.
    Bars { vertical: bool },
}

/// A printed card for the evaluation scenes, where one texel is one pixel footprint at the
/// card's depth: a grid of `block × block` texel blocks (a 3-texel paper margin each) holding
/// text with 3-texel strokes, a halftone of pitch 6–7 texels (dot area 30–60 % following a
/// smooth tone) or bar codes of 3–4 texel bars, near-black ink on white `paper` (8-bit sRGB).
///
/// The scales are chosen for the paper's optics on its 2.2 µm sensor: the in-focus modulation
/// transfer is ≈ 0 below a period of ≈ 4 px (cut-off 1/(λN) at 3.6 px), and the second
/// difference of the ML focus measure, `4·A·sin²(π/P)·MTF(1/P)`, peaks at periods of 6–7 px
/// (docs/scenes.md), so every print element has its fundamental there; finer detail would add
/// nothing the measure can see, only Monte-Carlo variance in defocused frames.
pub fn scene_card(
    seed: u64,
    width: usize,
    height: usize,
    block: usize,
    paper: [f64; 3],
) -> Texture {
    let mut t = Texture::new(width, height);
    let margin = 3;
    for y in 0..height {
        for x in 0..width {
            let (bx, by) = (x / block, y / block);
            let (lx, ly) = (x % block, y % block);
            let hb = hash(seed, bx as u64, by as u64, 1);
            let kind = match hb % 4 {
                0 => CardPrint::Text,
                1 => CardPrint::Halftone {
                    pitch: [6, 7][(hb >> 8) as usize % 2],
                },
                2 => CardPrint::Bars { vertical: true },
                _ => CardPrint::Bars { vertical: false },
            };
            let ink = SCENE_INKS[(hb >> 16) as usize % SCENE_INKS.len()];
            let inside = lx >= margin && ly >= margin && lx < block - margin && ly < block - margin;
            let on = inside
                && match kind {
                    CardPrint::Text => {
                        // 5 × 7 glyphs of 3-texel cells, 1 cell apart, lines 1 cell apart.
                        let scale = 3;
                        let (cw, ch) = (6 * scale, 8 * scale);
                        let (ux, uy) = (lx - margin, ly - margin);
                        let (col, line) = (ux / cw, uy / ch);
                        let (gx, gy) = ((ux % cw) / scale, (uy % ch) / scale);
                        let glyph = hash(seed, (bx * 64 + col) as u64, (by * 64 + line) as u64, 2);
                        !glyph.is_multiple_of(7)
                            && gx < 5
                            && gy < 7
                            && glyph_bit(seed, glyph, gx, gy)
                    }
                    CardPrint::Halftone { pitch } => {
                        // Tone at the dot's cell centre, so every dot is whole.
                        let (cx0, cy0) = (x - lx % pitch, y - ly % pitch);
                        let h = 0.5 * pitch as f64;
                        let tone = fbm(
                            seed ^ 0x33,
                            cx0 as f64 + h,
                            cy0 as f64 + h,
                            &[16, 32],
                            width,
                            height,
                        );
                        let area = 0.3 + 0.3 * contrast(tone, 2.5);
                        let r2 = area * (pitch * pitch) as f64 / std::f64::consts::PI;
                        let (dx, dy) =
                            ((lx % pitch) as f64 + 0.5 - h, (ly % pitch) as f64 + 0.5 - h);
                        dx * dx + dy * dy < r2
                    }
                    CardPrint::Bars { vertical } => {
                        let along = if vertical { lx } else { ly };
                        let mut edge = margin;
                        let mut k = 0u64;
                        let mut dark = false;
                        while edge <= along {
                            edge += 3 + (hash(seed, hb, k, 3) % 2) as usize;
                            dark = !dark;
                            k += 1;
                        }
                        dark
                    }
                };
            t.set(x, y, if on { ink } else { paper });
        }
    }
    t
}

/// A wallpaper tile for the tilted wall: a half-drop lattice of mirror-symmetric motifs printed
/// as an anisotropic halftone screen (dot pitch `pitch_u` texels along the wall × `pitch_v`
/// texels vertically), dark ink on a cream ground. The lattice cell is 8 × 8 screen cells; its
/// motif (6 × 6 screen cells, mirror symmetric) carries a dense screen (dot area 60 %), the
/// ground a light one (35 %). Periodic in `width × height` (width a multiple of
/// `16·pitch_u`, height of `8·pitch_v`).
///
/// The wall is seen at 1 → 2 texels per pixel along it (left → right edge of the image) and
/// 1 → 1.4 vertically, so the screen's periods land at 10 → 5 px and 8 → 5.6 px on the
/// sensor: inside the band where the ML measure's response is largest at 2.2 µm
/// (docs/scenes.md).
pub fn wallpaper(
    seed: u64,
    width: usize,
    height: usize,
    pitch_u: usize,
    pitch_v: usize,
) -> Texture {
    let ground = [244.0, 238.0, 218.0];
    let ink = [44.0, 18.0, 30.0];
    // Motif lattice: 8 screen cells along each axis, half-drop every other column.
    let cells = 6usize;
    let motif_bit = |mx: usize, my: usize| -> bool {
        let mx = if mx >= cells / 2 { cells - 1 - mx } else { mx };
        let my = if my >= cells / 2 { cells - 1 - my } else { my };
        (hash(seed, mx as u64, my as u64, 9) % 100) < 60
    };
    let mut t = Texture::new(width, height);
    for y in 0..height {
        for x in 0..width {
            let (sx, sy) = (x / pitch_u, y / pitch_v);
            // Screen-cell coordinates of this dot and its tone.
            let col = sx / 8;
            let syy = (sy + if col % 2 == 1 { 4 } else { 0 }) % (height / pitch_v);
            let (lu, lv) = (sx % 8, syy % 8);
            let motif = (1..7).contains(&lu) && (1..7).contains(&lv) && motif_bit(lu - 1, lv - 1);
            let area = if motif { 0.6 } else { 0.35 };
            let (fu, fv) = (
                ((x % pitch_u) as f64 + 0.5) / pitch_u as f64 - 0.5,
                ((y % pitch_v) as f64 + 0.5) / pitch_v as f64 - 0.5,
            );
            let dot = fu * fu + fv * fv < area / std::f64::consts::PI;
            t.set(x, y, if dot { ink } else { ground });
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
        let w = wallpaper(3, 160, 128, 10, 8);
        assert_eq!(w, wallpaper(3, 160, 128, 10, 8));
        assert_ne!(w, wallpaper(4, 160, 128, 10, 8));
        let c = scene_card(7, 128, 128, 64, [246.0, 244.0, 238.0]);
        assert_eq!(c, scene_card(7, 128, 128, 64, [246.0, 244.0, 238.0]));
        assert_ne!(c, scene_card(8, 128, 128, 64, [246.0, 244.0, 238.0]));
        for (name, t) in [("card", &a), ("wallpaper", &w), ("scene card", &c)] {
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
