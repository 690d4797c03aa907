#!/bin/bash
# Two triax binaries on the same triaxial test, paired: both run at once, one
# per core (taskset, one thread each), swapped between cores each round, so
# both see the same host; prints each run's wall time and user cycles and
# whether the two timeseries.csv are identical. On a noisy shared VM this
# compares far better than runs one after the other (docs/benchmarks.md).
#
#   tools/bench/paired_runs.sh BIN_A BIN_B ROUNDS OUTDIR [triax run args...]
#
# needs perf and taskset; outputs in OUTDIR/{A,B}.ROUND.
A=$1 B=$2 R=$3 O=$4; shift 4
mkdir -p $O
for r in $(seq 1 $R); do
  if [ $((r % 2)) = 1 ]; then ca=0 cb=1; else ca=1 cb=0; fi
  for x in A B; do
    bin=${!x}; c=$([ $x = A ] && echo $ca || echo $cb)
    ( perf stat -e cycles:u -x, -o $O/$x.$r.perf taskset -c $c $bin run --threads 1 --out $O/$x.$r --force "$@" > $O/$x.$r.log 2>&1 ) &
  done
  wait
  for x in A B; do
    w=$(python3 -c "import json;print(json.load(open('$O/$x.$r/summary.json'))['wall_time_s'])")
    cyc=$(grep cycles $O/$x.$r.perf | cut -d, -f1)
    echo "round $r $x wall $w cycles $cyc"
  done
  cmp -s $O/A.$r/timeseries.csv $O/B.$r/timeseries.csv && echo "round $r timeseries identical" || echo "round $r timeseries DIFFER"
done
