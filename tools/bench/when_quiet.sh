#!/bin/bash
# Waits for a quiet spell of this (shared) host, then runs a command: every
# PAUSE seconds two one-thread `triax bench` runs on the 10k peer packing,
# and when both reach THRESHOLD particle-steps/s the command runs once (for
# instance tools/bench/compare.sh). Gives up at the epoch second UNTIL.
# Each probe is logged with the time and the load average.
#
#   UNTIL=$(( $(date +%s) + 5400 )) tools/bench/when_quiet.sh TRIAX_BIN COMMAND...
#   environment: THRESHOLD [15000000] (session 21's quiet host: 17.75 M/s),
#   PAUSE [100], PACKING [../shared/peers/data/packing_10000.txt]
set -u
root=$(cd "$(dirname "$0")/../.." && pwd)
bin=$1; shift
until=${UNTIL:?set UNTIL, the epoch second to give up at}
threshold=${THRESHOLD:-15000000}
pause=${PAUSE:-100}
pack=${PACKING:-$root/../shared/peers/data/packing_10000.txt}
probe() {
  "$bin" bench --packing "$pack" --dt 2e-6 --steps 1000 2>&1 \
    | grep -o 'particle_steps_per_s=[0-9]*' | cut -d= -f2
}
while [ "$(date +%s)" -lt "$until" ]; do
  a=$(probe); b=$(probe)
  echo "$(date -u +%T) probe ${a:-?} ${b:-?} load $(cut -d' ' -f1 /proc/loadavg)"
  if [ "${a:-0}" -ge "$threshold" ] && [ "${b:-0}" -ge "$threshold" ]; then
    echo "$(date -u +%T) quiet: $*"
    "$@"
    exit $?
  fi
  sleep "$pause"
done
echo "$(date -u +%T) no quiet spell before $(date -u -d @"$until" +%T)"
exit 1
