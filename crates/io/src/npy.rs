//! NumPy `.npy` files, format version 1.0: a writer for f32, u8 and u16 arrays and a reader of
//! f32 arrays.

use crate::error::IoError;
use std::path::Path;

/// A C-order array's elements.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum NpyData<'a> {
    /// `<f4`.
    F32(&'a [f32]),
    /// `|u1`.
    U8(&'a [u8]),
    /// `<u2`.
    U16(&'a [u16]),
}

impl NpyData<'_> {
    fn len(&self) -> usize {
        match self {
            Self::F32(d) => d.len(),
            Self::U8(d) => d.len(),
            Self::U16(d) => d.len(),
        }
    }
    fn descr(&self) -> &'static str {
        match self {
            Self::F32(_) => "<f4",
            Self::U8(_) => "|u1",
            Self::U16(_) => "<u2",
        }
    }
}

/// Encodes a C-order array of `shape` as `.npy` bytes.
///
/// # Panics
/// If the product of `shape` is not the number of elements (a programming error).
pub fn encode_npy(shape: &[usize], data: NpyData<'_>) -> Vec<u8> {
    assert_eq!(
        shape.iter().product::<usize>(),
        data.len(),
        "npy shape does not match the data"
    );
    let dims: Vec<String> = shape.iter().map(|d| d.to_string()).collect();
    let shape_txt = if dims.len() == 1 {
        format!("({},)", dims[0])
    } else {
        format!("({})", dims.join(", "))
    };
    let mut header = format!(
        "{{'descr': '{}', 'fortran_order': False, 'shape': {}, }}",
        data.descr(),
        shape_txt
    );
    // magic(6) + version(2) + header length(2) + header, padded with spaces and '\n' to 64 bytes.
    let total = 10 + header.len() + 1;
    header.push_str(&" ".repeat((64 - total % 64) % 64));
    header.push('\n');
    let mut out = Vec::with_capacity(10 + header.len() + data.len() * 4);
    out.extend_from_slice(b"\x93NUMPY\x01\x00");
    out.extend_from_slice(&(header.len() as u16).to_le_bytes());
    out.extend_from_slice(header.as_bytes());
    match data {
        NpyData::F32(d) => d
            .iter()
            .for_each(|v| out.extend_from_slice(&v.to_le_bytes())),
        NpyData::U8(d) => out.extend_from_slice(d),
        NpyData::U16(d) => d
            .iter()
            .for_each(|v| out.extend_from_slice(&v.to_le_bytes())),
    }
    out
}

/// Parses a version-1.0 `.npy` of little-endian f32, returning (shape, data); `path` names
/// the file in errors.
pub fn decode_npy_f32(bytes: &[u8], path: &Path) -> Result<(Vec<usize>, Vec<f32>), IoError> {
    let bad = |m: &str| IoError::new(path, format!("not a v1.0 <f4 .npy file: {m}"));
    if bytes.len() < 10 || &bytes[..8] != b"\x93NUMPY\x01\x00" {
        return Err(bad("magic"));
    }
    let hl = u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
    let header = std::str::from_utf8(bytes.get(10..10 + hl).ok_or_else(|| bad("header"))?)
        .map_err(|_| bad("header"))?;
    if !header.contains("'descr': '<f4'") || !header.contains("'fortran_order': False") {
        return Err(bad("descr"));
    }
    let s = header.find("'shape': (").ok_or_else(|| bad("shape"))? + 10;
    let e = s + header[s..].find(')').ok_or_else(|| bad("shape"))?;
    let shape: Vec<usize> = header[s..e]
        .split(',')
        .map(str::trim)
        .filter(|t| !t.is_empty())
        .map(|t| t.parse().map_err(|_| bad("shape")))
        .collect::<Result<_, _>>()?;
    let body = &bytes[10 + hl..];
    let n: usize = shape.iter().product();
    if body.len() != 4 * n {
        return Err(bad("length"));
    }
    Ok((
        shape,
        body.chunks_exact(4)
            .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect(),
    ))
}

/// Reads and parses a version-1.0 `.npy` file of little-endian f32 (see [`decode_npy_f32`]).
pub fn read_npy_f32(path: &Path) -> Result<(Vec<usize>, Vec<f32>), IoError> {
    decode_npy_f32(&crate::fs::read_bytes(path)?, path)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_is_aligned_and_data_reads_back() {
        let data: Vec<f32> = (0..12).map(|i| i as f32 * 0.5 - 1.0).collect();
        let bytes = encode_npy(&[3, 4], NpyData::F32(&data));
        let hl = u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
        assert_eq!((10 + hl) % 64, 0);
        assert_eq!(bytes[10 + hl - 1], b'\n');
        let (shape, back) = decode_npy_f32(&bytes, Path::new("x.npy")).expect("valid npy");
        assert_eq!(shape, vec![3, 4]);
        assert_eq!(back, data);
        let u = encode_npy(&[5], NpyData::U8(&[1, 2, 3, 4, 5]));
        assert!(String::from_utf8_lossy(&u[10..]).contains("'shape': (5,)"));
        let e = decode_npy_f32(&u, Path::new("u.npy")).expect_err("not f32");
        assert_eq!(e.to_string(), "u.npy: not a v1.0 <f4 .npy file: descr");
    }
}
