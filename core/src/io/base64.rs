//! Base64 (RFC 4648, standard alphabet) for VTU data arrays.
//!
//! The decoder works quad by quad, so it also accepts the concatenation of separately
//! padded blocks that VTK writes (header block, then data block).

const ALPHABET: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";

/// Append the base64 encoding of `bytes` to `out`.
pub fn encode_into(bytes: &[u8], out: &mut Vec<u8>) {
    out.reserve(bytes.len().div_ceil(3) * 4);
    let mut chunks = bytes.chunks_exact(3);
    for c in &mut chunks {
        let n = (u32::from(c[0]) << 16) | (u32::from(c[1]) << 8) | u32::from(c[2]);
        out.extend_from_slice(&[
            ALPHABET[(n >> 18) as usize & 63],
            ALPHABET[(n >> 12) as usize & 63],
            ALPHABET[(n >> 6) as usize & 63],
            ALPHABET[n as usize & 63],
        ]);
    }
    let r = chunks.remainder();
    match r.len() {
        1 => {
            let n = u32::from(r[0]) << 16;
            out.extend_from_slice(&[
                ALPHABET[(n >> 18) as usize & 63],
                ALPHABET[(n >> 12) as usize & 63],
                b'=',
                b'=',
            ]);
        }
        2 => {
            let n = (u32::from(r[0]) << 16) | (u32::from(r[1]) << 8);
            out.extend_from_slice(&[
                ALPHABET[(n >> 18) as usize & 63],
                ALPHABET[(n >> 12) as usize & 63],
                ALPHABET[(n >> 6) as usize & 63],
                b'=',
            ]);
        }
        _ => {}
    }
}

fn value(c: u8) -> Option<u32> {
    match c {
        b'A'..=b'Z' => Some(u32::from(c - b'A')),
        b'a'..=b'z' => Some(u32::from(c - b'a') + 26),
        b'0'..=b'9' => Some(u32::from(c - b'0') + 52),
        b'+' => Some(62),
        b'/' => Some(63),
        _ => None,
    }
}

/// Decode base64 text, ignoring whitespace. On failure returns the offset (in `text`) of
/// the offending character and a description.
pub fn decode(text: &[u8]) -> Result<Vec<u8>, (usize, String)> {
    let mut out = Vec::with_capacity(text.len() / 4 * 3);
    let mut quad = [0u8; 4];
    let mut n = 0;
    let mut quad_start = 0;
    for (i, &c) in text.iter().enumerate() {
        if c.is_ascii_whitespace() {
            continue;
        }
        if n == 0 {
            quad_start = i;
        }
        quad[n] = c;
        n += 1;
        if n < 4 {
            continue;
        }
        n = 0;
        let pads = quad.iter().rev().take_while(|&&c| c == b'=').count();
        if pads > 2 {
            return Err((quad_start, "base64 quad with more than two `=`".into()));
        }
        let mut v = 0u32;
        for (k, &q) in quad[..4 - pads].iter().enumerate() {
            match value(q) {
                Some(x) => v |= x << (18 - 6 * k),
                None => {
                    return Err((
                        quad_start + k,
                        format!(
                            "invalid base64 character `{}`",
                            char::from(q).escape_default()
                        ),
                    ))
                }
            }
        }
        out.push((v >> 16) as u8);
        if pads < 2 {
            out.push((v >> 8) as u8);
        }
        if pads < 1 {
            out.push(v as u8);
        }
    }
    if n != 0 {
        return Err((
            quad_start,
            "base64 text ends inside a 4-character group".into(),
        ));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rfc4648_vectors() {
        // Test vectors from RFC 4648 section 10.
        let cases = [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ];
        for (plain, enc) in cases {
            let mut out = Vec::new();
            encode_into(plain.as_bytes(), &mut out);
            assert_eq!(out, enc.as_bytes());
            assert_eq!(decode(enc.as_bytes()).unwrap(), plain.as_bytes());
        }
        // Concatenated padded blocks decode to the concatenated bytes.
        assert_eq!(decode(b"Zg==Zm8=\n Zm9v").unwrap(), b"ffofoo");
        assert!(decode(b"Zm9").is_err());
        assert!(decode(b"Zm!v").is_err());
    }
}
