//! VTU reader: ascii, inline base64 binary (`UInt32` or `UInt64` headers), appended raw
//! or base64 data, optionally zlib-compressed; little or big endian.
//!
//! The XML is scanned by hand (elements, attributes, text) up to `<AppendedData>`, whose
//! payload may be raw bytes that no XML parser accepts.

use super::base64;
use super::validate::RawMesh;
use super::vtu::{DataArray, Values, VtuData, VTK_TETRA, VTK_TRIANGLE};
use super::vtu_binary::{from_bytes, unpack, Header, Scalar};
use super::xml::{find, next_tag, Ctx, Tag};
use crate::error::{Error, Result};
use std::collections::BTreeMap;
use std::path::Path;

/// Decode the text between `<DataArray ...>` and `</DataArray>`.
fn ascii_values(cx: &Ctx, at: usize, text: &[u8], ty: Scalar) -> Result<Values> {
    let s = std::str::from_utf8(text).map_err(|_| cx.err(at, "ascii DataArray is not UTF-8"))?;
    let bad = |t: &str| {
        cx.err(
            at,
            format!(
                "expected a number in ascii DataArray, found `{}`",
                super::cursor::clip(t)
            ),
        )
    };
    if ty.is_float() {
        let v: std::result::Result<Vec<f64>, _> = s
            .split_ascii_whitespace()
            .map(|t| t.parse::<f64>().map_err(|_| bad(t)))
            .collect();
        Ok(Values::F64(v?))
    } else {
        let v: std::result::Result<Vec<i64>, _> = s
            .split_ascii_whitespace()
            .map(|t| t.parse::<i64>().map_err(|_| bad(t)))
            .collect();
        let v = v?;
        if matches!(ty, Scalar::I32) {
            let w: std::result::Result<Vec<i32>, _> = v
                .iter()
                .map(|&x| {
                    i32::try_from(x)
                        .map_err(|_| cx.err(at, format!("value {x} does not fit Int32")))
                })
                .collect();
            Ok(Values::I32(w?))
        } else {
            Ok(Values::I64(v))
        }
    }
}

struct Appended {
    /// Byte offset of the first byte after `_`.
    start: usize,
    base64: bool,
    /// Decoded payload for base64 appended data, by offset (decoded lazily).
    text_end: usize,
}

/// Parse VTU bytes into [`VtuData`] plus warnings (`path` is used in messages).
pub(crate) fn parse_vtu(path: &Path, data: &[u8]) -> Result<(VtuData, Vec<String>)> {
    let cx = Ctx { path, data };
    let app_at = find(data, 0, b"<AppendedData");
    let limit = app_at.unwrap_or(data.len());
    let mut appended = None;
    if let Some(a) = app_at {
        let tag = next_tag(
            &cx,
            data.len()
                .min(find(data, a, b">").map_or(data.len(), |g| g + 1)),
            a,
        )?
        .ok_or_else(|| cx.err(a, "malformed <AppendedData> tag"))?;
        let enc = tag
            .attrs
            .get("encoding")
            .map(String::as_str)
            .unwrap_or("raw");
        let under = find(data, tag.end, b"_")
            .ok_or_else(|| cx.err(a, "<AppendedData> must start with `_`"))?;
        let b64 = match enc {
            "raw" => false,
            "base64" => true,
            e => {
                return Err(cx.err(
                    a,
                    format!("AppendedData encoding `{e}`, expected raw or base64"),
                ))
            }
        };
        let text_end = if b64 {
            find(data, under, b"<").unwrap_or(data.len())
        } else {
            data.len()
        };
        appended = Some(Appended {
            start: under + 1,
            base64: b64,
            text_end,
        });
    }
    let mut header = Header {
        big: false,
        hsize: 4,
        zlib: false,
    };
    let mut pos = 0;
    let mut saw_root = false;
    let mut section = String::new();
    let mut n_points: Option<usize> = None;
    let mut n_cells: Option<usize> = None;
    let mut pieces = 0;
    let mut points: Option<Vec<f64>> = None;
    let mut cell_arrays: BTreeMap<String, (usize, Values)> = BTreeMap::new();
    let mut point_data = Vec::new();
    let mut cell_data = Vec::new();
    // base64 appended arrays must be decoded from their own offset to the next one.
    let mut b64_offsets: Vec<usize> = Vec::new();
    let mut pending: Vec<(Tag, String)> = Vec::new();
    while let Some(tag) = next_tag(&cx, limit, pos)? {
        pos = tag.end;
        if tag.closing {
            if matches!(
                tag.name.as_str(),
                "Points" | "Cells" | "PointData" | "CellData"
            ) {
                section.clear();
            }
            continue;
        }
        match tag.name.as_str() {
            "VTKFile" => {
                saw_root = true;
                let get = |k: &str| tag.attrs.get(k).map(String::as_str);
                if get("type") != Some("UnstructuredGrid") {
                    return Err(cx.err(
                        tag.at,
                        format!(
                            "VTKFile type = {:?}, expected UnstructuredGrid",
                            get("type").unwrap_or("")
                        ),
                    ));
                }
                header.big = match get("byte_order").unwrap_or("LittleEndian") {
                    "LittleEndian" => false,
                    "BigEndian" => true,
                    o => {
                        return Err(cx.err(
                            tag.at,
                            format!("byte_order = {o}, expected LittleEndian or BigEndian"),
                        ))
                    }
                };
                header.hsize = match get("header_type").unwrap_or("UInt32") {
                    "UInt32" => 4,
                    "UInt64" => 8,
                    o => {
                        return Err(cx.err(
                            tag.at,
                            format!("header_type = {o}, expected UInt32 or UInt64"),
                        ))
                    }
                };
                header.zlib = match get("compressor") {
                    None | Some("") => false,
                    Some("vtkZLibDataCompressor") => true,
                    Some(o) => {
                        return Err(cx.err(
                            tag.at,
                            format!("compressor = {o}; only vtkZLibDataCompressor is supported"),
                        ))
                    }
                };
            }
            "Piece" => {
                pieces += 1;
                if pieces > 1 {
                    return Err(
                        cx.err(tag.at, "more than one <Piece>; expected a single-piece VTU")
                    );
                }
                let num = |k: &str| -> Result<usize> {
                    let v = tag
                        .attrs
                        .get(k)
                        .ok_or_else(|| cx.err(tag.at, format!("<Piece> has no {k}")))?;
                    v.trim().parse().map_err(|_| {
                        cx.err(
                            tag.at,
                            format!("{k} = `{v}`, expected a non-negative integer"),
                        )
                    })
                };
                n_points = Some(num("NumberOfPoints")?);
                n_cells = Some(num("NumberOfCells")?);
            }
            "Points" | "Cells" | "PointData" | "CellData" if !tag.self_closing => {
                section = tag.name.clone()
            }
            "DataArray" => {
                if section.is_empty() {
                    continue;
                }
                let fmt = tag
                    .attrs
                    .get("format")
                    .map(String::as_str)
                    .unwrap_or("ascii");
                if fmt == "appended" && appended.as_ref().is_some_and(|a| a.base64) {
                    if let Some(o) = tag.attrs.get("offset").and_then(|o| o.trim().parse().ok()) {
                        b64_offsets.push(o);
                    }
                }
                pending.push((tag, section.clone()));
                // Skip the inline payload to the closing tag.
                if let Some(last) = pending.last() {
                    if !last.0.self_closing {
                        pos = find(data, pos, b"</DataArray")
                            .filter(|&e| e <= limit)
                            .ok_or_else(|| cx.err(last.0.at, "<DataArray> without </DataArray>"))?;
                    }
                }
            }
            _ => {}
        }
    }
    if !saw_root {
        return Err(cx.err(
            0,
            "no <VTKFile> element; expected a VTK XML UnstructuredGrid",
        ));
    }
    let (np, nc) = match (n_points, n_cells) {
        (Some(p), Some(c)) => (p, c),
        _ => return Err(cx.err(limit, "no <Piece NumberOfPoints=.. NumberOfCells=..>")),
    };
    b64_offsets.sort_unstable();
    for (tag, sect) in pending {
        let name = tag.attrs.get("Name").cloned().unwrap_or_default();
        let ty_s = tag.attrs.get("type").map(String::as_str).unwrap_or("");
        let ty = Scalar::parse(ty_s).ok_or_else(|| cx.err(tag.at, format!("DataArray `{name}` has type `{ty_s}`, expected Int8..UInt64, Float32 or Float64")))?;
        let comps: usize =
            match tag.attrs.get("NumberOfComponents") {
                None => 1,
                Some(v) => v.trim().parse().ok().filter(|&c| c > 0).ok_or_else(|| {
                    cx.err(tag.at, format!("NumberOfComponents = `{v}` in `{name}`"))
                })?,
            };
        let fmt = tag
            .attrs
            .get("format")
            .map(String::as_str)
            .unwrap_or("ascii");
        let text_start = tag.end;
        // The payload is the text up to the first child element (VTK appends <InformationKey>s).
        let text_end = if tag.self_closing {
            tag.end
        } else {
            find(data, text_start, b"<").unwrap_or(text_start)
        };
        let values = match fmt {
            "ascii" => ascii_values(&cx, tag.at, &data[text_start..text_end], ty)?,
            "binary" => {
                let bytes = base64::decode(&data[text_start..text_end]).map_err(|(o, m)| {
                    cx.err(text_start + o, format!("in DataArray `{name}`: {m}"))
                })?;
                let (payload, _) = unpack(&bytes, &header)
                    .map_err(|m| cx.err(tag.at, format!("in DataArray `{name}`: {m}")))?;
                from_bytes(&payload, ty, header.big)
                    .map_err(|m| cx.err(tag.at, format!("in DataArray `{name}`: {m}")))?
            }
            "appended" => {
                let a = appended.as_ref().ok_or_else(|| {
                    cx.err(
                        tag.at,
                        format!("DataArray `{name}` is appended but there is no <AppendedData>"),
                    )
                })?;
                let off: usize = tag
                    .attrs
                    .get("offset")
                    .and_then(|o| o.trim().parse().ok())
                    .ok_or_else(|| {
                        cx.err(
                            tag.at,
                            format!("appended DataArray `{name}` has no valid offset"),
                        )
                    })?;
                let start = a.start.saturating_add(off);
                let payload = if a.base64 {
                    let end = b64_offsets
                        .iter()
                        .find(|&&o| o > off)
                        .map_or(a.text_end, |&o| a.start + o)
                        .min(a.text_end);
                    if start > end {
                        return Err(cx.err_byte(
                            start,
                            format!("offset {off} of `{name}` is past the appended data"),
                        ));
                    }
                    let bytes = base64::decode(&data[start..end]).map_err(|(o, m)| {
                        cx.err_byte(start + o, format!("in appended `{name}`: {m}"))
                    })?;
                    unpack(&bytes, &header)
                        .map_err(|m| cx.err_byte(start, format!("in appended `{name}`: {m}")))?
                        .0
                } else {
                    if start > data.len() {
                        return Err(cx.err_byte(
                            start,
                            format!("offset {off} of `{name}` is past the end of file"),
                        ));
                    }
                    unpack(&data[start..], &header)
                        .map_err(|m| cx.err_byte(start, format!("in appended `{name}`: {m}")))?
                        .0
                };
                from_bytes(&payload, ty, header.big)
                    .map_err(|m| cx.err_byte(start, format!("in appended `{name}`: {m}")))?
            }
            f => {
                return Err(cx.err(
                    tag.at,
                    format!(
                        "DataArray `{name}` has format `{f}`, expected ascii, binary or appended"
                    ),
                ))
            }
        };
        let n_expected = match sect.as_str() {
            "Points" => np,
            "PointData" => np,
            "CellData" => nc,
            _ => usize::MAX,
        };
        if n_expected != usize::MAX && values.len() != comps.saturating_mul(n_expected) {
            return Err(cx.err(
                tag.at,
                format!(
                    "DataArray `{name}` has {} values, expected {comps} x {n_expected}",
                    values.len()
                ),
            ));
        }
        let arr = DataArray {
            name: name.clone(),
            components: comps,
            values,
        };
        match sect.as_str() {
            "Points" => {
                if comps != 3 {
                    return Err(cx.err(
                        tag.at,
                        format!("Points have {comps} components, expected 3"),
                    ));
                }
                points = Some(
                    (0..arr.values.len())
                        .map(|i| arr.values.get_f64(i))
                        .collect(),
                );
            }
            "Cells" => {
                cell_arrays.insert(name, (tag.at, arr.values));
            }
            "PointData" => point_data.push(arr),
            _ => cell_data.push(arr),
        }
    }
    let points = points.ok_or_else(|| cx.err(limit, "no <Points> DataArray"))?;
    if let Some(i) = points.iter().position(|c| !c.is_finite()) {
        return Err(cx.err(
            0,
            format!("point {} has a non-finite coordinate {}", i / 3, points[i]),
        ));
    }
    let points: Vec<[f64; 3]> = points.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();
    let mut out = VtuData {
        points,
        ..Default::default()
    };
    let mut warnings = Vec::new();
    let keep = cells(&cx, &cell_arrays, np, nc, &mut out, &mut warnings)?;
    for a in &mut cell_data {
        a.values = reorder(&a.values, a.components, &keep);
    }
    out.point_data = point_data;
    out.cell_data = cell_data;
    Ok((out, warnings))
}

fn get_ints(
    cx: &Ctx,
    arrays: &BTreeMap<String, (usize, Values)>,
    name: &str,
    limit: usize,
) -> Result<(usize, Vec<i64>)> {
    let (at, v) = arrays
        .get(name)
        .ok_or_else(|| cx.err(limit, format!("<Cells> has no `{name}` DataArray")))?;
    let v = match v {
        Values::I64(v) => v.clone(),
        Values::I32(v) => v.iter().map(|&x| i64::from(x)).collect(),
        Values::F64(_) => return Err(cx.err(*at, format!("`{name}` must be an integer array"))),
    };
    Ok((*at, v))
}

/// Build tets and triangles; returns the original cell index of each kept cell (tets
/// first, then triangles).
fn cells(
    cx: &Ctx,
    arrays: &BTreeMap<String, (usize, Values)>,
    np: usize,
    nc: usize,
    out: &mut VtuData,
    warnings: &mut Vec<String>,
) -> Result<Vec<usize>> {
    let l = cx.data.len();
    let (at_c, conn) = get_ints(cx, arrays, "connectivity", l)?;
    let (at_o, offsets) = get_ints(cx, arrays, "offsets", l)?;
    let (at_t, types) = get_ints(cx, arrays, "types", l)?;
    if offsets.len() != nc || types.len() != nc {
        return Err(cx.err(
            at_o.min(at_t),
            format!(
                "{} offsets and {} types for {nc} cells",
                offsets.len(),
                types.len()
            ),
        ));
    }
    let mut tet_ids = Vec::new();
    let mut tri_ids = Vec::new();
    let mut skipped = 0usize;
    let mut start = 0usize;
    for i in 0..nc {
        let end = usize::try_from(offsets[i])
            .ok()
            .filter(|&e| e >= start && e <= conn.len());
        let end = end.ok_or_else(|| cx.err(at_o, format!("offset {} of cell {i} is out of range (previous {start}, connectivity length {})", offsets[i], conn.len())))?;
        let nodes = &conn[start..end];
        let mut idx = [0usize; 4];
        for (k, &v) in nodes.iter().enumerate().take(4) {
            idx[k] = usize::try_from(v).ok().filter(|&v| v < np).ok_or_else(|| {
                cx.err(
                    at_c,
                    format!("cell {i} refers to point {v}, but there are {np} points"),
                )
            })?;
        }
        let want = |n: usize| -> Result<()> {
            if nodes.len() == n {
                Ok(())
            } else {
                Err(cx.err(
                    at_c,
                    format!(
                        "cell {i} of type {} has {} nodes, expected {n}",
                        types[i],
                        nodes.len()
                    ),
                ))
            }
        };
        match types[i] {
            t if t == i64::from(VTK_TETRA) => {
                want(4)?;
                out.tets.push(idx);
                tet_ids.push(i);
            }
            t if t == i64::from(VTK_TRIANGLE) => {
                want(3)?;
                out.triangles.push([idx[0], idx[1], idx[2]]);
                tri_ids.push(i);
            }
            1..=4 | 6..=9 => skipped += 1,
            t => return Err(cx.err(at_t, format!("cell {i} has VTK type {t}; fdem reads only tetra (10), triangles (5) and lower-dimensional cells"))),
        }
        start = end;
    }
    if skipped > 0 {
        warnings.push(format!(
            "skipped {skipped} vertex/line/polygon/quad cell(s)"
        ));
    }
    tet_ids.extend(tri_ids);
    Ok(tet_ids)
}

fn reorder(v: &Values, comps: usize, keep: &[usize]) -> Values {
    fn pick<T: Copy>(v: &[T], c: usize, keep: &[usize]) -> Vec<T> {
        keep.iter()
            .flat_map(|&i| v[i * c..(i + 1) * c].iter().copied())
            .collect()
    }
    match v {
        Values::F64(x) => Values::F64(pick(x, comps, keep)),
        Values::I64(x) => Values::I64(pick(x, comps, keep)),
        Values::I32(x) => Values::I32(pick(x, comps, keep)),
    }
}

/// Read a VTU file into [`VtuData`] (cells reordered tets first, then triangles; other
/// lower-dimensional cells dropped with their cell data).
pub fn read_vtu(path: &Path) -> Result<VtuData> {
    let data = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    let (d, warnings) = parse_vtu(path, &data)?;
    for w in warnings {
        log::warn!("{}: {w}", path.display());
    }
    Ok(d)
}

/// Cell-array names taken as tet tags, in order of preference.
const TAG_NAMES: [&str; 7] = [
    "gmsh:physical",
    "medit:ref",
    "CellEntityIds",
    "tag",
    "tags",
    "material",
    "MaterialIds",
];

/// Parse VTU bytes into a raw tet mesh (tags from the first integer cell array named in
/// [`TAG_NAMES`]).
pub(crate) fn parse(path: &Path, data: &[u8]) -> Result<RawMesh> {
    let (d, warnings) = parse_vtu(path, data)?;
    let mut raw = RawMesh::new();
    raw.warnings = warnings;
    let nt = d.tets.len();
    let tags = TAG_NAMES.iter().find_map(|n| {
        d.cell_data
            .iter()
            .find(|a| a.name == *n && a.components == 1)
    });
    if let Some(a) = tags {
        let all: Vec<i64> = match &a.values {
            Values::I64(v) => v.clone(),
            Values::I32(v) => v.iter().map(|&x| i64::from(x)).collect(),
            Values::F64(v) => v.iter().map(|&x| x as i64).collect(),
        };
        raw.mesh.tet_tags = all[..nt].to_vec();
        raw.mesh.triangle_tags = all[nt..].to_vec();
    }
    raw.mesh.points = d.points;
    raw.mesh.tets = d.tets;
    raw.mesh.triangles = d.triangles;
    raw.tet_ids = (0..nt as i64).collect();
    Ok(raw)
}
