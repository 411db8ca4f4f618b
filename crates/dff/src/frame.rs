//! Frames, frame sources and the frame → focus-distance calibration.

use crate::DffError;

/// Channel layout of a frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Channels {
    /// One channel.
    Gray,
    /// Three interleaved channels R, G, B.
    Rgb,
}

impl Channels {
    /// Values per pixel.
    pub fn count(self) -> usize {
        match self {
            Self::Gray => 1,
            Self::Rgb => 3,
        }
    }
}

/// One frame, intensities in 8-bit units (0–255; 16-bit sources are scaled by 255/65535 and keep
/// their fraction).
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    /// Columns.
    pub width: usize,
    /// Rows.
    pub height: usize,
    /// Layout of `data`.
    pub channels: Channels,
    /// Row-major, channels interleaved.
    pub data: Vec<f32>,
}

/// Rec. 601 luma weights (R, G, B).
pub const LUMA_601: [f32; 3] = [0.299, 0.587, 0.114];

/// Rec. 601 luma of one RGB pixel, 8-bit units (the one formula of [`Frame::gray_into`]).
#[inline(always)]
pub fn luma(p: [f32; 3]) -> f32 {
    LUMA_601[0] * p[0] + LUMA_601[1] * p[1] + LUMA_601[2] * p[2]
}

/// [`luma`] of an 8-bit RGB pixel (the same value as of its f32 samples).
#[inline(always)]
pub fn luma_u8(p: [u8; 3]) -> f32 {
    luma(p.map(f32::from))
}

impl Frame {
    /// A gray frame from 8-bit values.
    pub fn from_gray_u8(width: usize, height: usize, data: &[u8]) -> Self {
        assert_eq!(data.len(), width * height, "gray frame size");
        Self {
            width,
            height,
            channels: Channels::Gray,
            data: data.iter().map(|&v| v as f32).collect(),
        }
    }

    /// An RGB frame from interleaved 8-bit values.
    pub fn from_rgb_u8(width: usize, height: usize, data: &[u8]) -> Self {
        assert_eq!(data.len(), 3 * width * height, "RGB frame size");
        Self {
            width,
            height,
            channels: Channels::Rgb,
            data: data.iter().map(|&v| v as f32).collect(),
        }
    }

    /// A frame from 16-bit samples (gray, or RGB interleaved), scaled to 8-bit units by
    /// 255/65535 as 16-bit files are read.
    pub fn from_u16(width: usize, height: usize, channels: Channels, data: &[u16]) -> Self {
        assert_eq!(
            data.len(),
            channels.count() * width * height,
            "16-bit frame size"
        );
        const S16: f32 = 255.0 / 65535.0;
        Self {
            width,
            height,
            channels,
            data: data.iter().map(|&v| v as f32 * S16).collect(),
        }
    }

    /// Writes the gray plane (Rec. 601 luma for RGB), 8-bit units.
    pub fn gray_into(&self, out: &mut Vec<f32>) {
        out.clear();
        match self.channels {
            Channels::Gray => out.extend_from_slice(&self.data),
            Channels::Rgb => {
                out.extend(self.data.chunks_exact(3).map(|p| luma([p[0], p[1], p[2]])))
            }
        }
    }

    /// Converts to `channels` (gray → RGB replicates, RGB → gray takes the luma).
    pub fn to_channels(self, channels: Channels) -> Self {
        if self.channels == channels {
            return self;
        }
        let data = match channels {
            Channels::Gray => {
                let mut g = Vec::new();
                self.gray_into(&mut g);
                g
            }
            Channels::Rgb => self.data.iter().flat_map(|&v| [v, v, v]).collect(),
        };
        Self {
            width: self.width,
            height: self.height,
            channels,
            data,
        }
    }
}

/// A focal stack the solver reads frame by frame (so that the whole stack need not be in memory).
pub trait FrameSource: Sync {
    /// Number of frames K.
    fn len(&self) -> usize;
    /// True if there are no frames.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Size (width, height) every frame must have.
    fn size(&self) -> (usize, usize);
    /// Channel layout of the stack (the all-in-focus image gets this layout).
    fn channels(&self) -> Channels;
    /// Loads frame `index`.
    fn load(&self, index: usize) -> Result<Frame, DffError>;
    /// Loads frame `index` into `frame`, reusing its buffer where the source can.
    fn load_into(&self, index: usize, frame: &mut Frame) -> Result<(), DffError> {
        *frame = self.load(index)?;
        Ok(())
    }
    /// Loads frame `index` as 8-bit gray samples into `bytes` and returns its size (width,
    /// height), if the source holds it so (an 8-bit gray file, or a gray frame of integers in
    /// 0..=255); `Ok(None)` otherwise, and then [`FrameSource::load_into`] gives the frame. The
    /// samples are those of `load_into` (same values, as bytes). The default has no 8-bit form.
    fn load_gray_u8_into(
        &self,
        index: usize,
        bytes: &mut Vec<u8>,
    ) -> Result<Option<(usize, usize)>, DffError> {
        let _ = (index, bytes);
        Ok(None)
    }
    /// Loads frame `index` as 8-bit samples (gray, or RGB interleaved) into `bytes` and returns
    /// its size and layout, if the source holds it so; `Ok(None)` otherwise. The samples are
    /// those of [`FrameSource::load_into`] as bytes. The default gives the gray frames of
    /// [`FrameSource::load_gray_u8_into`].
    fn load_u8_into(
        &self,
        index: usize,
        bytes: &mut Vec<u8>,
    ) -> Result<Option<(usize, usize, Channels)>, DffError> {
        Ok(self
            .load_gray_u8_into(index, bytes)?
            .map(|(w, h)| (w, h, Channels::Gray)))
    }
    /// A name for frame `index` in error messages (e.g. its file).
    fn describe(&self, index: usize) -> String {
        format!("frame {index}")
    }
}

/// Frames held in memory.
#[derive(Debug, Clone)]
pub struct MemoryStack {
    /// The frames.
    pub frames: Vec<Frame>,
}

impl FrameSource for MemoryStack {
    fn len(&self) -> usize {
        self.frames.len()
    }
    fn size(&self) -> (usize, usize) {
        self.frames.first().map_or((0, 0), |f| (f.width, f.height))
    }
    fn channels(&self) -> Channels {
        if self.frames.iter().any(|f| f.channels == Channels::Rgb) {
            Channels::Rgb
        } else {
            Channels::Gray
        }
    }
    fn load(&self, index: usize) -> Result<Frame, DffError> {
        Ok(self.frames[index].clone())
    }
    fn load_gray_u8_into(
        &self,
        index: usize,
        bytes: &mut Vec<u8>,
    ) -> Result<Option<(usize, usize)>, DffError> {
        let f = &self.frames[index];
        let exact = f.channels == Channels::Gray && samples_u8(&f.data, bytes);
        Ok(exact.then_some((f.width, f.height)))
    }
}

/// Writes `data` as bytes into `out` and returns true if every sample is an integer in
/// 0..=255 (as decoded from 8-bit files); otherwise the content of `out` is meaningless.
pub fn samples_u8(data: &[f32], out: &mut Vec<u8>) -> bool {
    // Adding 2^23 moves an integer v in [0, 255] into the low mantissa bits; fractions round
    // away (caught by the round trip) and NaN fails the range test. Plain float and bit
    // operations, so that the loop vectorises.
    const SHIFT: f32 = 8_388_608.0;
    out.resize(data.len(), 0);
    let mut exact = true;
    for (b, &v) in out.iter_mut().zip(data) {
        let t = v + SHIFT;
        *b = t.to_bits() as u8;
        exact &= (0.0..=255.0).contains(&v) & (t - SHIFT == v);
    }
    exact
}

/// The distance (m) each frame is focused at, and conversions between frame index, focus
/// vergence (1/distance, dioptres) and depth.
///
/// A fractional frame index t between frames i and i+1 maps to a depth by linear interpolation
/// of the vergence (blur is linear in dioptres of defocus), `z = 1 / lerp(1/z_i, 1/z_{i+1})`.
///
/// With a rolling shutter every row of a frame is exposed at its own time and so has its own
/// focus distance: [`FocusCalibration::with_rows`] adds a K × H table, and the `*_row` methods
/// map row r's frame index through row r's distances. Without it every row has its frame's.
#[derive(Debug, Clone, PartialEq)]
pub struct FocusCalibration {
    focus_distance_m: Vec<f64>,
    vergence_dpt: Vec<f64>,
    /// Rows of the per-row table (0: one focus distance per frame).
    rows: usize,
    /// Per-row vergence, row-major `[row][frame]` (dpt); empty without rows.
    row_vergence_dpt: Vec<f64>,
    /// The frame index stands in for the focus: no focus distances were given.
    relative: bool,
}

/// Checks that a distance is finite and positive.
fn check_distance(z: f64, what: &str, element: impl Fn() -> String) -> Result<(), DffError> {
    if z.is_finite() && z > 0.0 {
        return Ok(());
    }
    Err(DffError::Focus {
        what: what.to_owned(),
        message: format!(
            "{}: focus distance {z} m is not a finite positive number",
            element()
        ),
    })
}

impl FocusCalibration {
    /// Checks that every distance is finite and positive. `what` names the source in errors.
    pub fn new(focus_distance_m: Vec<f64>, what: &str) -> Result<Self, DffError> {
        for (i, &z) in focus_distance_m.iter().enumerate() {
            check_distance(z, what, || format!("frame {i}"))?;
        }
        let vergence_dpt = focus_distance_m.iter().map(|z| 1.0 / z).collect();
        Ok(Self {
            focus_distance_m,
            vergence_dpt,
            rows: 0,
            row_vergence_dpt: Vec::new(),
            relative: false,
        })
    }

    /// A stand-in for a stack without focus distances: frame i gets the vergence i + 1 dpt,
    /// evenly spaced like the frame indices, so the sub-frame index is that of evenly spaced
    /// focus steps. Depth from it is not metric ([`Self::is_relative`]).
    pub fn frame_index(frames: usize) -> Self {
        let z = (0..frames).map(|i| 1.0 / (i + 1) as f64).collect();
        Self {
            relative: true,
            ..Self::new(z, "frame index").expect("positive")
        }
    }

    /// True for [`Self::frame_index`]: only the frame index is meaningful, not the depth.
    pub fn is_relative(&self) -> bool {
        self.relative
    }

    /// Adds the focus distance of every row of every frame, `row_focus_distance_m[k][r]`
    /// (K frames of `rows` rows each; m, finite and positive): a rolling-shutter stack.
    pub fn with_rows(
        mut self,
        rows: usize,
        row_focus_distance_m: &[Vec<f64>],
        what: &str,
    ) -> Result<Self, DffError> {
        let k = self.len();
        let bad = |message: String| DffError::Focus {
            what: what.to_owned(),
            message,
        };
        if row_focus_distance_m.len() != k || rows == 0 {
            return Err(bad(format!(
                "{} frames of row focus distances for {k} frames",
                row_focus_distance_m.len()
            )));
        }
        let mut table = vec![0.0; rows * k];
        for (i, frame) in row_focus_distance_m.iter().enumerate() {
            if frame.len() != rows {
                return Err(bad(format!(
                    "frame {i}: {} row focus distances for {rows} rows",
                    frame.len()
                )));
            }
            for (r, &z) in frame.iter().enumerate() {
                check_distance(z, what, || format!("frame {i}, row {r}"))?;
                table[r * k + i] = 1.0 / z;
            }
        }
        self.rows = rows;
        self.row_vergence_dpt = table;
        Ok(self)
    }

    /// Rows of the per-row table (`None`: one focus distance per frame for every row).
    pub fn rows(&self) -> Option<usize> {
        (self.rows > 0).then_some(self.rows)
    }

    /// Number of frames.
    pub fn len(&self) -> usize {
        self.focus_distance_m.len()
    }

    /// True if empty.
    pub fn is_empty(&self) -> bool {
        self.focus_distance_m.is_empty()
    }

    /// Focus distance of each frame (m).
    pub fn focus_distance_m(&self) -> &[f64] {
        &self.focus_distance_m
    }

    /// Focus vergence of each frame (1/m = dioptres).
    pub fn vergence_dpt(&self) -> &[f64] {
        &self.vergence_dpt
    }

    /// Focus vergence of each frame at image row `row` (dpt): the row's own with a per-row
    /// table, the frame's otherwise.
    pub fn row_vergence_dpt(&self, row: usize) -> &[f64] {
        if self.rows == 0 {
            return &self.vergence_dpt;
        }
        let k = self.len();
        &self.row_vergence_dpt[row * k..(row + 1) * k]
    }

    /// Vergence (dpt) at a fractional frame index, clamped to the stack.
    pub fn vergence_at(&self, t: f64) -> f64 {
        vergence_at(&self.vergence_dpt, t)
    }

    /// Depth (m) at a fractional frame index.
    pub fn depth_at(&self, t: f64) -> f64 {
        1.0 / self.vergence_at(t)
    }

    /// Depth (m) at a fractional frame index of image row `row`.
    pub fn depth_at_row(&self, row: usize, t: f64) -> f64 {
        1.0 / vergence_at(self.row_vergence_dpt(row), t)
    }

    /// Fractional frame index of vergence `v` (dpt), searched between frames `lo` and `hi`
    /// (adjacent to each other or equal). Outside the pair it is clamped.
    pub fn index_between(&self, v: f64, lo: usize, hi: usize) -> f64 {
        index_between(&self.vergence_dpt, v, lo, hi)
    }

    /// [`Self::index_between`] on image row `row`'s vergences.
    pub fn index_between_row(&self, row: usize, v: f64, lo: usize, hi: usize) -> f64 {
        index_between(self.row_vergence_dpt(row), v, lo, hi)
    }
}

/// Vergence at fractional index `t` of `verg`, linearly interpolated, clamped to the ends.
fn vergence_at(verg: &[f64], t: f64) -> f64 {
    let k = verg.len();
    let t = t.clamp(0.0, (k - 1) as f64);
    // t ≥ 0 (or NaN, which casts to 0): the cast truncates, which is the floor here.
    let i = (t as usize).min(k - 1);
    if i + 1 >= k {
        return verg[k - 1];
    }
    let f = t - i as f64;
    verg[i] * (1.0 - f) + verg[i + 1] * f
}

/// Fractional index of vergence `v` between entries `lo` and `hi` of `verg`, clamped.
fn index_between(verg: &[f64], v: f64, lo: usize, hi: usize) -> f64 {
    let (a, b) = (verg[lo], verg[hi]);
    if lo == hi || a == b {
        return lo as f64;
    }
    let f = ((v - a) / (b - a)).clamp(0.0, 1.0);
    lo as f64 + f * (hi as f64 - lo as f64)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn a_row_table_maps_each_row_through_its_own_distances() {
        let global = FocusCalibration::new(vec![0.1, 0.2, 0.4], "t").unwrap();
        assert_eq!(global.rows(), None);
        assert_eq!(global.row_vergence_dpt(7), global.vergence_dpt());
        let rows = vec![vec![0.1, 0.11], vec![0.2, 0.25], vec![0.4, 0.5]];
        let cal = global.clone().with_rows(2, &rows, "t").unwrap();
        assert_eq!(cal.rows(), Some(2));
        assert_eq!(
            cal.row_vergence_dpt(1),
            &[1.0 / 0.11, 1.0 / 0.25, 1.0 / 0.5]
        );
        // Halfway between frames 0 and 1 of row 1: vergence (1/0.11 + 1/0.25)/2.
        let want = 2.0 / (1.0 / 0.11 + 1.0 / 0.25);
        assert!((cal.depth_at_row(1, 0.5) - want).abs() < 1e-15);
        assert_eq!(cal.depth_at_row(0, 1.5), global.depth_at(1.5));
        let v = 1.0 / 0.25;
        assert!((cal.index_between_row(1, v, 1, 2) - 1.0).abs() < 1e-15);
        let e = global
            .clone()
            .with_rows(3, &rows, "t")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("frame 0: 2 row focus distances for 3 rows"),
            "{e}"
        );
        let bad = vec![vec![0.1, 0.11], vec![0.2, -1.0], vec![0.4, 0.5]];
        let e = global.with_rows(2, &bad, "t").unwrap_err().to_string();
        assert!(e.contains("frame 1, row 1"), "{e}");
    }
}
