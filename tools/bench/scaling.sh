#!/bin/bash
# How triax's cost grows with the work (issue 19): `triax bench` on the peer
# scene at 10k and 30k spheres and on tilings of the 30k packing (120k,
# 360k, 960k: docs/benchmarks.md, "Cost against size"), one thread and two, REPS interleaved rounds. Prints, per size
# and thread count, the median particle-steps per second, the contacts per
# particle and the peak resident memory (bytes per particle: RSS / N, and the
# slope between sizes, which removes the fixed part).
#
#   tools/bench/scaling.sh TRIAX_BIN [OUTDIR]      (env: REPS [3], THREADS [1 2])
set -eu
root=$(cd "$(dirname "$0")/../.." && pwd)
peers=${PEERS:-$root/../shared/peers}
bin=$1
out=${2:-$root/target/bench-scaling}
REPS=${REPS:-3}
THREADS=${THREADS:-1 2}
mkdir -p "$out"
cp "$bin" "$out/triax-bin"
bin=$out/triax-bin
cp "$peers/data/packing_10000.txt" "$out/p10000.txt"
cp "$peers/data/packing_30000.txt" "$out/p30000.txt"
[ -f "$out/p120000.txt" ] || python3 "$root/tools/bench/tile.py" "$out/p30000.txt" 2 2 1 "$out/p120000.txt"
[ -f "$out/p360000.txt" ] || python3 "$root/tools/bench/tile.py" "$out/p30000.txt" 2 2 3 "$out/p360000.txt"
[ -f "$out/p960000.txt" ] || python3 "$root/tools/bench/tile.py" "$out/p30000.txt" 4 4 2 "$out/p960000.txt"
# Timed steps and warm-up of the table in docs/benchmarks.md.
declare -A STEPS=([10000]=3000 [30000]=1000 [120000]=300 [360000]=100 [960000]=40)
declare -A WARM=([10000]=200 [30000]=100 [120000]=30 [360000]=10 [960000]=5)
raw=$out/raw.txt
: > "$raw"
for rep in $(seq "$REPS"); do
  for n in 10000 30000 120000 360000 960000; do
    for t in $THREADS; do
      line=$( { /usr/bin/time -f "maxrss_kb=%M" "$bin" bench --packing "$out/p$n.txt" \
                  --steps "${STEPS[$n]}" --warmup "${WARM[$n]}" --threads "$t" --dt 2e-6; } 2>&1 \
              | grep -E "particle_steps_per_s|maxrss_kb" | tr '\n' ' ')
      echo "rep=$rep n=$n threads=$t $line" | tee -a "$raw"
    done
  done
done
python3 - "$raw" <<'PY'
import re, statistics, sys
rows = {}
for line in open(sys.argv[1]):
    n = int(re.search(r"n=(\d+)", line).group(1)); t = int(re.search(r"threads=(\d+)", line).group(1))
    p = float(re.search(r"particle_steps_per_s=([0-9.eE+-]+)", line).group(1))
    z = float(re.search(r"contacts_per_particle=([0-9.]+)", line).group(1))
    m = int(re.search(r"maxrss_kb=(\d+)", line).group(1))
    rows.setdefault((n, t), []).append((p, z, m))
print("| spheres | threads | M particle-steps/s (median) | runs | contacts/particle | peak RSS (MB) | RSS/N (bytes) |")
print("|---|---|---|---|---|---|---|")
for (n, t), v in sorted(rows.items()):
    p = statistics.median(x[0] for x in v); z = v[0][1]; m = max(x[2] for x in v)
    print(f"| {n} | {t} | {p/1e6:.2f} | {', '.join(f'{x[0]/1e6:.2f}' for x in v)} | {z:.2f} | {m/1024:.0f} | {m*1024/n:.0f} |")
sizes = sorted({n for n, _ in rows})
for a, b in zip(sizes, sizes[1:]):
    ma = max(x[2] for x in rows[(a, min(t for n, t in rows if n == a))])
    mb = max(x[2] for x in rows[(b, min(t for n, t in rows if n == b))])
    print(f"slope {a} -> {b}: {(mb - ma) * 1024 / (b - a):.0f} bytes per added sphere")
PY
