#!/usr/bin/env bash
# A one-node Slurm cluster on this machine, for the tests of `qgail reproduce --executor slurm`
# and for trying the executor without a cluster.
#
#   bash scripts/slurm-local.sh start    install slurm-wlm and munge if missing, write
#                                        /etc/slurm/slurm.conf for this host, start munged,
#                                        slurmctld and slurmd, wait until the node is idle
#   bash scripts/slurm-local.sh stop     stop the daemons this script started (by pid file)
#   bash scripts/slurm-local.sh status   print the daemons' pids and `sinfo`
#
# Idempotent: `start` on a running cluster only checks it. The state (pid files, spool, logs)
# lives in $QGAIL_SLURM_STATE (default /var/lib/qgail-slurm). No accounting database: jobs
# are followed with `squeue` and the run directories' own state.
set -euo pipefail

STATE=${QGAIL_SLURM_STATE:-/var/lib/qgail-slurm}
CONF=/etc/slurm/slurm.conf
WAIT_S=${QGAIL_SLURM_WAIT_S:-60}

die() {
    echo "slurm-local.sh: $*" >&2
    exit 1
}

# Run as root, through sudo when we are not root.
as_root() {
    if [ "$(id -u)" -eq 0 ]; then
        "$@"
    elif command -v sudo >/dev/null; then
        sudo "$@"
    else
        die "not root and no sudo: cannot run $*"
    fi
}

install_missing() {
    local need=()
    command -v slurmctld >/dev/null || need+=(slurm-wlm)
    command -v munged >/dev/null || need+=(munge)
    [ ${#need[@]} -eq 0 ] && return 0
    command -v apt-get >/dev/null || die "apt-get not found: install ${need[*]} by hand"
    echo "slurm-local.sh: installing ${need[*]}" >&2
    as_root apt-get update -qq || die "apt-get update failed"
    as_root env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
        "${need[@]}" >/dev/null || die "apt-get install ${need[*]} failed"
    command -v slurmctld >/dev/null && command -v munged >/dev/null ||
        die "slurmctld or munged still missing after installing ${need[*]}"
}

write_conf() {
    local host cpus mem_mb
    host=$(hostname -s)
    cpus=$(nproc)
    # 95 % of MemTotal, in MiB: slurmd drains a node that has less than it is said to have.
    mem_mb=$(awk '/^MemTotal:/ { printf "%d", $2 / 1024 * 0.95 }' /proc/meminfo)
    as_root mkdir -p /etc/slurm "$STATE/ctld" "$STATE/d" "$STATE/log"
    as_root tee "$CONF" >/dev/null <<EOF
# Written by qgail's scripts/slurm-local.sh: one node, this host.
ClusterName=qgail-local
SlurmctldHost=$host(127.0.0.1)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
StateSaveLocation=$STATE/ctld
SlurmdSpoolDir=$STATE/d
SlurmctldPidFile=$STATE/slurmctld.pid
SlurmdPidFile=$STATE/slurmd.pid
SlurmctldLogFile=$STATE/log/slurmctld.log
SlurmdLogFile=$STATE/log/slurmd.log
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/filetxt
JobCompLoc=$STATE/log/jobcomp.txt
ReturnToService=2
SchedulerType=sched/backfill
SchedulerParameters=sched_interval=2
KillWait=5
MinJobAge=300
MaxArraySize=100001
MaxJobCount=200000
NodeName=$host NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$mem_mb State=UNKNOWN
PartitionName=debug Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
}

alive() { # pid file
    [ -s "$1" ] && kill -0 "$(cat "$1")" 2>/dev/null
}

start_munge() {
    local pid=$STATE/munged.pid sock=/run/munge/munge.socket.2
    alive "$pid" && return 0
    as_root mkdir -p /etc/munge /var/lib/munge /var/log/munge /run/munge
    if [ ! -s /etc/munge/munge.key ]; then
        if command -v mungekey >/dev/null; then
            as_root mungekey --create --keyfile=/etc/munge/munge.key
        else
            as_root dd if=/dev/urandom of=/etc/munge/munge.key bs=1024 count=1 status=none
        fi
    fi
    # munged insists on owner-only permissions; run it as root (--force) like the daemons.
    as_root chown -R root:root /etc/munge /var/lib/munge /var/log/munge /run/munge
    as_root chmod 0700 /etc/munge /var/lib/munge /var/log/munge
    as_root chmod 0755 /run/munge
    as_root chmod 0400 /etc/munge/munge.key
    as_root munged --force --pid-file="$pid" --socket="$sock" ||
        die "munged did not start (see /var/log/munge/munged.log)"
}

node_state() {
    sinfo -h -N -n "$(hostname -s)" -o %T 2>/dev/null | head -n1 | tr -d '*~#!%$@^-'
}

start() {
    install_missing
    local t0
    t0=$(date +%s)
    if alive "$STATE/slurmctld.pid" && alive "$STATE/slurmd.pid" && [ "$(node_state)" = idle ]; then
        echo "slurm-local.sh: already running ($(hostname -s) idle)"
        return 0
    fi
    write_conf
    start_munge
    alive "$STATE/slurmctld.pid" || as_root slurmctld || die "slurmctld did not start (see $STATE/log/slurmctld.log)"
    alive "$STATE/slurmd.pid" || as_root slurmd || die "slurmd did not start (see $STATE/log/slurmd.log)"
    local state=""
    for _ in $(seq 1 "$WAIT_S"); do
        state=$(node_state || true)
        case $state in
            idle | mixed | allocated) break ;;
            down | drained | draining | drain | fail) as_root scontrol update nodename="$(hostname -s)" state=resume 2>/dev/null || true ;;
        esac
        sleep 1
    done
    case $state in
        idle | mixed | allocated) ;;
        *) die "node $(hostname -s) is '${state:-not listed}' after ${WAIT_S} s (logs in $STATE/log)" ;;
    esac
    echo "slurm-local.sh: $(hostname -s) $state after $(($(date +%s) - t0)) s"
}

stop_one() { # name pidfile
    local pid
    alive "$2" || return 0
    pid=$(cat "$2")
    as_root kill "$pid"
    for _ in $(seq 1 50); do
        kill -0 "$pid" 2>/dev/null || break
        sleep 0.1
    done
    kill -0 "$pid" 2>/dev/null && as_root kill -9 "$pid"
    as_root rm -f "$2"
    echo "slurm-local.sh: stopped $1 ($pid)"
}

stop() {
    stop_one slurmd "$STATE/slurmd.pid"
    stop_one slurmctld "$STATE/slurmctld.pid"
    stop_one munged "$STATE/munged.pid"
}

status() {
    local d
    for d in munged slurmctld slurmd; do
        if alive "$STATE/$d.pid"; then echo "$d: $(cat "$STATE/$d.pid")"; else echo "$d: not running"; fi
    done
    command -v sinfo >/dev/null && sinfo || true
}

case ${1:-} in
    start) start ;;
    stop) stop ;;
    status) status ;;
    *) die "usage: $0 start|stop|status" ;;
esac
