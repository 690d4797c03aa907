#!/bin/bash
# Generates every gradation of the reference study (SPEC §7) at n = 0.38 in the
# default 70 x 140 mm mould, one `triax generate` each; prints rc and wall time.
# Usage: tools/generation_sweep.sh [OUTDIR]   (BIN=path/to/triax to choose the binary)
# Results: OUTDIR/NAME/specimen.json and OUTDIR/NAME.log (docs/validation.md).
set -u
BIN=${BIN:-target/release/triax}
OUT=${1:-runs/generation-sweep}
mkdir -p "$OUT"
CONFIG="$OUT/empty.toml"
: > "$CONFIG"
run() {
  name=$1; shift
  /usr/bin/time -f "%e s wall %M KB" "$BIN" generate "$CONFIG" --out "$OUT/$name" --force --threads 2 "$@" \
    > "$OUT/$name.log" 2>&1
  echo "$name rc=$? $(tail -1 "$OUT/$name.log")"
}
g=specimen.gradation
for d in 4 6 8 10 12; do run u$d --set $g.kind=uniform --set $g.diameter_mm=$d; done
for d in 6 8 10 12; do
  run m4_$d --set $g.kind=mixture --set "$g.diameters_mm=[4.0,$d.0]" --set "$g.volume_fractions=[0.9,0.1]"
done
for d in 6 8 10; do
  run m${d}_12 --set $g.kind=mixture --set "$g.diameters_mm=[$d.0,12.0]" --set "$g.volume_fractions=[0.9,0.1]"
done
for d in 8 10 12; do run r6_$d --set $g.kind=range --set $g.min_mm=6 --set $g.max_mm=$d; done
