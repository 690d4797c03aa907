#!/bin/bash
# Instructions per step of `triax bench`, by stage, from callgrind (issue 19).
# The counts are the machine's instructions, deterministic and so not moved by
# the host's load. triax is built with v0 symbol mangling (so that each stage's
# monomorphised loop keeps its own name) into its own target directory; the
# bench runs for S1 and S2 steps without warm-up, and the per-step figures are
# the difference over S2 − S1, so reading and the first neighbour build cancel.
#
#   tools/bench/callgrind_stages.sh PACKING S1 S2 OUT     (env: TARGET [/tmp/triax-v0])
set -eu
root=$(cd "$(dirname "$0")/../.." && pwd)
pack=$1; s1=$2; s2=$3; out=$4
target=${TARGET:-/tmp/triax-v0}
mkdir -p "$out"
(cd "$root" && RUSTFLAGS="-C symbol-mangling-version=v0" CARGO_TARGET_DIR="$target" \
  cargo build --release -q -p triax)
for n in "$s1" "$s2"; do
  valgrind --tool=callgrind --branch-sim=yes --callgrind-out-file="$out/cg.$n.out" \
    "$target/release/triax" bench --packing "$pack" --steps "$n" --warmup 0 \
    --threads 1 --dt 2e-6 > "$out/log.$n.txt" 2>&1
  callgrind_annotate --auto=no --inclusive=no --threshold=100 "$out/cg.$n.out" \
    > "$out/annotate.$n.txt"
done
python3 "$root/tools/bench/callgrind_stages.py" "$out/annotate.$s1.txt" \
  "$out/annotate.$s2.txt" $((s2 - s1)) | tee "$out/stages.txt"
