//! VTU (VTK XML unstructured grid) data model and writer.
//!
//! [`VtuData`] holds points, tets (and optional triangles) and named point/cell arrays.
//! The binary writer stores each array inline as base64 of a little-endian `UInt64` byte
//! count followed by the little-endian values (the layout meshio and VTK read); no value is
//! formatted as text. The reader is in `vtu_read.rs` ([`read_vtu`](super::read_vtu)).

use super::base64;
use crate::error::{Error, Result};
use crate::mesh::{Point, TetMesh};
use std::fmt::Write as _;
use std::path::Path;

/// VTK cell type id of a 4-node tetrahedron.
pub const VTK_TETRA: u8 = 10;
/// VTK cell type id of a 3-node triangle.
pub const VTK_TRIANGLE: u8 = 5;

/// The values of a data array, flat (tuple-major: `[x0, y0, z0, x1, ...]`).
#[derive(Debug, Clone, PartialEq)]
pub enum Values {
    /// `Float64` (VTU `Float32` arrays are widened to this on read).
    F64(Vec<f64>),
    /// `Int64` (other integer types except `Int32` are widened to this on read).
    I64(Vec<i64>),
    /// `Int32`.
    I32(Vec<i32>),
}

impl Values {
    /// Number of scalar values.
    pub fn len(&self) -> usize {
        match self {
            Values::F64(v) => v.len(),
            Values::I64(v) => v.len(),
            Values::I32(v) => v.len(),
        }
    }

    /// True when there are no values.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Value `i` as `f64`.
    pub fn get_f64(&self, i: usize) -> f64 {
        match self {
            Values::F64(v) => v[i],
            Values::I64(v) => v[i] as f64,
            Values::I32(v) => f64::from(v[i]),
        }
    }

    fn vtk_type(&self) -> &'static str {
        match self {
            Values::F64(_) => "Float64",
            Values::I64(_) => "Int64",
            Values::I32(_) => "Int32",
        }
    }

    fn append_le(&self, out: &mut Vec<u8>) {
        match self {
            Values::F64(v) => v
                .iter()
                .for_each(|x| out.extend_from_slice(&x.to_le_bytes())),
            Values::I64(v) => v
                .iter()
                .for_each(|x| out.extend_from_slice(&x.to_le_bytes())),
            Values::I32(v) => v
                .iter()
                .for_each(|x| out.extend_from_slice(&x.to_le_bytes())),
        }
    }

    fn byte_len(&self) -> usize {
        match self {
            Values::F64(v) => 8 * v.len(),
            Values::I64(v) => 8 * v.len(),
            Values::I32(v) => 4 * v.len(),
        }
    }

    fn append_ascii(&self, out: &mut String) {
        match self {
            Values::F64(v) => v.iter().for_each(|x| {
                let _ = write!(out, "{x:e} ");
            }),
            Values::I64(v) => v.iter().for_each(|x| {
                let _ = write!(out, "{x} ");
            }),
            Values::I32(v) => v.iter().for_each(|x| {
                let _ = write!(out, "{x} ");
            }),
        }
    }
}

/// A named array with `components` values per point or per cell (1 scalar, 3 vector).
#[derive(Debug, Clone, PartialEq)]
pub struct DataArray {
    /// Array name as shown in ParaView.
    pub name: String,
    /// Values per tuple.
    pub components: usize,
    /// `components * n` values.
    pub values: Values,
}

/// An unstructured grid of tets (and optional triangles) with named data arrays.
///
/// Cells are ordered tets first, then triangles; cell arrays follow that order.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct VtuData {
    /// Point coordinates \[m\].
    pub points: Vec<Point>,
    /// 4-node tets, 0-based.
    pub tets: Vec<[usize; 4]>,
    /// 3-node triangles, 0-based (usually empty).
    pub triangles: Vec<[usize; 3]>,
    /// Arrays with one tuple per point.
    pub point_data: Vec<DataArray>,
    /// Arrays with one tuple per cell (tets, then triangles).
    pub cell_data: Vec<DataArray>,
}

/// Text or binary data arrays.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum VtuFormat {
    /// Inline base64, `UInt64` byte-count header, little endian (default).
    #[default]
    Binary,
    /// Human-readable values.
    Ascii,
}

impl VtuData {
    /// Points and tets without data arrays.
    pub fn new(points: Vec<Point>, tets: Vec<[usize; 4]>) -> Self {
        VtuData {
            points,
            tets,
            ..Default::default()
        }
    }

    /// Points, tets and triangles of `mesh`, with the tags as an `Int64` cell array `tag`
    /// when the mesh has tet tags.
    pub fn from_mesh(mesh: &TetMesh) -> Self {
        let mut d = VtuData {
            points: mesh.points.clone(),
            tets: mesh.tets.clone(),
            triangles: mesh.triangles.clone(),
            ..Default::default()
        };
        if !mesh.tet_tags.is_empty() {
            let mut tags = mesh.tet_tags.clone();
            if mesh.triangle_tags.len() == mesh.triangles.len() {
                tags.extend_from_slice(&mesh.triangle_tags);
            } else {
                tags.extend(std::iter::repeat_n(0, mesh.triangles.len()));
            }
            d.cell_data.push(DataArray {
                name: "tag".into(),
                components: 1,
                values: Values::I64(tags),
            });
        }
        d
    }

    /// Number of cells (tets + triangles).
    pub fn num_cells(&self) -> usize {
        self.tets.len() + self.triangles.len()
    }

    /// Add a point array of `components` values per point.
    pub fn point_array(&mut self, name: &str, components: usize, values: Values) -> &mut Self {
        self.point_data.push(DataArray {
            name: name.into(),
            components,
            values,
        });
        self
    }

    /// Add a cell array of `components` values per cell.
    pub fn cell_array(&mut self, name: &str, components: usize, values: Values) -> &mut Self {
        self.cell_data.push(DataArray {
            name: name.into(),
            components,
            values,
        });
        self
    }

    /// Check indices and array lengths.
    pub fn check(&self) -> std::result::Result<(), String> {
        let n = self.points.len();
        let bad = self
            .tets
            .iter()
            .flatten()
            .chain(self.triangles.iter().flatten())
            .find(|&&v| v >= n);
        if let Some(v) = bad {
            return Err(format!(
                "a cell refers to point {v}, but there are {n} points"
            ));
        }
        for (arrays, count, what) in [
            (&self.point_data, n, "point"),
            (&self.cell_data, self.num_cells(), "cell"),
        ] {
            for a in arrays {
                if a.components == 0 || a.values.len() != a.components * count {
                    return Err(format!(
                        "{what} array `{}` has {} values, expected {} x {count} {what}s",
                        a.name,
                        a.values.len(),
                        a.components
                    ));
                }
            }
        }
        Ok(())
    }
}

fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

struct ArrayWriter {
    format: VtuFormat,
    out: Vec<u8>,
    scratch: Vec<u8>,
    text: String,
}

impl ArrayWriter {
    fn array(&mut self, name: &str, components: usize, values: &Values) {
        let fmt = match self.format {
            VtuFormat::Binary => "binary",
            VtuFormat::Ascii => "ascii",
        };
        let head = format!(
            "        <DataArray type=\"{}\" Name=\"{}\" NumberOfComponents=\"{components}\" format=\"{fmt}\">\n",
            values.vtk_type(),
            xml_escape(name)
        );
        self.out.extend_from_slice(head.as_bytes());
        match self.format {
            VtuFormat::Binary => {
                self.scratch.clear();
                self.scratch.reserve(8 + values.byte_len());
                self.scratch
                    .extend_from_slice(&(values.byte_len() as u64).to_le_bytes());
                values.append_le(&mut self.scratch);
                base64::encode_into(&self.scratch, &mut self.out);
            }
            VtuFormat::Ascii => {
                self.text.clear();
                values.append_ascii(&mut self.text);
                self.out.extend_from_slice(self.text.as_bytes());
            }
        }
        self.out.extend_from_slice(b"\n        </DataArray>\n");
    }
}

/// Write `data` as a VTU file at `path` (atomically). Coordinates and values are written
/// unchanged (SI units expected).
pub fn write_vtu(path: &Path, data: &VtuData, format: VtuFormat) -> Result<()> {
    data.check().map_err(|m| Error::mesh(path, None, m))?;
    let bytes = vtu_bytes(data, format);
    super::atomic_write_with(path, |w| w.write_all(&bytes))
}

/// The bytes of the VTU file for `data` (no checks; see [`write_vtu`]).
pub fn vtu_bytes(data: &VtuData, format: VtuFormat) -> Vec<u8> {
    let n_cells = data.num_cells();
    let mut w = ArrayWriter {
        format,
        out: Vec::with_capacity(64 * (data.points.len() + n_cells) + 1024),
        scratch: Vec::new(),
        text: String::new(),
    };
    let header = format!(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n  <UnstructuredGrid>\n    <Piece NumberOfPoints=\"{}\" NumberOfCells=\"{n_cells}\">\n      <Points>\n",
        data.points.len()
    );
    w.out.extend_from_slice(header.as_bytes());
    let pts: Vec<f64> = data.points.iter().flatten().copied().collect();
    w.array("Points", 3, &Values::F64(pts));
    w.out.extend_from_slice(b"      </Points>\n      <Cells>\n");
    let mut conn = Vec::with_capacity(4 * data.tets.len() + 3 * data.triangles.len());
    let mut offsets = Vec::with_capacity(n_cells);
    for t in &data.tets {
        conn.extend(t.iter().map(|&v| v as i64));
        offsets.push(conn.len() as i64);
    }
    for t in &data.triangles {
        conn.extend(t.iter().map(|&v| v as i64));
        offsets.push(conn.len() as i64);
    }
    w.array("connectivity", 1, &Values::I64(conn));
    w.array("offsets", 1, &Values::I64(offsets));
    // Cell types as UInt8, written by hand (Values has no u8 variant).
    let types: Vec<u8> = std::iter::repeat_n(VTK_TETRA, data.tets.len())
        .chain(std::iter::repeat_n(VTK_TRIANGLE, data.triangles.len()))
        .collect();
    match format {
        VtuFormat::Binary => {
            w.out.extend_from_slice(
                b"        <DataArray type=\"UInt8\" Name=\"types\" format=\"binary\">\n",
            );
            let mut raw = (types.len() as u64).to_le_bytes().to_vec();
            raw.extend_from_slice(&types);
            base64::encode_into(&raw, &mut w.out);
        }
        VtuFormat::Ascii => {
            w.out.extend_from_slice(
                b"        <DataArray type=\"UInt8\" Name=\"types\" format=\"ascii\">\n",
            );
            let mut s = String::with_capacity(3 * types.len());
            for t in &types {
                let _ = write!(s, "{t} ");
            }
            w.out.extend_from_slice(s.as_bytes());
        }
    }
    w.out
        .extend_from_slice(b"\n        </DataArray>\n      </Cells>\n      <PointData>\n");
    for a in &data.point_data {
        w.array(&a.name, a.components, &a.values);
    }
    w.out
        .extend_from_slice(b"      </PointData>\n      <CellData>\n");
    for a in &data.cell_data {
        w.array(&a.name, a.components, &a.values);
    }
    w.out
        .extend_from_slice(b"      </CellData>\n    </Piece>\n  </UnstructuredGrid>\n</VTKFile>\n");
    w.out
}
