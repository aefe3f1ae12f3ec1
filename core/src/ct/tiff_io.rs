//! TIFF stacks: a folder of 2D slices sorted by their number, or one multi-page TIFF.
//!
//! Reading accepts 8- and 16-bit unsigned greyscale and 32-bit float greyscale (uncompressed,
//! LZW or Deflate). Every slice must have the size and sample type of the first; a gap in the
//! slice numbers is an error naming the files on both sides. Writing produces one
//! uncompressed greyscale TIFF per slice, each written atomically.

use super::volume::{check_voxel_size, Volume, Voxel, VoxelData};
use crate::error::{Error, Result};
use crate::io::atomic_write;
use rayon::prelude::*;
use std::io::{Read, Seek, Write};
use std::path::{Path, PathBuf};
use tiff::decoder::{Decoder, DecodingResult};
use tiff::encoder::{colortype, TiffEncoder};
use tiff::ColorType;

/// One decoded page.
struct Page {
    width: usize,
    height: usize,
    samples: Samples,
}

enum Samples {
    U8(Vec<u8>),
    U16(Vec<u16>),
    F32(Vec<f32>),
}

impl Samples {
    fn type_name(&self) -> &'static str {
        match self {
            Samples::U8(_) => "8-bit",
            Samples::U16(_) => "16-bit",
            Samples::F32(_) => "32-bit float",
        }
    }
}

fn tiff_error(path: &Path, page: usize, e: tiff::TiffError) -> Error {
    Error::mesh(path, None, format!("TIFF page {page}: {e}"))
}

/// Decode the current page of `dec`.
fn decode_page<R: Read + Seek>(dec: &mut Decoder<R>, path: &Path, page: usize) -> Result<Page> {
    let (w, h) = dec.dimensions().map_err(|e| tiff_error(path, page, e))?;
    let ct = dec.colortype().map_err(|e| tiff_error(path, page, e))?;
    if !matches!(
        ct,
        ColorType::Gray(8) | ColorType::Gray(16) | ColorType::Gray(32)
    ) {
        return Err(Error::mesh(
            path,
            None,
            format!(
                "TIFF page {page}: colour type {ct:?}: expected one-channel 8- or 16-bit greyscale \
                 (or 32-bit float)"
            ),
        ));
    }
    let img = dec.read_image().map_err(|e| tiff_error(path, page, e))?;
    let samples = match img {
        DecodingResult::U8(v) => Samples::U8(v),
        DecodingResult::U16(v) => Samples::U16(v),
        DecodingResult::F32(v) => Samples::F32(v),
        _ => {
            return Err(Error::mesh(
                path,
                None,
                format!(
                "TIFF page {page}: sample format {ct:?} is not unsigned 8/16-bit or 32-bit float"
            ),
            ))
        }
    };
    let (width, height) = (w as usize, h as usize);
    if width == 0 || height == 0 {
        return Err(Error::mesh(
            path,
            None,
            format!("TIFF page {page} is {width} x {height} pixels: expected a non-empty image"),
        ));
    }
    let n = match &samples {
        Samples::U8(v) => v.len(),
        Samples::U16(v) => v.len(),
        Samples::F32(v) => v.len(),
    };
    if n != width * height {
        return Err(Error::mesh(
            path,
            None,
            format!("TIFF page {page}: {n} samples decoded, expected {width} x {height}"),
        ));
    }
    Ok(Page {
        width,
        height,
        samples,
    })
}

fn open_decoder(path: &Path) -> Result<Decoder<std::io::BufReader<std::fs::File>>> {
    let f = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    Decoder::new(std::io::BufReader::new(f)).map_err(|e| tiff_error(path, 0, e))
}

/// Read a TIFF stack: `path` is a folder of slices or one multi-page TIFF file.
/// `voxel_size` is the voxel edge along x, y, z \[m\] (TIFF files do not carry it reliably).
pub fn read_tiff_stack(path: &Path, voxel_size: [f64; 3]) -> Result<VoxelData> {
    if path.is_dir() {
        read_tiff_folder(path, voxel_size)
    } else {
        read_tiff_multipage(path, voxel_size)
    }
}

/// The number in a slice name: the last run of digits in the file stem.
fn slice_number(path: &Path) -> Option<u128> {
    let stem = path.file_stem()?.to_string_lossy().into_owned();
    let bytes = stem.as_bytes();
    let end = bytes.iter().rposition(|b| b.is_ascii_digit())? + 1;
    let start = bytes[..end]
        .iter()
        .rposition(|b| !b.is_ascii_digit())
        .map_or(0, |p| p + 1);
    stem[start..end].parse().ok()
}

fn file_name(p: &Path) -> String {
    p.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default()
}

/// The TIFF files (`.tif`, `.tiff`, any case) of `dir`, in slice order.
///
/// When every name carries a number (the last digit run of the stem, as in `scan_0042.tif`)
/// the files are sorted by it, and a repeated number or a gap is an error naming the files on
/// both sides; otherwise they are sorted by name.
pub fn list_slices(dir: &Path) -> Result<Vec<PathBuf>> {
    let rd = std::fs::read_dir(dir).map_err(|e| Error::io(dir, e))?;
    let mut files = Vec::new();
    for entry in rd {
        let entry = entry.map_err(|e| Error::io(dir, e))?;
        let p = entry.path();
        let ext = p
            .extension()
            .map(|e| e.to_string_lossy().to_ascii_lowercase())
            .unwrap_or_default();
        if (ext == "tif" || ext == "tiff") && p.is_file() {
            files.push(p);
        }
    }
    if files.is_empty() {
        return Err(Error::mesh(
            dir,
            None,
            "no TIFF slices (*.tif, *.tiff) in this folder",
        ));
    }
    let numbers: Option<Vec<u128>> = files.iter().map(|p| slice_number(p)).collect();
    let Some(numbers) = numbers else {
        log::warn!(
            "{}: not every slice name carries a number; slices are sorted by name and gaps cannot be detected",
            dir.display()
        );
        files.sort();
        return Ok(files);
    };
    let mut order: Vec<(u128, PathBuf)> = numbers.into_iter().zip(files).collect();
    order.sort();
    for w in order.windows(2) {
        let (a, pa) = &w[0];
        let (b, pb) = &w[1];
        if a == b {
            return Err(Error::mesh(
                dir,
                None,
                format!(
                    "slices {} and {} both carry number {a}: expected one file per slice",
                    file_name(pa),
                    file_name(pb)
                ),
            ));
        }
        if *b != a + 1 {
            let missing = if *b == a + 2 {
                format!("{}", a + 1)
            } else {
                format!("{} to {}", a + 1, b - 1)
            };
            return Err(Error::mesh(
                dir,
                None,
                format!(
                    "missing slice {missing}: {} (number {a}) is followed by {} (number {b})",
                    file_name(pa),
                    file_name(pb)
                ),
            ));
        }
    }
    Ok(order.into_iter().map(|(_, p)| p).collect())
}

/// Read a folder of single-page TIFF slices (see [`list_slices`] for the order);
/// `voxel_size` \[m\] along x, y, z. Slices are decoded in parallel.
pub fn read_tiff_folder(dir: &Path, voxel_size: [f64; 3]) -> Result<VoxelData> {
    check_voxel_size(dir, voxel_size)?;
    let files = list_slices(dir)?;
    let first = decode_page(&mut open_decoder(&files[0])?, &files[0], 0)?;
    let (w, h) = (first.width, first.height);
    let dims = [w, h, files.len()];
    let check = |p: &Path, page: &Page| -> Result<()> {
        if page.width != w || page.height != h {
            return Err(Error::mesh(
                p,
                None,
                format!(
                    "slice is {} x {} pixels, expected {w} x {h} like {}",
                    page.width,
                    page.height,
                    file_name(&files[0])
                ),
            ));
        }
        Ok(())
    };
    let mismatch = |p: &Path, page: &Page| -> Error {
        Error::mesh(
            p,
            None,
            format!(
                "slice is {} greyscale, expected {} like {}",
                page.samples.type_name(),
                first.samples.type_name(),
                file_name(&files[0])
            ),
        )
    };
    macro_rules! assemble {
        ($variant:ident, $t:ty) => {{
            let mut data: Vec<$t> = vec![<$t>::default(); w * h * files.len()];
            data.par_chunks_mut(w * h)
                .zip(files.par_iter())
                .try_for_each(|(chunk, p)| -> Result<()> {
                    let page = decode_page(&mut open_decoder(p)?, p, 0)?;
                    check(p, &page)?;
                    match page.samples {
                        Samples::$variant(v) => {
                            chunk.copy_from_slice(&v);
                            Ok(())
                        }
                        _ => Err(mismatch(p, &page)),
                    }
                })?;
            VoxelData::$variant(Volume::from_data(dims, voxel_size, data, dir)?)
        }};
    }
    Ok(match first.samples {
        Samples::U8(_) => assemble!(U8, u8),
        Samples::U16(_) => assemble!(U16, u16),
        Samples::F32(_) => assemble!(F32, f32),
    })
}

/// Read every page of one multi-page TIFF as the slices `z = 0, 1, ...`; `voxel_size` \[m\].
pub fn read_tiff_multipage(path: &Path, voxel_size: [f64; 3]) -> Result<VoxelData> {
    check_voxel_size(path, voxel_size)?;
    let mut dec = open_decoder(path)?;
    let mut pages = vec![decode_page(&mut dec, path, 0)?];
    while dec.more_images() {
        let i = pages.len();
        dec.next_image().map_err(|e| tiff_error(path, i, e))?;
        let page = decode_page(&mut dec, path, i)?;
        if page.width != pages[0].width || page.height != pages[0].height {
            return Err(Error::mesh(
                path,
                None,
                format!(
                    "TIFF page {i} is {} x {} pixels, expected {} x {} like page 0",
                    page.width, page.height, pages[0].width, pages[0].height
                ),
            ));
        }
        if std::mem::discriminant(&page.samples) != std::mem::discriminant(&pages[0].samples) {
            return Err(Error::mesh(
                path,
                None,
                format!(
                    "TIFF page {i} is {} greyscale, expected {} like page 0",
                    page.samples.type_name(),
                    pages[0].samples.type_name()
                ),
            ));
        }
        pages.push(page);
    }
    let dims = [pages[0].width, pages[0].height, pages.len()];
    macro_rules! concat {
        ($variant:ident) => {{
            let mut data = Vec::with_capacity(dims[0] * dims[1] * dims[2]);
            for p in pages {
                if let Samples::$variant(v) = p.samples {
                    data.extend_from_slice(&v);
                }
            }
            VoxelData::$variant(Volume::from_data(dims, voxel_size, data, path)?)
        }};
    }
    Ok(match pages[0].samples {
        Samples::U8(_) => concat!(U8),
        Samples::U16(_) => concat!(U16),
        Samples::F32(_) => concat!(F32),
    })
}

/// A sample type that can be written as a greyscale TIFF page.
pub trait TiffSample: Voxel {
    /// Append one `width x height` page to `enc`.
    fn write_page<W: Write + Seek>(
        enc: &mut TiffEncoder<W>,
        width: u32,
        height: u32,
        data: &[Self],
    ) -> tiff::TiffResult<()>;
}

impl TiffSample for u8 {
    fn write_page<W: Write + Seek>(
        enc: &mut TiffEncoder<W>,
        width: u32,
        height: u32,
        data: &[u8],
    ) -> tiff::TiffResult<()> {
        enc.write_image::<colortype::Gray8>(width, height, data)
    }
}

impl TiffSample for u16 {
    fn write_page<W: Write + Seek>(
        enc: &mut TiffEncoder<W>,
        width: u32,
        height: u32,
        data: &[u16],
    ) -> tiff::TiffResult<()> {
        enc.write_image::<colortype::Gray16>(width, height, data)
    }
}

impl TiffSample for f32 {
    fn write_page<W: Write + Seek>(
        enc: &mut TiffEncoder<W>,
        width: u32,
        height: u32,
        data: &[f32],
    ) -> tiff::TiffResult<()> {
        enc.write_image::<colortype::Gray32Float>(width, height, data)
    }
}

fn encode_pages<T: TiffSample>(
    width: usize,
    height: usize,
    pages: &[&[T]],
    path: &Path,
) -> Result<Vec<u8>> {
    let (w, h) = (
        u32::try_from(width)
            .map_err(|_| Error::Other(format!("{width} pixels too wide for TIFF")))?,
        u32::try_from(height)
            .map_err(|_| Error::Other(format!("{height} pixels too high for TIFF")))?,
    );
    let mut buf = std::io::Cursor::new(Vec::new());
    {
        let mut enc = TiffEncoder::new(&mut buf).map_err(|e| tiff_error(path, 0, e))?;
        for (i, p) in pages.iter().enumerate() {
            T::write_page(&mut enc, w, h, p).map_err(|e| tiff_error(path, i, e))?;
        }
    }
    Ok(buf.into_inner())
}

/// Write `vol` as one TIFF per slice into `dir` (created if needed), named
/// `{stem}_{z:04}.tif` (more digits when there are more than 10^4 slices).
/// Returns the paths in slice order.
pub fn write_tiff_slices<T: TiffSample>(
    vol: &Volume<T>,
    dir: &Path,
    stem: &str,
) -> Result<Vec<PathBuf>> {
    let nz = vol.dims[2];
    let digits = (nz.max(1) - 1).to_string().len().max(4);
    let paths: Vec<PathBuf> = (0..nz)
        .map(|z| dir.join(format!("{stem}_{z:0digits$}.tif")))
        .collect();
    paths.par_iter().enumerate().try_for_each(|(z, p)| {
        let bytes = encode_pages(vol.dims[0], vol.dims[1], &[vol.slice(z)], p)?;
        atomic_write(p, &bytes)
    })?;
    Ok(paths)
}

/// Write `vol` as one multi-page TIFF at `path` (page `z` = slice `z`).
pub fn write_tiff_multipage<T: TiffSample>(vol: &Volume<T>, path: &Path) -> Result<()> {
    let pages: Vec<&[T]> = (0..vol.dims[2]).map(|z| vol.slice(z)).collect();
    let bytes = encode_pages(vol.dims[0], vol.dims[1], &pages, path)?;
    atomic_write(path, &bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slice_numbers_are_the_last_digit_run() {
        assert_eq!(slice_number(Path::new("scan2_0042.tif")), Some(42));
        assert_eq!(slice_number(Path::new("a7b.tiff")), Some(7));
        assert_eq!(slice_number(Path::new("slice.tif")), None);
    }
}
