//! URI handling for glTF buffers and images: `data:` URIs (base64) and relative file
//! references, confined to the scene's folder (no `..`, no absolute paths, no other schemes,
//! no symbolic links leading outside).

use std::path::{Component, Path, PathBuf};

/// A resolved glTF URI.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Resolved {
    /// The bytes of a `data:` URI and its MIME type (may be empty).
    Data {
        /// MIME type from the URI (e.g. `image/png`), possibly empty.
        mime: String,
        /// Decoded payload.
        bytes: Vec<u8>,
    },
    /// A file inside the scene's folder.
    File(PathBuf),
}

/// Resolves `uri` relative to `base_dir` (the folder of the glTF file). Errors are one-line
/// messages without the element name (the caller adds it).
pub fn resolve(uri: &str, base_dir: &Path) -> Result<Resolved, String> {
    if let Some(rest) = uri.strip_prefix("data:") {
        let (header, payload) = rest
            .split_once(',')
            .ok_or_else(|| "data URI without a ',' separator".to_string())?;
        let (mime, is_b64) = match header.strip_suffix(";base64") {
            Some(m) => (m, true),
            None => (header, false),
        };
        let bytes = if is_b64 {
            decode_base64(payload)?
        } else {
            percent_decode(payload)?.into_bytes()
        };
        return Ok(Resolved::Data {
            mime: mime.to_string(),
            bytes,
        });
    }
    // A scheme ("http:", "file:", "C:") is not a relative reference.
    if let Some(colon) = uri.find(':') {
        let before = &uri[..colon];
        if !before.is_empty() && !before.contains('/') {
            return Err(format!(
                "URI '{uri}' has a scheme ('{before}:'); only relative paths inside the scene's folder and data: URIs are allowed"
            ));
        }
    }
    let decoded = percent_decode(uri)?;
    if decoded.starts_with('/') || decoded.starts_with('\\') {
        return Err(format!(
            "URI '{uri}' is an absolute path; only paths inside the scene's folder are allowed"
        ));
    }
    let rel = Path::new(&decoded);
    for c in rel.components() {
        match c {
            Component::Normal(_) | Component::CurDir => {}
            Component::ParentDir => {
                return Err(format!(
                    "URI '{uri}' leaves the scene's folder ('..' is not allowed)"
                ));
            }
            Component::RootDir | Component::Prefix(_) => {
                return Err(format!(
                    "URI '{uri}' is an absolute path; only paths inside the scene's folder are allowed"
                ));
            }
        }
    }
    if decoded.contains('\\') {
        return Err(format!(
            "URI '{uri}' contains a backslash; use '/' as the separator"
        ));
    }
    let path = base_dir.join(rel);
    // Symbolic links may still point elsewhere: compare canonical paths when the file exists.
    if let (Ok(real), Ok(real_base)) = (path.canonicalize(), base_dir.canonicalize())
        && !real.starts_with(&real_base)
    {
        return Err(format!(
            "URI '{uri}' resolves to {} outside the scene's folder",
            real.display()
        ));
    }
    Ok(Resolved::File(path))
}

/// Decodes `%XX` escapes (RFC 3986).
pub fn percent_decode(s: &str) -> Result<String, String> {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%' {
            let hex = b
                .get(i + 1..i + 3)
                .and_then(|h| std::str::from_utf8(h).ok());
            let v = hex
                .and_then(|h| u8::from_str_radix(h, 16).ok())
                .ok_or_else(|| format!("bad percent escape in URI '{s}'"))?;
            out.push(v);
            i += 3;
        } else {
            out.push(b[i]);
            i += 1;
        }
    }
    String::from_utf8(out).map_err(|_| format!("URI '{s}' is not UTF-8 after percent-decoding"))
}

/// Decodes standard base64 (RFC 4648, `+/`, optional `=` padding; whitespace ignored).
pub fn decode_base64(s: &str) -> Result<Vec<u8>, String> {
    let mut out = Vec::with_capacity(s.len() / 4 * 3);
    let mut acc: u32 = 0;
    let mut nbits = 0;
    let mut pad = 0;
    for (i, c) in s.bytes().enumerate() {
        let v = match c {
            b'A'..=b'Z' => c - b'A',
            b'a'..=b'z' => c - b'a' + 26,
            b'0'..=b'9' => c - b'0' + 52,
            b'+' | b'-' => 62,
            b'/' | b'_' => 63,
            b'=' => {
                pad += 1;
                continue;
            }
            b' ' | b'\n' | b'\r' | b'\t' => continue,
            _ => {
                return Err(format!(
                    "invalid base64 character {:?} at offset {i} of a data URI",
                    c as char
                ));
            }
        };
        if pad > 0 {
            return Err("base64 data continues after '=' padding".into());
        }
        acc = (acc << 6) | v as u32;
        nbits += 6;
        if nbits >= 8 {
            nbits -= 8;
            out.push((acc >> nbits) as u8);
            acc &= (1 << nbits) - 1;
        }
    }
    if nbits >= 6 {
        return Err("truncated base64 data".into());
    }
    Ok(out)
}

/// Encodes bytes as standard base64 with padding (RFC 4648).
pub fn encode_base64(bytes: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for c in bytes.chunks(3) {
        let n = (c[0] as u32) << 16
            | (*c.get(1).unwrap_or(&0) as u32) << 8
            | *c.get(2).unwrap_or(&0) as u32;
        for k in 0..4 {
            if k <= c.len() {
                out.push(A[(n >> (18 - 6 * k) & 63) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_matches_rfc4648_vectors() {
        // RFC 4648 §10 test vectors.
        for (plain, enc) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ] {
            assert_eq!(decode_base64(enc).unwrap(), plain.as_bytes(), "{enc}");
            assert_eq!(encode_base64(plain.as_bytes()), enc);
        }
        assert!(decode_base64("Zm9v!").is_err());
    }

    #[test]
    fn uris_are_confined_to_the_scene_folder() {
        let base = Path::new("/tmp/scene");
        assert_eq!(
            resolve("a%20b.bin", base).unwrap(),
            Resolved::File(base.join("a b.bin"))
        );
        assert_eq!(
            resolve("sub/./x.png", base).unwrap(),
            Resolved::File(base.join("sub/./x.png"))
        );
        for bad in [
            "../x.bin",
            "sub/../../x.bin",
            "/etc/passwd",
            "file:///etc/passwd",
            "http://example.invalid/x.bin",
            "C:/x.bin",
            "%2e%2e/x.bin",
        ] {
            assert!(resolve(bad, base).is_err(), "{bad} accepted");
        }
        match resolve("data:application/octet-stream;base64,AAEC", base).unwrap() {
            Resolved::Data { mime, bytes } => {
                assert_eq!(mime, "application/octet-stream");
                assert_eq!(bytes, vec![0, 1, 2]);
            }
            r => panic!("{r:?}"),
        }
    }
}
