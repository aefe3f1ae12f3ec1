//! Raw volumes described by a small TOML header file.
//!
//! The header (e.g. `scan.toml`) reads:
//!
//! ```toml
//! file = "scan.raw"        # the raw samples, relative to this header
//! dims = [512, 512, 400]   # voxels along x, y, z; x varies fastest in the file
//! type = "u16"             # "u8", "u16" or "f32"
//! byte_order = "little"    # "little" or "big" (optional for u8; default "little")
//! offset = 0               # optional: bytes to skip before the first sample
//! ```
//!
//! The voxel size is not part of the header: the caller gives it (from the config). The raw
//! file must hold exactly `offset + nx * ny * nz * bytes_per_sample` bytes; a shorter file is
//! reported as truncated with the byte count expected.

use super::volume::{check_voxel_size, Volume, Voxel, VoxelData};
use crate::error::{Error, Location, Result};
use crate::io::atomic_write;
use std::path::{Path, PathBuf};

/// The parsed header of a raw volume.
#[derive(Debug, Clone, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawHeader {
    /// Raw data file, relative to the header's folder (or absolute).
    pub file: PathBuf,
    /// Voxels along x, y, z.
    pub dims: [usize; 3],
    /// Sample type: `u8`, `u16` or `f32`.
    #[serde(rename = "type")]
    pub sample_type: String,
    /// `little` or `big`.
    #[serde(default = "little")]
    pub byte_order: String,
    /// Bytes to skip at the start of the raw file.
    #[serde(default)]
    pub offset: u64,
}

fn little() -> String {
    "little".into()
}

fn line_of(text: &str, byte: usize) -> usize {
    text[..byte.min(text.len())].matches('\n').count() + 1
}

/// Find the line where `key = ` is written in the header, for error messages.
fn key_line(text: &str, key: &str) -> Option<usize> {
    text.lines()
        .position(|l| {
            let l = l.trim_start();
            l.starts_with(key) && l[key.len()..].trim_start().starts_with('=')
        })
        .map(|i| i + 1)
}

/// Parse a header file's text; `path` names it in errors.
pub fn parse_raw_header(text: &str, path: &Path) -> Result<RawHeader> {
    let h: RawHeader = toml::from_str(text).map_err(|e| Error::Config {
        file: path.to_path_buf(),
        line: e.span().map(|s| line_of(text, s.start)),
        message: e.message().to_string(),
    })?;
    let bad = |key: &str, msg: String| Error::Config {
        file: path.to_path_buf(),
        line: key_line(text, key),
        message: msg,
    };
    if !matches!(h.sample_type.as_str(), "u8" | "u16" | "f32") {
        return Err(bad(
            "type",
            format!(
                "`type` = \"{}\": expected \"u8\", \"u16\" or \"f32\"",
                h.sample_type
            ),
        ));
    }
    if !matches!(h.byte_order.as_str(), "little" | "big") {
        return Err(bad(
            "byte_order",
            format!(
                "`byte_order` = \"{}\": expected \"little\" or \"big\"",
                h.byte_order
            ),
        ));
    }
    if h.dims.contains(&0) {
        return Err(bad(
            "dims",
            format!("`dims` = {:?}: every dimension must be >= 1", h.dims),
        ));
    }
    Ok(h)
}

/// Read a raw volume through its header file; `voxel_size` \[m\] along x, y, z.
pub fn read_raw(header: &Path, voxel_size: [f64; 3]) -> Result<VoxelData> {
    let text = std::fs::read_to_string(header).map_err(|e| Error::io(header, e))?;
    let h = parse_raw_header(&text, header)?;
    let raw = header
        .parent()
        .map(|d| d.join(&h.file))
        .unwrap_or_else(|| h.file.clone());
    check_voxel_size(&raw, voxel_size)?;
    let bytes = std::fs::read(&raw).map_err(|e| Error::io(&raw, e))?;
    let size = match h.sample_type.as_str() {
        "u8" => 1,
        "u16" => 2,
        _ => 4,
    };
    let n = h.dims[0]
        .checked_mul(h.dims[1])
        .and_then(|v| v.checked_mul(h.dims[2]))
        .ok_or_else(|| Error::mesh(header, None, format!("dims {:?} overflow", h.dims)))?;
    let need = (h.offset as u128) + (n as u128) * size as u128;
    let have = bytes.len() as u128;
    if have != need {
        let what = if have < need { "truncated" } else { "too long" };
        return Err(Error::mesh(
            &raw,
            Some(Location::Byte(bytes.len())),
            format!(
                "{what}: {have} bytes, expected {need} = offset {} + {} x {} x {} samples x {size} \
                 bytes ({}, per {})",
                h.offset,
                h.dims[0],
                h.dims[1],
                h.dims[2],
                h.sample_type,
                header.display()
            ),
        ));
    }
    let body = &bytes[h.offset as usize..];
    let big = h.byte_order == "big";
    Ok(match h.sample_type.as_str() {
        "u8" => VoxelData::U8(Volume::from_data(h.dims, voxel_size, body.to_vec(), &raw)?),
        "u16" => {
            let data = body
                .chunks_exact(2)
                .map(|c| {
                    let b = [c[0], c[1]];
                    if big {
                        u16::from_be_bytes(b)
                    } else {
                        u16::from_le_bytes(b)
                    }
                })
                .collect();
            VoxelData::U16(Volume::from_data(h.dims, voxel_size, data, &raw)?)
        }
        _ => {
            let data = body
                .chunks_exact(4)
                .map(|c| {
                    let b = [c[0], c[1], c[2], c[3]];
                    if big {
                        f32::from_be_bytes(b)
                    } else {
                        f32::from_le_bytes(b)
                    }
                })
                .collect();
            VoxelData::F32(Volume::from_data(h.dims, voxel_size, data, &raw)?)
        }
    })
}

/// A sample type that can be written to a raw file (little-endian).
pub trait RawSample: Voxel {
    /// Append the little-endian bytes of `self`.
    fn put_le(self, out: &mut Vec<u8>);
}

impl RawSample for u8 {
    fn put_le(self, out: &mut Vec<u8>) {
        out.push(self);
    }
}
impl RawSample for u16 {
    fn put_le(self, out: &mut Vec<u8>) {
        out.extend_from_slice(&self.to_le_bytes());
    }
}
impl RawSample for f32 {
    fn put_le(self, out: &mut Vec<u8>) {
        out.extend_from_slice(&self.to_le_bytes());
    }
}

/// Write `vol` as `{header without extension}.raw` (little-endian) plus the TOML header at
/// `header`. Returns the raw file's path.
pub fn write_raw<T: RawSample>(vol: &Volume<T>, header: &Path) -> Result<PathBuf> {
    let raw = header.with_extension("raw");
    let mut bytes = Vec::with_capacity(vol.len() * T::BYTES);
    for &v in &vol.data {
        v.put_le(&mut bytes);
    }
    atomic_write(&raw, &bytes)?;
    let h = RawHeader {
        file: PathBuf::from(raw.file_name().unwrap_or_default()),
        dims: vol.dims,
        sample_type: T::NAME.into(),
        byte_order: "little".into(),
        offset: 0,
    };
    let text = toml::to_string(&h).map_err(|e| Error::Other(format!("raw header: {e}")))?;
    atomic_write(header, text.as_bytes())?;
    Ok(raw)
}
