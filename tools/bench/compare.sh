#!/bin/bash
# Side-by-side throughput of triax and its peers (LAMMPS, LIGGGHTS, YADE) on
# the peer benchmark scene of shared/peers/, on this machine, interleaved
# (every configuration once per round, REPS rounds) so that the noise of a
# shared machine hits all codes alike. Prints a table of medians and the
# ratios triax/peer; the raw results go to $OUTDIR/raw.txt. Each round also
# runs two one-thread triax runs at once (code=triax-x2, the sum of their
# rates): what the host gives two independent processes at that moment,
# against which the two-thread scaling of every code is read. Every triax
# run's whole output (its stage seconds) is kept in $OUTDIR/triax-stages.txt.
#
# usage: tools/bench/compare.sh [OUTDIR]
# environment (defaults in brackets):
#   PACKS        packings, sizes in shared/peers/data/packing_N.txt [10000 30000]
#   REPS         rounds [3]
#   STEPS_10000  timed steps for the 10k packing [4000]; STEPS_30000 [2000]
#   YADE_STEPS_10000 / YADE_STEPS_30000  YADE is ~5x slower: fewer steps [1000 / 500]
#   CODES        subset of: triax lammps liggghts yade [all]
#   DT           time step [2e-6]
#   TRIAX_BIN    a built `triax` binary to use as is (skips the build)
#   PAIRED       1: the two one-thread triax runs at once in each round [1]; 0: not
set -u
root=$(cd "$(dirname "$0")/../.." && pwd)
peers=${PEERS:-$(cd "$root/../shared/peers" 2>/dev/null && pwd)}
[ -d "$peers" ] || { echo "no peers folder (set PEERS)"; exit 1; }
outdir=${1:-$root/target/bench-compare}
mkdir -p "$outdir"
raw=$outdir/raw.txt
: > "$raw"
: > "$outdir/triax-stages.txt"
PACKS=${PACKS:-10000 30000}
REPS=${REPS:-3}
DT=${DT:-2e-6}
CODES=${CODES:-triax lammps liggghts yade}
PAIRED=${PAIRED:-1}
declare -A STEPS=([10000]=${STEPS_10000:-4000} [30000]=${STEPS_30000:-2000})
declare -A YSTEPS=([10000]=${YADE_STEPS_10000:-1000} [30000]=${YADE_STEPS_30000:-500})

# triax: the CLI's `bench` subcommand. The binary is copied so that a
# rebuild by someone else during the hour this takes cannot change what is
# measured.
cd "$root"
bin=$outdir/triax-bin
mode=example
if [ -n "${TRIAX_BIN:-}" ]; then
  cp "$TRIAX_BIN" "$bin"; mode=cli
elif cargo build --release -q -p triax 2>/dev/null && ./target/release/triax bench --help 2>/dev/null | grep -q -- --packing; then
  cp target/release/triax "$bin"; mode=cli
else
  echo "cannot build triax (cargo build --release -p triax)"; exit 1
fi
echo "triax runner: $mode ($(git -C "$root" rev-parse --short HEAD), $(git -C "$root" status --porcelain -uno | wc -l) modified files)" | tee -a "$raw"

bench_cli() { # pack steps threads outfile: one `triax bench` run, its output kept
  "$bin" bench --packing "$1" --steps "$2" --threads "$3" --dt "$DT" > "$4" 2>&1
}
result_cli() { # outfile of bench_cli -> psteps=... z=...
  tail -1 "$1" | sed -E 's/particle_steps_per_s=([0-9.eE+-]+) contacts_per_particle=([0-9.]+).*/psteps=\1 z=\2/'
}
run_triax() { # pack steps threads round
  local out
  if [ $mode = cli ]; then
    bench_cli "$1" "$2" "$3" "$outdir/last_triax_$3.txt"
    { echo "== $(basename "$1") threads=$3 rep=$4"; cat "$outdir/last_triax_$3.txt"; } >> "$outdir/triax-stages.txt"
    result_cli "$outdir/last_triax_$3.txt"
  else
    out=$("$bin" "$1" "$2" "$3" 2>&1)
    echo "$out" > "$outdir/last_triax_$3.txt"
    echo "$out" | head -1 | sed -E 's/^([0-9.eE+-]+) psteps\/s.*/psteps=\1 z=nan/'
  fi
}
run_triax_pair() { # pack steps: two one-thread runs at once, their rates summed
  bench_cli "$1" "$2" 1 "$outdir/last_pair_a.txt" &
  local pid=$! a b
  bench_cli "$1" "$2" 1 "$outdir/last_pair_b.txt"
  wait "$pid"
  a=$(result_cli "$outdir/last_pair_a.txt" | sed -nE 's/^psteps=([0-9]+) .*/\1/p')
  b=$(result_cli "$outdir/last_pair_b.txt" | sed -nE 's/^psteps=([0-9]+) .*/\1/p')
  if [ -n "$a" ] && [ -n "$b" ]; then echo "psteps=$((a + b)) z=nan"; else echo "psteps=nan z=nan"; fi
}
run_peer() { # code pack steps np
  local line
  case $1 in
    lammps) line=$(bash "$peers/bench_lammps.sh" "$2" "$3" "$4" "$DT" 2>&1 | grep '^RESULT') ;;
    liggghts) line=$(bash "$peers/bench_liggghts.sh" "$2" "$3" "$4" "$DT" 2>&1 | grep '^RESULT') ;;
    yade) line=$(cd "$peers" && yade -n -x -j"$4" bench_yade.py "$2" "$3" frictmat 0.05 "$DT" 2>&1 | grep '^RESULT') ;;
  esac
  [ -n "$line" ] || { echo "psteps=nan z=nan"; return; }
  local p z
  p=$(echo "$line" | sed -E 's/.*psteps_per_s=([0-9.eE+-]+).*/\1/')
  z=$(echo "$line" | sed -E 's/.*z_ss_end=([0-9.]+).*/\1/')
  echo "psteps=$p z=$z"
}

for n in $PACKS; do
  pack=$peers/data/packing_$n.txt
  [ -f "$pack" ] || { echo "missing $pack"; continue; }
  for rep in $(seq 1 "$REPS"); do
    for code in $CODES; do
      for np in 1 2; do
        steps=${STEPS[$n]}
        [ $code = yade ] && steps=${YSTEPS[$n]}
        t0=$(date +%s.%N)
        if [ $code = triax ]; then r=$(run_triax "$pack" "$steps" "$np" "$rep"); else r=$(run_peer $code "$pack" "$steps" "$np"); fi
        t1=$(date +%s.%N)
        line="RUN n=$n code=$code np=$np rep=$rep steps=$steps $r wall=$(echo "$t1 - $t0" | bc)"
        echo "$line" | tee -a "$raw"
      done
      if [ $code = triax ] && [ "$PAIRED" = 1 ] && [ $mode = cli ]; then
        steps=${STEPS[$n]}
        t0=$(date +%s.%N)
        r=$(run_triax_pair "$pack" "$steps")
        t1=$(date +%s.%N)
        line="RUN n=$n code=triax-x2 np=2 rep=$rep steps=$steps $r wall=$(echo "$t1 - $t0" | bc)"
        echo "$line" | tee -a "$raw"
      fi
    done
  done
done

python3 "$root/tools/bench/summarise.py" "$raw" | tee "$outdir/summary.md"
