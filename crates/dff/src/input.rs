//! Reading stacks from disk: a folder of same-sized PNG/JPEG frames sorted by name plus a list of
//! focus distances, or a stack folder with a `stack.json` (as written by `lcdepth render`).
//!
//! Frames are decoded one at a time when the solver asks for them; opening a stack reads only
//! the image headers, so that size mismatches are reported before any work is done.

use crate::DffError;
use crate::frame::{Channels, FocusCalibration, Frame, FrameSource};
use image::{ColorType, DynamicImage, ImageDecoder, ImageReader};
use std::path::{Component, Path, PathBuf};

/// A stack of image files, decoded on demand.
#[derive(Debug, Clone)]
pub struct ImageFolder {
    files: Vec<PathBuf>,
    width: usize,
    height: usize,
    channels: Channels,
}

fn is_frame_file(p: &Path) -> bool {
    p.extension()
        .and_then(|e| e.to_str())
        .map(|e| matches!(e.to_ascii_lowercase().as_str(), "png" | "jpg" | "jpeg"))
        .unwrap_or(false)
}

fn header(path: &Path) -> Result<(usize, usize, ColorType), DffError> {
    let reader = ImageReader::open(path)
        .map_err(|e| DffError::image(path, e))?
        .with_guessed_format()
        .map_err(|e| DffError::image(path, e))?;
    let decoder = reader
        .into_decoder()
        .map_err(|e| DffError::image(path, e))?;
    let (w, h) = decoder.dimensions();
    Ok((w as usize, h as usize, decoder.color_type()))
}

impl ImageFolder {
    /// All `*.png`, `*.jpg`, `*.jpeg` files directly in `dir`, sorted by file name.
    pub fn from_dir(dir: &Path) -> Result<Self, DffError> {
        let rd = std::fs::read_dir(dir).map_err(|e| DffError::io(dir, e))?;
        let mut files = Vec::new();
        for entry in rd {
            let entry = entry.map_err(|e| DffError::io(dir, e))?;
            let p = entry.path();
            if p.is_file() && is_frame_file(&p) {
                files.push(p);
            }
        }
        files.sort_by(|a, b| a.file_name().cmp(&b.file_name()));
        Self::from_files(files, &dir.display().to_string())
    }

    /// The given files, in this order. `what` names the stack in errors.
    pub fn from_files(files: Vec<PathBuf>, what: &str) -> Result<Self, DffError> {
        if files.len() < 3 {
            return Err(DffError::TooFewFrames {
                what: what.to_owned(),
                count: files.len(),
                min: 3,
            });
        }
        let (width, height, c0) = header(&files[0])?;
        let mut color = c0.has_color();
        for (i, f) in files.iter().enumerate().skip(1) {
            let (w, h, c) = header(f)?;
            if (w, h) != (width, height) {
                return Err(DffError::FrameSize {
                    what: f.display().to_string(),
                    index: i,
                    width: w,
                    height: h,
                    expected_width: width,
                    expected_height: height,
                });
            }
            color |= c.has_color();
        }
        if width == 0 || height == 0 {
            return Err(DffError::image(&files[0], "empty image"));
        }
        Ok(Self {
            files,
            width,
            height,
            channels: if color { Channels::Rgb } else { Channels::Gray },
        })
    }

    /// The frame files in frame order.
    pub fn files(&self) -> &[PathBuf] {
        &self.files
    }
}

/// Decodes an image file into a [`Frame`] (8-bit units; 16-bit scaled by 255/65535; alpha
/// dropped).
pub fn load_frame(path: &Path) -> Result<Frame, DffError> {
    let img = ImageReader::open(path)
        .map_err(|e| DffError::image(path, e))?
        .with_guessed_format()
        .map_err(|e| DffError::image(path, e))?
        .decode()
        .map_err(|e| DffError::image(path, e))?;
    let (w, h) = (img.width() as usize, img.height() as usize);
    const S16: f32 = 255.0 / 65535.0;
    Ok(match img {
        DynamicImage::ImageLuma8(b) => Frame::from_gray_u8(w, h, b.as_raw()),
        DynamicImage::ImageRgb8(b) => Frame::from_rgb_u8(w, h, b.as_raw()),
        DynamicImage::ImageLuma16(b) => Frame {
            width: w,
            height: h,
            channels: Channels::Gray,
            data: b.as_raw().iter().map(|&v| v as f32 * S16).collect(),
        },
        DynamicImage::ImageRgb16(b) => Frame {
            width: w,
            height: h,
            channels: Channels::Rgb,
            data: b.as_raw().iter().map(|&v| v as f32 * S16).collect(),
        },
        DynamicImage::ImageLumaA8(_) | DynamicImage::ImageLumaA16(_) => {
            let b = img.to_luma16();
            Frame {
                width: w,
                height: h,
                channels: Channels::Gray,
                data: b.as_raw().iter().map(|&v| v as f32 * S16).collect(),
            }
        }
        other => {
            let b = other.to_rgb16();
            Frame {
                width: w,
                height: h,
                channels: Channels::Rgb,
                data: b.as_raw().iter().map(|&v| v as f32 * S16).collect(),
            }
        }
    })
}

thread_local! {
    /// Decoded 8-bit samples of the last frame read on this thread (reused buffer).
    static SAMPLES_U8: std::cell::RefCell<Vec<u8>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// [`load_frame`] into `frame`, reusing its buffer: 8-bit gray and RGB files are decoded straight
/// into a per-thread byte buffer and widened into `frame.data` (no per-frame allocation); other
/// layouts go through [`load_frame`]. Gives the same frame as [`load_frame`].
pub fn load_frame_into(path: &Path, frame: &mut Frame) -> Result<(), DffError> {
    let bytes = std::fs::read(path).map_err(|e| DffError::io(path, e))?;
    let decoder = ImageReader::new(std::io::Cursor::new(bytes))
        .with_guessed_format()
        .map_err(|e| DffError::image(path, e))?
        .into_decoder()
        .map_err(|e| DffError::image(path, e))?;
    let channels = match decoder.color_type() {
        ColorType::L8 => Channels::Gray,
        ColorType::Rgb8 => Channels::Rgb,
        _ => {
            *frame = load_frame(path)?;
            return Ok(());
        }
    };
    let (w, h) = decoder.dimensions();
    SAMPLES_U8.with_borrow_mut(|buf| {
        let n = usize::try_from(decoder.total_bytes())
            .map_err(|_| DffError::image(path, "image too large"))?;
        buf.resize(n, 0);
        decoder
            .read_image(buf)
            .map_err(|e| DffError::image(path, e))?;
        frame.width = w as usize;
        frame.height = h as usize;
        frame.channels = channels;
        frame.data.clear();
        frame.data.extend(buf.iter().map(|&v| v as f32));
        Ok(())
    })
}

/// Decodes an 8-bit gray image file into `bytes` (reused) and returns its size; `Ok(None)` for
/// any other layout (nothing decoded).
pub fn load_gray_u8_into(
    path: &Path,
    bytes: &mut Vec<u8>,
) -> Result<Option<(usize, usize)>, DffError> {
    let data = std::fs::read(path).map_err(|e| DffError::io(path, e))?;
    let decoder = ImageReader::new(std::io::Cursor::new(data))
        .with_guessed_format()
        .map_err(|e| DffError::image(path, e))?
        .into_decoder()
        .map_err(|e| DffError::image(path, e))?;
    if decoder.color_type() != ColorType::L8 {
        return Ok(None);
    }
    let (w, h) = decoder.dimensions();
    let n = usize::try_from(decoder.total_bytes())
        .map_err(|_| DffError::image(path, "image too large"))?;
    bytes.resize(n, 0);
    decoder
        .read_image(bytes)
        .map_err(|e| DffError::image(path, e))?;
    Ok(Some((w as usize, h as usize)))
}

impl FrameSource for ImageFolder {
    fn len(&self) -> usize {
        self.files.len()
    }
    fn size(&self) -> (usize, usize) {
        (self.width, self.height)
    }
    fn channels(&self) -> Channels {
        self.channels
    }
    fn load(&self, index: usize) -> Result<Frame, DffError> {
        load_frame(&self.files[index])
    }
    fn load_into(&self, index: usize, frame: &mut Frame) -> Result<(), DffError> {
        load_frame_into(&self.files[index], frame)
    }
    fn load_gray_u8_into(
        &self,
        index: usize,
        bytes: &mut Vec<u8>,
    ) -> Result<Option<(usize, usize)>, DffError> {
        if self.channels != Channels::Gray {
            return Ok(None);
        }
        load_gray_u8_into(&self.files[index], bytes)
    }
    fn describe(&self, index: usize) -> String {
        self.files[index].display().to_string()
    }
}

/// Reads focus distances (m), one per line; blank lines and lines starting with `#` are skipped.
/// Every value must be a finite positive number.
pub fn read_focus_distances(path: &Path) -> Result<Vec<f64>, DffError> {
    let text = std::fs::read_to_string(path).map_err(|e| DffError::io(path, e))?;
    let mut out = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let t = line.trim();
        if t.is_empty() || t.starts_with('#') {
            continue;
        }
        let what = || format!("{}: line {}", path.display(), n + 1);
        let v: f64 = t.parse().map_err(|_| DffError::Focus {
            what: what(),
            message: format!("{t:?} is not a number (one focus distance in metres per line)"),
        })?;
        if !v.is_finite() || v <= 0.0 {
            return Err(DffError::Focus {
                what: what(),
                message: format!("focus distance {t} is not a finite positive number"),
            });
        }
        out.push(v);
    }
    Ok(out)
}

/// A stack folder: its frames and their calibration.
#[derive(Debug, Clone)]
pub struct StackInput {
    /// The frames.
    pub frames: ImageFolder,
    /// One focus distance per frame.
    pub calibration: FocusCalibration,
}

/// Checks that the focus list fits the frames and builds the calibration.
pub fn calibrate(
    frames: &ImageFolder,
    focus_distance_m: Vec<f64>,
    what: &str,
) -> Result<FocusCalibration, DffError> {
    if focus_distance_m.len() != frames.len() {
        return Err(DffError::Focus {
            what: what.to_owned(),
            message: format!(
                "{} focus distances for {} frames",
                focus_distance_m.len(),
                frames.len()
            ),
        });
    }
    FocusCalibration::new(focus_distance_m, what)
}

/// Opens a folder of frames with a focus-distance file.
pub fn open_folder(dir: &Path, focus_csv: &Path) -> Result<StackInput, DffError> {
    let frames = ImageFolder::from_dir(dir)?;
    let z = read_focus_distances(focus_csv)?;
    let calibration = calibrate(&frames, z, &focus_csv.display().to_string())?;
    Ok(StackInput {
        frames,
        calibration,
    })
}

/// Opens a stack folder described by `dir/stack.json`: reads `frames[].file` (relative to the
/// folder; paths leaving it are rejected) and `frames[].focus_distance_m`.
pub fn open_stack_json(dir: &Path) -> Result<StackInput, DffError> {
    let path = dir.join("stack.json");
    let text = std::fs::read_to_string(&path).map_err(|e| DffError::io(&path, e))?;
    let bad = |m: String| DffError::Stack {
        path: path.clone(),
        message: m,
    };
    let v: serde_json::Value = serde_json::from_str(&text).map_err(|e| bad(e.to_string()))?;
    let frames = v
        .get("frames")
        .and_then(|f| f.as_array())
        .ok_or_else(|| bad("no \"frames\" array".into()))?;
    let mut files = Vec::with_capacity(frames.len());
    let mut z = Vec::with_capacity(frames.len());
    for (i, f) in frames.iter().enumerate() {
        let file = f
            .get("file")
            .and_then(|s| s.as_str())
            .ok_or_else(|| bad(format!("frames[{i}].file: missing or not a string")))?;
        let rel = Path::new(file);
        if rel.as_os_str().is_empty()
            || !rel
                .components()
                .all(|c| matches!(c, Component::Normal(_) | Component::CurDir))
        {
            return Err(bad(format!(
                "frames[{i}].file: {file:?} must be a relative path inside the stack folder"
            )));
        }
        files.push(dir.join(rel));
        let d = f
            .get("focus_distance_m")
            .and_then(|s| s.as_f64())
            .ok_or_else(|| {
                bad(format!(
                    "frames[{i}].focus_distance_m: missing or not a number"
                ))
            })?;
        if !d.is_finite() || d <= 0.0 {
            return Err(bad(format!(
                "frames[{i}].focus_distance_m: {d} is not a finite positive number"
            )));
        }
        z.push(d);
    }
    let frames = ImageFolder::from_files(files, &path.display().to_string())?;
    let calibration = FocusCalibration::new(z, &path.display().to_string())?;
    Ok(StackInput {
        frames,
        calibration,
    })
}
