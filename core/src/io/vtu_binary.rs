//! Binary VTU payloads: scalar types, byte-count headers, zlib blocks.

use super::vtu::Values;
use std::io::Read;

#[derive(Clone, Copy)]
pub(crate) enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    I64,
    U64,
    F32,
    F64,
}

impl Scalar {
    pub fn parse(s: &str) -> Option<Scalar> {
        Some(match s {
            "Int8" | "Char" => Scalar::I8,
            "UInt8" | "UChar" => Scalar::U8,
            "Int16" => Scalar::I16,
            "UInt16" => Scalar::U16,
            "Int32" => Scalar::I32,
            "UInt32" => Scalar::U32,
            "Int64" => Scalar::I64,
            "UInt64" => Scalar::U64,
            "Float32" => Scalar::F32,
            "Float64" => Scalar::F64,
            _ => return None,
        })
    }
    pub fn size(self) -> usize {
        match self {
            Scalar::I8 | Scalar::U8 => 1,
            Scalar::I16 | Scalar::U16 => 2,
            Scalar::I32 | Scalar::U32 | Scalar::F32 => 4,
            Scalar::I64 | Scalar::U64 | Scalar::F64 => 8,
        }
    }
    pub fn is_float(self) -> bool {
        matches!(self, Scalar::F32 | Scalar::F64)
    }
}

pub(crate) struct Header {
    pub big: bool,
    /// 4 or 8.
    pub hsize: usize,
    pub zlib: bool,
}

fn uint(b: &[u8], big: bool) -> u64 {
    let mut a = [0u8; 8];
    if big {
        a[8 - b.len()..].copy_from_slice(b);
        u64::from_be_bytes(a)
    } else {
        a[..b.len()].copy_from_slice(b);
        u64::from_le_bytes(a)
    }
}

/// Convert little/big-endian bytes of `ty` into [`Values`].
pub(crate) fn from_bytes(b: &[u8], ty: Scalar, big: bool) -> std::result::Result<Values, String> {
    let s = ty.size();
    if b.len() % s != 0 {
        return Err(format!(
            "{} bytes is not a whole number of {s}-byte values",
            b.len()
        ));
    }
    let chunks = b.chunks_exact(s);
    macro_rules! conv {
        ($t:ty) => {
            chunks.map(|c| {
                let mut a = [0u8; std::mem::size_of::<$t>()];
                a.copy_from_slice(c);
                if big {
                    <$t>::from_be_bytes(a)
                } else {
                    <$t>::from_le_bytes(a)
                }
            })
        };
    }
    Ok(match ty {
        Scalar::F64 => Values::F64(conv!(f64).collect()),
        Scalar::F32 => Values::F64(conv!(f32).map(f64::from).collect()),
        Scalar::I32 => Values::I32(conv!(i32).collect()),
        Scalar::I8 => Values::I64(conv!(i8).map(i64::from).collect()),
        Scalar::U8 => Values::I64(conv!(u8).map(i64::from).collect()),
        Scalar::I16 => Values::I64(conv!(i16).map(i64::from).collect()),
        Scalar::U16 => Values::I64(conv!(u16).map(i64::from).collect()),
        Scalar::U32 => Values::I64(conv!(u32).map(i64::from).collect()),
        Scalar::I64 => Values::I64(conv!(i64).collect()),
        Scalar::U64 => {
            let v: Vec<u64> = conv!(u64).collect();
            if let Some(x) = v.iter().find(|&&x| x > i64::MAX as u64) {
                return Err(format!("UInt64 value {x} does not fit in Int64"));
            }
            Values::I64(v.into_iter().map(|x| x as i64).collect())
        }
    })
}

/// Decode a binary block (header + payload, maybe compressed) starting at `b[0]`.
/// Returns the payload bytes and the number of bytes consumed.
pub(crate) fn unpack(b: &[u8], h: &Header) -> std::result::Result<(Vec<u8>, usize), String> {
    let hs = h.hsize;
    let need = |n: usize| -> std::result::Result<(), String> {
        if b.len() < n {
            Err(format!(
                "data truncated: expected {n} bytes, found {}",
                b.len()
            ))
        } else {
            Ok(())
        }
    };
    if !h.zlib {
        need(hs)?;
        let n = uint(&b[..hs], h.big);
        let n = usize::try_from(n).map_err(|_| format!("byte count {n} too large"))?;
        need(hs.saturating_add(n))?;
        return Ok((b[hs..hs + n].to_vec(), hs + n));
    }
    need(3 * hs)?;
    let nb = uint(&b[..hs], h.big);
    let bs = uint(&b[hs..2 * hs], h.big);
    let last = uint(&b[2 * hs..3 * hs], h.big);
    let nb = usize::try_from(nb)
        .ok()
        .filter(|&n| n <= b.len() / hs)
        .ok_or_else(|| format!("{nb} compressed blocks cannot fit in {} bytes", b.len()))?;
    let head = (3 + nb) * hs;
    need(head)?;
    let mut out = Vec::new();
    let mut pos = head;
    for k in 0..nb {
        let cs = uint(&b[(3 + k) * hs..(4 + k) * hs], h.big);
        let cs = usize::try_from(cs).map_err(|_| "compressed size too large".to_string())?;
        need(pos.saturating_add(cs))?;
        let raw = if k + 1 == nb && last != 0 { last } else { bs };
        let mut dec = flate2::read::ZlibDecoder::new(&b[pos..pos + cs]).take(raw.saturating_add(1));
        let before = out.len();
        dec.read_to_end(&mut out)
            .map_err(|e| format!("zlib block {k}: {e}"))?;
        if (out.len() - before) as u64 != raw {
            return Err(format!(
                "zlib block {k} holds {} bytes, header says {raw}",
                out.len() - before
            ));
        }
        pos += cs;
    }
    Ok((out, pos))
}
