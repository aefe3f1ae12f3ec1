#!/bin/sh
# Regenerate every chart of docs/charts.md: run the two small studies (resumable: finished
# cases are skipped) and write their charts and CSV into docs/figures/.
# Usage: tools/charts.sh [path/to/fdem]   (default: fdem on PATH; use a release build)
# The speed-accuracy study (15 cases, to breakage) takes about 4 min on 2 cores, the
# stability study (11 short cases) about 10 s; `fdem study` runs 2 cases at a time there.
set -eu
FDEM=${1:-fdem}
cd "$(dirname "$0")/.."
"$FDEM" study configs/studies/speed_accuracy.toml --out runs/speed_accuracy --no-report
"$FDEM" study configs/studies/stability.toml --out runs/stability --no-report
"$FDEM" chart speed-accuracy runs/speed_accuracy --out docs/figures
"$FDEM" chart mesh-dependence runs/speed_accuracy --out docs/figures
"$FDEM" chart stability runs/stability --out docs/figures
rm -f docs/figures/*.png   # the docs show the SVGs; the PNGs stay in runs/*/charts
