//! PLY reader (ascii, binary_little_endian, binary_big_endian): `vertex` x, y, z and `face`
//! vertex index lists (fan-triangulated); other elements and properties skipped.

use super::cursor::{clip, Cursor};
use crate::error::Result;
use crate::mesh::SurfaceMesh;
use std::path::Path;

#[derive(Clone, Copy)]
enum Ty {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Ty {
    fn parse(s: &str) -> Option<Ty> {
        Some(match s {
            "char" | "int8" => Ty::I8,
            "uchar" | "uint8" => Ty::U8,
            "short" | "int16" => Ty::I16,
            "ushort" | "uint16" => Ty::U16,
            "int" | "int32" => Ty::I32,
            "uint" | "uint32" => Ty::U32,
            "float" | "float32" => Ty::F32,
            "double" | "float64" => Ty::F64,
            _ => return None,
        })
    }
}

enum Prop {
    Scalar { name: String, ty: Ty },
    List { name: String, count: Ty, item: Ty },
}

struct Element {
    name: String,
    count: usize,
    props: Vec<Prop>,
}

#[derive(Clone, Copy, PartialEq)]
enum Format {
    Ascii,
    Binary { big: bool },
}

fn read_value(c: &mut Cursor, f: Format, ty: Ty) -> Result<f64> {
    let Format::Binary { big } = f else {
        return c.parse("a property value");
    };
    let what = "a binary property value";
    Ok(match ty {
        Ty::I8 => f64::from(c.take(1, what)?[0] as i8),
        Ty::U8 => f64::from(c.take(1, what)?[0]),
        Ty::I16 | Ty::U16 => {
            let b = c.take(2, what)?;
            let a = [b[0], b[1]];
            match (ty, big) {
                (Ty::I16, false) => f64::from(i16::from_le_bytes(a)),
                (Ty::I16, true) => f64::from(i16::from_be_bytes(a)),
                (_, false) => f64::from(u16::from_le_bytes(a)),
                (_, true) => f64::from(u16::from_be_bytes(a)),
            }
        }
        Ty::I32 => f64::from(c.i32_bin(big, what)?),
        Ty::U32 => f64::from(c.u32_bin(big, what)?),
        Ty::F32 => f64::from(c.f32_bin(big, what)?),
        Ty::F64 => c.f64_bin(big, what)?,
    })
}

/// An error at the current line (ascii) or byte offset (binary body).
fn here(c: &Cursor, f: Format, msg: String) -> crate::error::Error {
    match f {
        Format::Ascii => c.err(msg),
        Format::Binary { .. } => c.err_at_byte(c.pos(), msg),
    }
}

fn index(c: &Cursor, f: Format, v: f64, nv: usize, face: usize) -> Result<usize> {
    if v.fract() != 0.0 || v < 0.0 || v >= nv as f64 {
        return Err(here(
            c,
            f,
            format!("face {face} refers to vertex {v}, expected 0..{nv}"),
        ));
    }
    Ok(v as usize)
}

/// Parse PLY bytes (`path` only names the file in messages).
pub(crate) fn parse(path: &Path, data: &[u8]) -> Result<SurfaceMesh> {
    let mut c = Cursor::new(path, data);
    let magic = c.next_line()?.unwrap_or("");
    if magic.trim() != "ply" {
        return Err(c.err(format!("expected `ply`, found `{}`", clip(magic))));
    }
    let mut format = None;
    let mut elements: Vec<Element> = Vec::new();
    loop {
        let line = c
            .next_line()?
            .ok_or_else(|| c.err("header ends without `end_header`"))?;
        let w: Vec<&str> = line.split_ascii_whitespace().collect();
        match w.as_slice() {
            ["end_header"] => break,
            ["format", f, _] => {
                format = Some(match *f {
                    "ascii" => Format::Ascii,
                    "binary_little_endian" => Format::Binary { big: false },
                    "binary_big_endian" => Format::Binary { big: true },
                    f => return Err(c.err(format!("unknown PLY format `{}`", clip(f)))),
                })
            }
            ["comment", ..] | ["obj_info", ..] | [] => {}
            ["element", name, n] => {
                let count = n.parse().map_err(|_| {
                    c.err(format!(
                        "element count `{}` is not a non-negative integer",
                        clip(n)
                    ))
                })?;
                elements.push(Element {
                    name: name.to_string(),
                    count,
                    props: Vec::new(),
                });
            }
            ["property", "list", ct, it, name] => {
                let (Some(count), Some(item)) = (Ty::parse(ct), Ty::parse(it)) else {
                    return Err(c.err(format!("unknown list property types `{ct}` `{it}`")));
                };
                let e = elements
                    .last_mut()
                    .ok_or_else(|| c.err("property before any element"))?;
                e.props.push(Prop::List {
                    name: name.to_string(),
                    count,
                    item,
                });
            }
            ["property", ty, name] => {
                let ty = Ty::parse(ty)
                    .ok_or_else(|| c.err(format!("unknown property type `{}`", clip(ty))))?;
                let e = elements
                    .last_mut()
                    .ok_or_else(|| c.err("property before any element"))?;
                e.props.push(Prop::Scalar {
                    name: name.to_string(),
                    ty,
                });
            }
            _ => return Err(c.err(format!("unexpected PLY header line `{}`", clip(line)))),
        }
    }
    let f = format.ok_or_else(|| c.err("PLY header has no `format` line"))?;
    let mut s = SurfaceMesh::default();
    let mut nv = 0;
    let mut poly = Vec::new();
    for e in &elements {
        // Every element needs at least one byte per property per item.
        if e.count.saturating_mul(e.props.len().max(1)) > c.rest().len() {
            return Err(c.err_at_byte(
                c.pos(),
                format!(
                    "element `{}`: {} entries cannot fit in the rest of the file",
                    e.name, e.count
                ),
            ));
        }
        let is_vertex = e.name == "vertex";
        let is_face = e.name == "face";
        if is_vertex {
            nv = e.count;
            s.points.reserve(e.count);
        }
        for i in 0..e.count {
            let mut p = [f64::NAN; 3];
            for prop in &e.props {
                match prop {
                    Prop::Scalar { name, ty } => {
                        let v = read_value(&mut c, f, *ty)?;
                        let k = match name.as_str() {
                            "x" => 0,
                            "y" => 1,
                            "z" => 2,
                            _ => continue,
                        };
                        p[k] = v;
                    }
                    Prop::List { name, count, item } => {
                        let n = read_value(&mut c, f, *count)?;
                        if n.fract() != 0.0 || n < 0.0 || n > c.rest().len() as f64 {
                            return Err(here(
                                &c,
                                f,
                                format!("list length {n} in element `{}` {i}", e.name),
                            ));
                        }
                        poly.clear();
                        for _ in 0..n as usize {
                            poly.push(read_value(&mut c, f, *item)?);
                        }
                        if is_face && (name == "vertex_indices" || name == "vertex_index") {
                            if poly.len() < 3 {
                                return Err(here(
                                    &c,
                                    f,
                                    format!(
                                        "face {i} has {} vertices, expected at least 3",
                                        poly.len()
                                    ),
                                ));
                            }
                            let a = index(&c, f, poly[0], nv, i)?;
                            for k in 1..poly.len() - 1 {
                                let b = index(&c, f, poly[k], nv, i)?;
                                let d = index(&c, f, poly[k + 1], nv, i)?;
                                s.triangles.push([a, b, d]);
                            }
                        }
                    }
                }
            }
            if is_vertex {
                if p.iter().any(|v| !v.is_finite()) {
                    return Err(here(
                        &c,
                        f,
                        format!("vertex {i} has a missing or non-finite coordinate {p:?}"),
                    ));
                }
                s.points.push(p);
            }
        }
    }
    Ok(s)
}
