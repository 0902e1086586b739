#!/usr/bin/env bash
# A single-node Slurm on this machine, for the sweep's Slurm test (tests/sweep.rs) and for trying
# `frostdem sweep --slurm` by hand. Debian/Ubuntu, as root. See docs/cluster.md.
#
#   bash .ci/slurm-setup.sh          # install (if needed), configure, start munged, slurmctld, slurmd
#   bash .ci/slurm-setup.sh stop     # stop the daemons this script started (by their pid files)
#
# It writes /etc/slurm/slurm.conf for this host (its name, CPUs and memory from `slurmd -C`), one
# partition `debug` holding the node, no accounting, no cgroups (works in a container), and keeps
# Slurm's state under /var/spool/frostdem-slurm. .ci/run calls it (non-fatally).
set -euo pipefail

STATE=/var/spool/frostdem-slurm
RUN=/run/frostdem-slurm

stop() {
    for pidfile in "$RUN/slurmd.pid" "$RUN/slurmctld.pid" "$RUN/munged.pid"; do
        if [[ -s $pidfile ]]; then
            pid=$(cat "$pidfile")
            if kill -0 "$pid" 2>/dev/null; then
                kill "$pid" || true
                for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
            fi
            rm -f "$pidfile"
        fi
    done
}

if [[ ${1:-} == stop ]]; then
    stop
    echo "slurm-setup: stopped"
    exit 0
fi

if [[ $(id -u) -ne 0 ]]; then
    echo "slurm-setup: must run as root (it installs packages and starts daemons)" >&2
    exit 2
fi

started=$(date +%s)
if ! command -v slurmctld >/dev/null || ! command -v munged >/dev/null; then
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq
    apt-get install -y -qq slurm-wlm munge >/dev/null
fi

host=$(hostname -s)
# `slurmd -C` prints this node's line: NodeName=... CPUs=... RealMemory=...
node_line=$(slurmd -C | head -n 1)
cpus=$(sed -n 's/.*CPUs=\([0-9]*\).*/\1/p' <<<"$node_line")
mem=$(sed -n 's/.*RealMemory=\([0-9]*\).*/\1/p' <<<"$node_line")
# Leave a little memory to the OS so the node is not drained for having less than configured.
mem=$((mem * 95 / 100))

mkdir -p "$STATE/ctld" "$STATE/d" "$RUN" /var/log/slurm /etc/slurm
cat >/etc/slurm/slurm.conf <<EOF
# Written by FrostDEM's .ci/slurm-setup.sh: a single-node cluster on $host.
ClusterName=frostdem-local
SlurmctldHost=$host
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
StateSaveLocation=$STATE/ctld
SlurmdSpoolDir=$STATE/d
SlurmctldPidFile=$RUN/slurmctld.pid
SlurmdPidFile=$RUN/slurmd.pid
SlurmctldLogFile=/var/log/slurm/slurmctld.log
SlurmdLogFile=/var/log/slurm/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
MpiDefault=none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
ReturnToService=2
SlurmctldTimeout=30
SlurmdTimeout=30
InactiveLimit=0
MinJobAge=300
KillWait=5
Waittime=0
MaxArraySize=10001
NodeName=$host CPUs=$cpus RealMemory=$mem State=UNKNOWN
PartitionName=debug Nodes=$host Default=YES MaxTime=INFINITE State=UP DefMemPerCPU=1024
EOF

# munge: a key readable by the munge user only, then the daemon.
if [[ ! -s /etc/munge/munge.key ]]; then
    dd if=/dev/urandom of=/etc/munge/munge.key bs=1024 count=1 status=none
fi
chown munge:munge /etc/munge/munge.key
chmod 400 /etc/munge/munge.key
mkdir -p /run/munge /var/log/munge /var/lib/munge
chown munge:munge /run/munge /var/log/munge /var/lib/munge
if ! munge -n >/dev/null 2>&1; then
    runuser -u munge -- /usr/sbin/munged --pid-file=/run/munge/munged.pid
    cp /run/munge/munged.pid "$RUN/munged.pid"
    for _ in $(seq 50); do munge -n >/dev/null 2>&1 && break; sleep 0.1; done
fi

if ! scontrol ping 2>/dev/null | grep -q UP; then
    /usr/sbin/slurmctld
fi
if ! pgrep -F "$RUN/slurmd.pid" >/dev/null 2>&1; then
    /usr/sbin/slurmd
fi

# Wait until the node accepts jobs.
for _ in $(seq 100); do
    state=$(sinfo -h -n "$host" -o %T 2>/dev/null || true)
    if [[ $state == idle* || $state == mixed* ]]; then
        break
    fi
    sleep 0.2
done
state=$(sinfo -h -n "$host" -o %T 2>/dev/null || true)
if [[ $state != idle* && $state != mixed* ]]; then
    scontrol update NodeName="$host" State=RESUME >/dev/null 2>&1 || true
    sleep 1
    state=$(sinfo -h -n "$host" -o %T 2>/dev/null || true)
fi
echo "slurm-setup: node $host ($cpus CPUs, $mem MB) is ${state:-unknown}; $(($(date +%s) - started)) s"
[[ $state == idle* || $state == mixed* ]]
