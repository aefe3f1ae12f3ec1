#!/bin/sh
# Regenerate every chart of docs/charts.md: run the seven small studies (resumable:
# finished cases are skipped) and write their charts and CSV into docs/figures/.
# Usage: tools/charts.sh [path/to/fdem]   (default: fdem on PATH; use a release build)
# On 2 quiet cores (`fdem study` runs 2 cases at a time there; session 6): the speed-accuracy
# study (15 cases, to breakage) about 25 s, its point-load twin (caps, 15 cases) about 10 s,
# the mesh-dependence study (8 cases, to breakage) about 22 s, the four stability studies
# (13, 20, 15 and 15 short cases) a few seconds each.
set -eu
FDEM=${1:-fdem}
cd "$(dirname "$0")/.."
"$FDEM" study configs/studies/speed_accuracy.toml --out runs/speed_accuracy --no-report
"$FDEM" study configs/studies/speed_accuracy_caps.toml --out runs/speed_accuracy_caps --no-report
"$FDEM" study configs/studies/mesh_dependence.toml --out runs/mesh_dependence --no-report
"$FDEM" study configs/studies/stability.toml --out runs/stability --no-report
"$FDEM" study configs/studies/stability_map.toml --out runs/stability_map --no-report
"$FDEM" study configs/studies/stability_map_kn.toml --out runs/stability_map_kn --no-report
"$FDEM" study configs/studies/stability_map_penalty.toml --out runs/stability_map_penalty --no-report
"$FDEM" chart speed-accuracy runs/speed_accuracy --out docs/figures
"$FDEM" chart speed-accuracy runs/speed_accuracy_caps --out docs/figures/caps
"$FDEM" chart mesh-dependence runs/speed_accuracy --out docs/figures
"$FDEM" chart mesh-dependence runs/mesh_dependence --out docs/figures/mesh_study
"$FDEM" chart stability runs/stability --out docs/figures
"$FDEM" chart stability runs/stability_map --out docs/figures/stability_map
"$FDEM" chart stability runs/stability_map_kn --out docs/figures/stability_map_kn
"$FDEM" chart stability runs/stability_map_penalty --out docs/figures/stability_map_penalty
rm -f docs/figures/*.png docs/figures/mesh_study/*.png docs/figures/stability_map/*.png docs/figures/stability_map_kn/*.png docs/figures/stability_map_penalty/*.png docs/figures/caps/*.png   # the docs show the SVGs
