#!/bin/bash
# Packings exchanged with YADE and LAMMPS (issue 21, item 3): triax writes a
# tiny specimen as YADE textExt and as a LAMMPS dump; YADE (ymport.textExt)
# and LAMMPS (read_dump) read them and print the count and the sums of the
# radii and heights, which must equal packing.csv's; each writes the packing
# back in its own format (YADE export.textExt, LAMMPS write_dump) and triax
# reads those files as specimen.packing_file.
#
#   tools/exchange/roundtrip.sh [TRIAX_BIN] [WORK_DIR]
#
# Needs the Debian packages yade and lammps. LAMMPS's read_dump of this
# version (29 Sep 2021) reads positions only, not radii, so the script sets
# the uniform specimen's one diameter before writing the dump back.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
bin=${1:-$here/../../target/release/triax}
work=${2:-$(mktemp -d)}
mkdir -p "$work" && cd "$work"
cat > tiny.toml <<'TOML'
specimen.diameter_mm = 30.0
specimen.height_mm = 60.0
specimen.gradation.diameter_mm = 6.0
test.boundary = "rigid-cylinder"
TOML
"$bin" generate tiny.toml --out yade --format yade --threads 1 --force 2> /dev/null
"$bin" generate tiny.toml --out lammps --format lammps --threads 1 --force 2> /dev/null
python3 - <<'PY'
import csv
rows = list(csv.DictReader(open("yade/packing.csv")))
print("triax packing.csv: %d spheres; sum r = %.12g m; sum z = %.12g m"
      % (len(rows), sum(float(r["r"]) for r in rows), sum(float(r["z"]) for r in rows)))
PY
yade -n -x "$here/yade_roundtrip.py" 2>&1 | grep "^YADE"
d=$(python3 -c "import csv; print(repr(2*float(next(csv.DictReader(open('lammps/packing.csv')))['r'])))")
lmp -in "$here/lammps_roundtrip.in" -var diameter "$d" -log none 2>&1 | grep -A1 "^ *Step" \
    | tail -1 | awk '{printf "LAMMPS read %d atoms; sum r = %s m; sum z = %s m\n", $2, $3, $4}'
for f in yade/from_yade.txt lammps/from_lammps.dump; do
    "$bin" check tiny.toml --set specimen.packing_file="$work/$f" 2>&1 | grep "^specimen:"
done
