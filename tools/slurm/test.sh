#!/usr/bin/env bash
# The cluster test (issue 22): a tiny three-test study through a real
# one-node Slurm (tools/slurm/cluster.sh) — `triax study --emit slurm`,
# submit.sh, one running task stopped with SIGTERM and requeued, the report
# job after the array — against the same study run locally: results.csv
# (but for its machine columns) and every test's timeseries.csv must be
# identical. Run by .ci/run; by hand: tools/slurm/test.sh [TRIAX_BINARY].
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
triax=$(realpath "${1:-$root/target/release/triax}")
work=$(mktemp -d /tmp/triax-slurm.XXXXXX)
cluster="$root/tools/slurm/cluster.sh"
trap '"$cluster" stop "$work/slurm"' EXIT
"$cluster" start "$work/slurm"
export SLURM_CONF="$work/slurm/slurm.conf"

# Checkpoints every 0.12 s of wall time, each made to take 1 s longer (a
# test hook: wall-clock only, the results do not change), so that a task is
# caught running.
cat > "$work/tiny.toml" <<'STUDY'
[study]
name = "tiny"
description = "Three tiny tests through Slurm."

[base]
specimen.diameter_mm = 30.0
specimen.height_mm = 60.0
specimen.gradation.diameter_mm = 6.0
test.final_axial_strain = 0.003
test.inertial_number = 2e-3
test.boundary = "rigid-cylinder"
run.max_steps_per_stage = 2000
run.snapshots = 0
run.record_every_axial_strain = 0.0005
run.checkpoint_every_min = 0.002

[vary]
group = "s3"
test.confining_pressure_kpa = [100.0, 150.0, 200.0]
STUDY

echo "== the study locally"
"$triax" study "$work/tiny.toml" --out "$work/local" --jobs 1 2> "$work/local.log"

echo "== the study through Slurm"
"$triax" study "$work/tiny.toml" --emit slurm --out "$work/cluster" --time 00:10:00 \
    --max-running 1
export TRIAX_TEST_CHECKPOINT_SLEEP_MS=1000
submitted=$(bash "$work/cluster/slurm/submit.sh")
echo "$submitted"
array=$(echo "$submitted" | sed -n 's/.*array job \([0-9]*\).*/\1/p')
report=$(echo "$submitted" | sed -n 's/.*report job \([0-9]*\).*/\1/p')
[ -n "$array" ] && [ -n "$report" ] || { echo "no job ids in: $submitted" >&2; exit 1; }
# Held, so that it cannot start between the kill and the requeue.
scontrol hold "$report"

state() { squeue -h -j "$1" -o %T 2>/dev/null | head -n 1; }
wait_for() { # what, command...
    local what=$1; shift
    for _ in $(seq 600); do "$@" && return 0; sleep 0.2; done
    echo "timed out waiting for $what" >&2
    squeue >&2 || true
    exit 1
}
task1="${array}_1"
test1="$work/cluster/s3-02-150"
wait_for "task 1 running its test" \
    bash -c "[ \"\$(squeue -h -j $task1 -o %T 2>/dev/null)\" = RUNNING ] && grep -q 'stage settle' '$test1/log.txt' 2>/dev/null"
echo "== SIGTERM to the running task $task1"
scancel --signal=TERM --full "$task1"
wait_for "task 1 to stop" bash -c "[ \"\$(squeue -h -j $task1 -o %T 2>/dev/null)\" != RUNNING ]"
grep -q '"status": "interrupted"' "$test1/triax-run.json" \
    || { echo "task 1 did not leave an interrupted test:" >&2; cat "$test1/triax-run.json" >&2; exit 1; }
grep -q 'interrupted (SIGTERM)' "$test1/log.txt"
echo "task 1 stopped with a checkpoint: $(grep -o 'interrupted (SIGTERM) at step [0-9]*' "$test1/log.txt")"
echo "== requeue $task1"
wait_for "task 1 to be requeueable" bash -c "scontrol requeue $task1 2>/dev/null"
# A requeued job waits for a begin time some minutes away: now.
scontrol update jobid="$task1" StartTime=now
scontrol release "$report"
wait_for "the report job" bash -c "[ -z \"\$(squeue -h -j $array,$report 2>/dev/null)\" ]"
grep -q "resuming from its checkpoint" "$work/cluster/slurm/logs/task-1.out" \
    || { echo "the requeued task did not resume:" >&2; cat "$work/cluster/slurm/logs/task-1.out" >&2; exit 1; }
grep -q "3 of 3 tests finished" "$work/cluster/slurm/logs/report.out" \
    || { echo "report:" >&2; cat "$work/cluster/slurm/logs/report.out" >&2; exit 1; }

echo "== compare with the local study"
# results.csv without the machine's columns (wall time, threads).
strip() {
    python3 - "$1" <<'PY'
import csv, sys
rows = list(csv.reader(open(sys.argv[1])))
drop = {i for i, c in enumerate(rows[0]) if c in ("wall_time_s", "threads")}
for r in rows:
    print(",".join(c for i, c in enumerate(r) if i not in drop))
PY
}
cmp <(strip "$work/local/results.csv") <(strip "$work/cluster/results.csv")
for t in s3-01-100 s3-02-150 s3-03-200; do
    cmp "$work/local/$t/timeseries.csv" "$work/cluster/$t/timeseries.csv"
done
echo "slurm test passed: array job $array, report job $report; results.csv and 3 timeseries.csv identical to the local study's ($work)"
