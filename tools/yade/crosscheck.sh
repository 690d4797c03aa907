#!/usr/bin/env bash
# The YADE cross-check of docs/validation.md: one rigid-box packing tested by
# triax and by YADE 2023.02a, compared. Usage (from the repository root):
#   bash tools/yade/crosscheck.sh [TRIAX_BINARY] [OUT_DIR]
# Needs Debian's yade, python3-matplotlib and python3-numpy. Writes
# OUT_DIR (default runs/yade-crosscheck): the triax run, OUT_DIR/yade/ (YADE's
# timeseries and summary), docs/img/yade_crosscheck.{csv,png}, and prints the
# table of differences.
set -euo pipefail
cd "$(dirname "$0")/../.."
triax=${1:-target/release/triax}
out=${2:-runs/yade-crosscheck}
yade -n -x -j1 tools/yade/two_ball.py > "${TMPDIR:-/tmp}/two_ball.log" 2>&1 \
    || { cat "${TMPDIR:-/tmp}/two_ball.log"; exit 1; }
grep -E "ok$|FAIL|passed" "${TMPDIR:-/tmp}/two_ball.log"
rm -rf "$out"
"$triax" run tools/yade/crosscheck.toml --out "$out"
yade -n -x -j1 tools/yade/triaxial_box.py "$out" "$out/yade"
/usr/bin/python3 tools/yade/compare.py "$out" "$out/yade" docs/img/yade_crosscheck
