#!/bin/sh
# Regenerate every chart of docs/charts.md: run the three small studies (resumable:
# finished cases are skipped) and write their charts and CSV into docs/figures/.
# Usage: tools/charts.sh [path/to/fdem]   (default: fdem on PATH; use a release build)
# On 2 shared cores (`fdem study` runs 2 cases at a time there): the speed-accuracy study
# (15 cases, to breakage) about 3.5 min, the mesh-dependence study (8 cases, to breakage)
# about 4 min, the stability study (11 short cases) about 5 s.
set -eu
FDEM=${1:-fdem}
cd "$(dirname "$0")/.."
"$FDEM" study configs/studies/speed_accuracy.toml --out runs/speed_accuracy --no-report
"$FDEM" study configs/studies/mesh_dependence.toml --out runs/mesh_dependence --no-report
"$FDEM" study configs/studies/stability.toml --out runs/stability --no-report
"$FDEM" study configs/studies/stability_map.toml --out runs/stability_map --no-report
"$FDEM" chart speed-accuracy runs/speed_accuracy --out docs/figures
"$FDEM" chart mesh-dependence runs/speed_accuracy --out docs/figures
"$FDEM" chart mesh-dependence runs/mesh_dependence --out docs/figures/mesh_study
"$FDEM" chart stability runs/stability --out docs/figures
"$FDEM" chart stability runs/stability_map --out docs/figures/stability_map
rm -f docs/figures/*.png docs/figures/mesh_study/*.png docs/figures/stability_map/*.png   # the docs show the SVGs
