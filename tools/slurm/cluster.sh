#!/usr/bin/env bash
# A one-node Slurm cluster from Debian's packages, for the cluster test
# (tools/slurm/test.sh) and for trying `triax study --emit slurm` by hand.
# No systemd: munged, slurmctld and slurmd are started here, by hand, with a
# slurm.conf in WORK (proctrack/linuxproc, task/none, select/cons_tres,
# accounting off). Everything they write stays in WORK.
#
#   tools/slurm/cluster.sh start WORK   # installs the packages if missing
#   export SLURM_CONF=WORK/slurm.conf   # then sbatch, squeue, scontrol ...
#   tools/slurm/cluster.sh stop WORK    # stops the daemons, by PID
set -euo pipefail
what=${1:?start or stop}
work=$(realpath -m "${2:?a work folder}")

stop() {
    for d in slurmd slurmctld munged; do
        if [ -f "$work/$d.pid" ]; then
            pid=$(cat "$work/$d.pid")
            if kill "$pid" 2>/dev/null; then
                for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
                kill -9 "$pid" 2>/dev/null || true
                echo "stopped $d (PID $pid)"
            fi
            rm -f "$work/$d.pid"
        fi
    done
}

if [ "$what" = stop ]; then
    stop
    exit 0
fi
[ "$what" = start ] || { echo "usage: $0 start|stop WORK" >&2; exit 2; }

if ! command -v slurmctld >/dev/null || ! command -v slurmd >/dev/null \
    || ! command -v sbatch >/dev/null || ! command -v munged >/dev/null; then
    echo "installing slurmctld slurmd slurm-client munge (Debian packages)"
    export DEBIAN_FRONTEND=noninteractive
    sudo=""
    [ "$(id -u)" = 0 ] || sudo="sudo -E"
    $sudo apt-get update -q >/dev/null
    $sudo apt-get install -y -q slurmctld slurmd slurm-client munge >/dev/null
fi

mkdir -p "$work"/{munge,spool,state,logs}
# MUNGE: its own key, socket and files in WORK, run as root (--force).
dd if=/dev/urandom of="$work/munge/munge.key" bs=1024 count=1 status=none
chmod 400 "$work/munge/munge.key"
socket="$work/munge/munge.socket"
munged --force --key-file="$work/munge/munge.key" --socket="$socket" \
    --pid-file="$work/munged.pid" --log-file="$work/logs/munged.log" \
    --seed-file="$work/munge/munged.seed"
host=$(hostname -s)
node=$(slurmd -C | head -n 1)
cat > "$work/slurm.conf" <<CONF
ClusterName=triax-test
SlurmctldHost=$host
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$socket
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SchedulerType=sched/backfill
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
JobCompType=jobcomp/none
MpiDefault=none
ReturnToService=2
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmdSpoolDir=$work/spool
StateSaveLocation=$work/state
SlurmctldLogFile=$work/logs/slurmctld.log
SlurmdLogFile=$work/logs/slurmd.log
SlurmctldPort=6817
SlurmdPort=6818
MinJobAge=3600
KillWait=30
$node State=UNKNOWN
PartitionName=debug Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF="$work/slurm.conf"
slurmctld
slurmd
for _ in $(seq 100); do
    state=$(sinfo -h -o %T 2>/dev/null | head -n 1 || true)
    [ "$state" = idle ] && break
    sleep 0.2
done
if [ "$state" != idle ]; then
    echo "the Slurm node did not come up (state: ${state:-none}); logs in $work/logs" >&2
    tail -n 20 "$work"/logs/*.log >&2 || true
    stop
    exit 1
fi
echo "one-node Slurm up: node $host idle; export SLURM_CONF=$work/slurm.conf"
