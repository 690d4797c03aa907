#!/bin/bash
# How much a neighbour that streams through the caches slows triax and
# LAMMPS (issue 19): `triax bench` and the LAMMPS scene on the 30k packing,
# one process pinned to vCPU 0, alone and beside tools/bench/cache_hog.c
# pinned to vCPU 1, ROUNDS interleaved rounds. Prints one line per round
# and case (particle-steps per second).
#
#   tools/bench/cache_hog.sh TRIAX_BIN        (env: ROUNDS [3], MB [16], STEPS [2000])
set -eu
root=$(cd "$(dirname "$0")/../.." && pwd)
peers=${PEERS:-$root/../shared/peers}
bin=$1
ROUNDS=${ROUNDS:-3}
MB=${MB:-16}
STEPS=${STEPS:-2000}
pack=$peers/data/packing_30000.txt
work=$(mktemp -d /tmp/cache_hog.XXXXXX)
cc -O2 -o "$work/hog" "$root/tools/bench/cache_hog.c"
for r in $(seq "$ROUNDS"); do
  for hog in no yes; do
    h=
    if [ $hog = yes ]; then taskset -c 1 "$work/hog" "$MB" & h=$!; sleep 0.5; fi
    t=$(taskset -c 0 "$bin" bench --packing "$pack" --steps "$STEPS" --threads 1 --dt 2e-6 2>&1 \
        | tail -1 | sed -E 's/.*particle_steps_per_s=([0-9.eE+-]+).*/\1/')
    l=$(taskset -c 0 bash "$peers/bench_lammps.sh" "$pack" "$STEPS" 1 2e-6 2>&1 \
        | grep '^RESULT' | sed -E 's/.*psteps_per_s=([0-9.eE+-]+).*/\1/')
    if [ -n "$h" ]; then kill "$h"; wait "$h" 2>/dev/null || true; fi
    echo "round=$r hog=$hog mb=$MB triax=$t lammps=$l"
  done
done
