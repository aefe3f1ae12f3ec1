#!/usr/bin/env python3
"""Independent reference for fdem's mesh I/O tests (core/tests/io_meshio.rs).

Commands (all print JSON on stdout):

  read FILE [FORMAT]            read FILE with meshio; print points, cells, cell data
  write SPEC.json FILE FORMAT [ascii|binary]
                                write the mesh described in SPEC.json with meshio
  write-many SPEC.json OUTDIR FORMAT:MODE:NAME...
                                several `write`s of one spec in one process
  vtk-read FILE.vtu             read FILE.vtu with VTK's vtkXMLUnstructuredGridReader
  vtk-write SRC.vtu DST.vtu MODE  re-write SRC with VTK's writer (appended-raw,
                                appended-base64, appended-zlib, binary-zlib, ascii)
  fixtures OUTDIR                write the unit-cube test fixtures (every format) to OUTDIR
  vtk-pvd FILE.pvd              parse FILE.pvd with xml.etree and read every referenced
                                file with vtkXMLUnstructuredGridReader

SPEC.json: {"points": [[x,y,z],...], "cells": [{"type": "tetra", "data": [[...],...]}],
            "cell_data": {"name": [[block0 values], [block1 values]]},
            "point_data": {"name": [...]}}

Abaqus: meshio 5.3.5 does not know the cohesive element COH3D6; for `read` of an .inp we
register it as a 6-node `wedge` (same node count and order), which is only a relabelling.
"""
import json
import os
import sys
import xml.etree.ElementTree as ET

import numpy as np


def tolist(a):
    """Nested lists; floats as repr strings so the reader recovers every bit (JSON number
    parsers need not round-trip f64 exactly)."""
    a = np.asarray(a)
    if a.dtype.kind == "f":
        return np.vectorize(lambda x: repr(float(x)), otypes=[object])(a).tolist() if a.size else a.tolist()
    return a.tolist()


def cmd_read(path, fmt=None):
    import meshio
    from meshio.abaqus import _abaqus

    _abaqus.abaqus_to_meshio_type.setdefault("COH3D6", "wedge")
    m = meshio.read(path, file_format=fmt)
    out = {
        "points": tolist(m.points),
        "cells": [{"type": c.type, "data": tolist(c.data)} for c in m.cells],
        "cell_data": {k: [tolist(b) for b in v] for k, v in m.cell_data.items()},
        "point_data": {k: tolist(v) for k, v in m.point_data.items()},
        "cell_sets": {
            k: [tolist(b) if b is not None else [] for b in v] for k, v in m.cell_sets.items()
        },
        "point_sets": {k: tolist(v) for k, v in m.point_sets.items()},
    }
    print(json.dumps(out))


def cmd_write(spec_path, path, fmt, mode="binary"):
    import meshio

    with open(spec_path) as f:
        spec = json.load(f)
    cells = [(c["type"], np.array(c["data"], dtype=np.int64)) for c in spec["cells"]]
    cell_data = {}
    for k, blocks in spec.get("cell_data", {}).items():
        cell_data[k] = [np.array(b) for b in blocks]
    point_data = {k: np.array(v) for k, v in spec.get("point_data", {}).items()}
    mesh = meshio.Mesh(np.array(spec["points"], dtype=float), cells, point_data=point_data, cell_data=cell_data)
    kwargs = {}
    if fmt in ("vtu", "gmsh", "gmsh22"):
        kwargs["binary"] = mode != "ascii"
    if fmt == "vtu" and mode == "binary-raw":
        kwargs["compression"] = None
    if fmt == "vtu" and mode == "binary-u64":
        kwargs["compression"] = None
        kwargs["header_type"] = "UInt64"
    meshio.write(path, mesh, file_format=fmt, **kwargs)
    print(json.dumps({"written": path}))


def vtk_grid(path):
    from vtkmodules.util.numpy_support import vtk_to_numpy
    from vtkmodules.vtkIOXML import vtkXMLUnstructuredGridReader

    r = vtkXMLUnstructuredGridReader()
    r.SetFileName(path)
    r.Update()
    if r.GetErrorCode() != 0:
        raise SystemExit(f"VTK could not read {path}: error code {r.GetErrorCode()}")
    g = r.GetOutput()
    n = g.GetNumberOfCells()
    cells = []
    for i in range(n):
        c = g.GetCell(i)
        ids = c.GetPointIds()
        cells.append({"type": g.GetCellType(i), "points": [ids.GetId(k) for k in range(ids.GetNumberOfIds())]})

    def arrays(d):
        out = {}
        for k in range(d.GetNumberOfArrays()):
            a = d.GetArray(k)
            out[a.GetName()] = {
                "components": a.GetNumberOfComponents(),
                "vtk_type": a.GetDataTypeAsString(),
                "values": tolist(vtk_to_numpy(a)),
            }
        return out

    return {
        "points": tolist(vtk_to_numpy(g.GetPoints().GetData())) if g.GetPoints() else [],
        "cells": cells,
        "point_data": arrays(g.GetPointData()),
        "cell_data": arrays(g.GetCellData()),
    }


def cmd_vtk_read(path):
    print(json.dumps(vtk_grid(path)))


def cmd_write_many(spec_path, outdir, *jobs):
    """Write SPEC.json once per job `format:mode:file_name` into OUTDIR."""
    for job in jobs:
        fmt, mode, name = job.split(":", 2)
        cmd_write(spec_path, os.path.join(outdir, name), fmt, mode)


def cmd_vtk_write(src, dst, mode):
    """Re-write SRC.vtu with VTK's own writer: appended-raw, appended-base64, appended-zlib,
    binary-zlib (inline), ascii."""
    from vtkmodules.vtkIOXML import vtkXMLUnstructuredGridReader, vtkXMLUnstructuredGridWriter

    r = vtkXMLUnstructuredGridReader()
    r.SetFileName(src)
    r.Update()
    w = vtkXMLUnstructuredGridWriter()
    w.SetInputData(r.GetOutput())
    w.SetFileName(dst)
    if mode.startswith("appended"):
        w.SetDataModeToAppended()
        w.SetEncodeAppendedData(1 if mode == "appended-base64" else 0)
    elif mode == "ascii":
        w.SetDataModeToAscii()
    else:
        w.SetDataModeToBinary()
    if mode in ("appended-zlib", "binary-zlib"):
        w.SetCompressorTypeToZLib()
    else:
        w.SetCompressorTypeToNone()
    if not w.Write():
        raise SystemExit(f"VTK could not write {dst}")
    print(json.dumps({"written": dst}))


def cmd_vtk_pvd(path):
    root = ET.parse(path).getroot()
    if root.get("type") != "Collection":
        raise SystemExit(f"{path}: VTKFile type is {root.get('type')!r}, expected Collection")
    base = os.path.dirname(path)
    steps = []
    for ds in root.iter("DataSet"):
        f = os.path.join(base, ds.get("file"))
        g = vtk_grid(f)
        steps.append({"time": float(ds.get("timestep")), "file": ds.get("file"),
                      "num_points": len(g["points"]), "num_cells": len(g["cells"])})
    print(json.dumps({"steps": steps}))


def cube_spec():
    """Unit cube split into the 6 Kuhn tets around the 0-7 diagonal (positively oriented),
    12 boundary triangles tagged by face (1..6), tets tagged 1, 2 alternately."""
    import itertools

    pts = [[float(i & 1), float((i >> 1) & 1), float((i >> 2) & 1)] for i in range(8)]
    tets = []
    for perm in itertools.permutations(range(3)):
        path, v = [0], 0
        for a in perm:
            v |= 1 << a
            path.append(v)
        a, b, c, d = (np.array(pts[i]) for i in path)
        if np.dot(b - a, np.cross(c - a, d - a)) < 0:
            path[2], path[3] = path[3], path[2]
        tets.append(path)
    tris, tags = [], []
    for axis in range(3):
        for side in (0, 1):
            quad = [i for i in range(8) if (i >> axis) & 1 == side]
            tris += [[quad[0], quad[1], quad[3]], [quad[0], quad[3], quad[2]]]
            tags += [1 + 2 * axis + side] * 2
    return {
        "points": pts,
        "cells": [{"type": "triangle", "data": tris}, {"type": "tetra", "data": tets}],
        "cell_data": {"gmsh:physical": [tags, [1 + (i % 2) for i in range(6)]],
                      "gmsh:geometrical": [tags, [1 + (i % 2) for i in range(6)]]},
    }


def cmd_fixtures(outdir):
    """Write the cube in every format meshio and VTK write, into OUTDIR (test fixtures)."""
    import meshio

    os.makedirs(outdir, exist_ok=True)
    spec = cube_spec()
    spec_path = os.path.join(outdir, "cube.json")
    with open(spec_path, "w") as f:
        json.dump(spec, f)
    tet_only = {"points": spec["points"], "cells": [spec["cells"][1]]}
    tet_path = os.path.join(outdir, "cube_tets.json")
    with open(tet_path, "w") as f:
        json.dump(tet_only, f)
    out = os.path.join
    cmd_write(spec_path, out(outdir, "cube_22_ascii.msh"), "gmsh22", "ascii")
    cmd_write(spec_path, out(outdir, "cube_22_bin.msh"), "gmsh22", "binary")
    # meshio's MSH 4.1 writer needs the entity of every node for mixed cell types.
    spec41 = dict(spec, point_data={"gmsh:dim_tags": [[3, 1]] * 8})
    spec41["cell_data"] = {"gmsh:physical": spec["cell_data"]["gmsh:physical"],
                           "gmsh:geometrical": [list(range(1, 13)), [1] * 6]}
    with open(out(outdir, "cube41.json"), "w") as f:
        json.dump(spec41, f)
    cmd_write(out(outdir, "cube41.json"), out(outdir, "cube_41_ascii.msh"), "gmsh", "ascii")
    cmd_write(out(outdir, "cube41.json"), out(outdir, "cube_41_bin.msh"), "gmsh", "binary")
    os.remove(out(outdir, "cube41.json"))
    cmd_write(spec_path, out(outdir, "cube_ascii.vtu"), "vtu", "ascii")
    cmd_write(spec_path, out(outdir, "cube_zlib.vtu"), "vtu", "binary")
    cmd_write(spec_path, out(outdir, "cube_raw32.vtu"), "vtu", "binary-raw")
    cmd_write(spec_path, out(outdir, "cube_raw64.vtu"), "vtu", "binary-u64")
    for mode in ("appended-raw", "appended-base64", "appended-zlib", "binary-zlib"):
        cmd_vtk_write(out(outdir, "cube_raw32.vtu"), out(outdir, f"cube_vtk_{mode}.vtu"), mode)
    cmd_write(tet_path, out(outdir, "cube.inp"), "abaqus")
    spec_medit = dict(spec)
    spec_medit["cell_data"] = {"medit:ref": spec["cell_data"]["gmsh:physical"]}
    with open(out(outdir, "cube_medit.json"), "w") as f:
        json.dump(spec_medit, f)
    cmd_write(out(outdir, "cube_medit.json"), out(outdir, "cube.mesh"), "medit")
    os.remove(out(outdir, "cube_medit.json"))
    cmd_write(tet_path, out(outdir, "cube.node"), "tetgen")


def main(argv):
    if len(argv) < 2:
        raise SystemExit(__doc__)
    cmd, args = argv[1], argv[2:]
    {"read": cmd_read, "write": cmd_write, "vtk-read": cmd_vtk_read, "vtk-write": cmd_vtk_write, "vtk-pvd": cmd_vtk_pvd,
     "fixtures": cmd_fixtures, "write-many": cmd_write_many}[cmd](*args)


if __name__ == "__main__":
    main(sys.argv)
