#!/bin/bash
# How much a neighbour on the other vCPU slows triax and LAMMPS (issue 19):
# `triax bench` and the LAMMPS scene on the 30k packing, one process pinned
# to vCPU 0, alone and beside a neighbour pinned to vCPU 1, ROUNDS
# interleaved rounds. Prints one line per round and case: particle-steps
# per second, and triax's contact and gather stages (seconds), whose ratio
# within one run says which stage the neighbour slows more.
#
#   tools/bench/cache_hog.sh TRIAX_BIN
# environment (defaults in brackets):
#   ROUNDS      rounds [3]
#   MB          the hog's buffer, megabytes [16]
#   STEPS       timed steps [2000]
#   NEIGHBOURS  the cases of each round, of: no (alone), yes (tools/bench/cache_hog.c
#               streaming through MB megabytes), triax (a second one-thread
#               `triax bench` on the same scene, what a second thread's work
#               does to the shared caches without sharing a step), two (no
#               neighbour: triax itself on two threads, unpinned, LAMMPS on
#               two processes) [no yes]
#   LAMMPS      1: time LAMMPS too [1]; 0: triax only
set -eu
root=$(cd "$(dirname "$0")/../.." && pwd)
peers=${PEERS:-$root/../shared/peers}
bin=$1
ROUNDS=${ROUNDS:-3}
MB=${MB:-16}
STEPS=${STEPS:-2000}
NEIGHBOURS=${NEIGHBOURS:-no yes}
LAMMPS=${LAMMPS:-1}
for hog in $NEIGHBOURS; do
  case $hog in
    no|yes|triax|two) ;;
    *) echo "NEIGHBOURS: '$hog' is not one of no, yes, triax, two"; exit 1 ;;
  esac
done
pack=$peers/data/packing_30000.txt
work=$(mktemp -d /tmp/cache_hog.XXXXXX)
cc -O2 -o "$work/hog" "$root/tools/bench/cache_hog.c"
stage() { # bench output, stage name -> seconds
  sed -nE "s/^$2 +([0-9.]+) .*/\1/p" "$1"
}
for r in $(seq "$ROUNDS"); do
  for hog in $NEIGHBOURS; do
    h=
    cpus=0 np=1
    case $hog in
      yes) taskset -c 1 "$work/hog" "$MB" & h=$!; sleep 0.5 ;;
      triax) taskset -c 1 "$bin" bench --packing "$pack" --steps $((STEPS * 10)) --threads 1 --dt 2e-6 \
               > /dev/null 2>&1 & h=$!; sleep 1.5 ;;
      two) cpus=0,1 np=2 ;;
    esac
    taskset -c $cpus "$bin" bench --packing "$pack" --steps "$STEPS" --threads $np --dt 2e-6 > "$work/out" 2>&1
    t=$(tail -1 "$work/out" | sed -E 's/.*particle_steps_per_s=([0-9.eE+-]+).*/\1/')
    c=$(stage "$work/out" "contact forces")
    g=$(stage "$work/out" "gather and integrate")
    l=-
    if [ "$LAMMPS" = 1 ]; then
      l=$(taskset -c $cpus bash "$peers/bench_lammps.sh" "$pack" "$STEPS" $np 2e-6 2>&1 \
          | grep '^RESULT' | sed -E 's/.*psteps_per_s=([0-9.eE+-]+).*/\1/')
    fi
    if [ -n "$h" ]; then kill "$h"; wait "$h" 2>/dev/null || true; fi
    echo "round=$r hog=$hog mb=$MB triax=$t contact_s=$c gather_s=$g lammps=$l" | tee -a "$work/lines"
  done
done
# Medians per case; each stage's time beside the neighbour over its time
# alone in the same round (so the host's drift between rounds cancels).
python3 - "$work/lines" <<'PY'
import statistics as st, sys
from collections import defaultdict
rows = defaultdict(dict)
for line in open(sys.argv[1]):
    f = dict(kv.split("=", 1) for kv in line.split())
    rows[f["hog"]][f["round"]] = f
med = lambda v: st.median(v) if v else float("nan")
print("\n| case | triax M/s | contact s | gather s | gather / contact | contact / alone | gather / alone | LAMMPS M/s |")
print("|---|---|---|---|---|---|---|---|")
alone = rows.get("no", {})
for case, rs in rows.items():
    v = list(rs.values())
    num = lambda k: [float(x[k]) for x in v]
    rel = lambda k: [float(rs[r][k]) / float(alone[r][k]) for r in rs if r in alone]
    lam = [float(x["lammps"]) for x in v if x["lammps"] not in ("-", "")]
    print("| %s | %.2f | %.3f | %.3f | %.3f | %.3f | %.3f | %s |" % (
        case, med(num("triax")) / 1e6, med(num("contact_s")), med(num("gather_s")),
        med([float(x["gather_s"]) / float(x["contact_s"]) for x in v]),
        med(rel("contact_s")), med(rel("gather_s")), "%.2f" % (med(lam) / 1e6) if lam else "–"))
PY
