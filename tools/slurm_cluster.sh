#!/usr/bin/env bash
# A throw-away single-node SLURM cluster (munged + slurmctld + slurmd, no accounting
# database), for testing the workflow's SLURM profile on one machine without systemd.
#
#   bash tools/slurm_cluster.sh install        # apt-get the Debian packages (root); exit 3 if impossible
#   bash tools/slurm_cluster.sh start DIR      # write DIR/slurm.conf, start the daemons, wait for `srun true`
#   bash tools/slurm_cluster.sh stop DIR       # stop the daemons started in DIR, by process id
#   bash tools/slurm_cluster.sh env DIR        # print `export SLURM_CONF=... PATH=DIR/bin:$PATH`
#
# Everything (config, munge key and socket, state, spool, logs, pid files) lives under DIR;
# nothing under /etc is written, so a host's own SLURM or munge is not touched.  Clients
# find the cluster through SLURM_CONF=DIR/slurm.conf, or through the wrappers in DIR/bin
# (put it first on PATH: jobs need them, see below).  The daemons run as root
# (SlurmUser=root, SlurmdUser=root).  Accounting is off (AccountingStorageType=none):
# submit with `--slurm-status-command squeue`; MinJobAge=600 keeps finished jobs visible
# to squeue long enough (the plugin wants at least 3x its initial status-check delay).
# Every job is written to the job completion log DIR/log/jobcomp.log (jobcomp/filetxt).
#
# Environment: SLURM_CTLD_PORT (default 6817), SLURMD_PORT (default 6818), SLURM_CPUS
# (default: all), SLURM_MEM_MB (the node's RealMemory; default: MemTotal - 1024 MB),
# SLURM_START_TIMEOUT (seconds to wait for the node, default 60).
set -euo pipefail

PACKAGES=(slurmctld slurmd slurm-client munge)
NODE=uastprnode

die() { echo "slurm_cluster.sh: $*" >&2; exit 1; }

have_binaries() {
    command -v slurmctld >/dev/null && command -v slurmd >/dev/null \
        && command -v sbatch >/dev/null && command -v munged >/dev/null
}

cmd_install() {
    if have_binaries; then
        echo "slurm_cluster.sh: SLURM and munge already installed"
        return 0
    fi
    if [[ $(id -u) -ne 0 ]]; then
        echo "slurm_cluster.sh: not root, cannot apt-get install ${PACKAGES[*]}" >&2
        exit 3
    fi
    command -v apt-get >/dev/null || { echo "slurm_cluster.sh: no apt-get on this machine" >&2; exit 3; }
    export DEBIAN_FRONTEND=noninteractive
    # policy-rc.d: never let the packages' maintainer scripts start daemons themselves.
    local policy=/usr/sbin/policy-rc.d created_policy=0
    if [[ ! -e $policy ]]; then
        printf '#!/bin/sh\nexit 101\n' >"$policy" && chmod 755 "$policy" && created_policy=1
    fi
    local rc=0
    if ! apt-get install -y -q --no-install-recommends "${PACKAGES[@]}" >/tmp/slurm_cluster_apt.log 2>&1; then
        # The package lists may be missing or stale (a fresh container): update once, retry.
        if ! { apt-get update -q >>/tmp/slurm_cluster_apt.log 2>&1 \
               && apt-get install -y -q --no-install-recommends "${PACKAGES[@]}" >>/tmp/slurm_cluster_apt.log 2>&1; }; then
            rc=3
        fi
    fi
    [[ $created_policy -eq 1 ]] && rm -f "$policy"
    if [[ $rc -ne 0 ]] || ! have_binaries; then
        echo "slurm_cluster.sh: apt-get install ${PACKAGES[*]} failed (see /tmp/slurm_cluster_apt.log):" >&2
        tail -n 5 /tmp/slurm_cluster_apt.log >&2 || true
        exit 3
    fi
    echo "slurm_cluster.sh: installed ${PACKAGES[*]}"
}

wait_for_file() {  # path timeout_s
    local i
    for ((i = 0; i < $2 * 10; i++)); do
        [[ -e $1 ]] && return 0
        sleep 0.1
    done
    return 1
}

# start_daemon NAME LOGFILE COMMAND...: run in the foreground mode, in the background; pid to DIR/NAME.pid
start_daemon() {
    local name=$1 log=$2
    shift 2
    "$@" >"$log" 2>&1 </dev/null &
    echo $! >"$DIR/$name.pid"
}

cmd_start() {
    have_binaries || die "SLURM or munge not installed (run: bash tools/slurm_cluster.sh install)"
    mkdir -p "$DIR"
    DIR=$(cd "$DIR" && pwd)
    for f in munged slurmctld slurmd; do
        if [[ -s $DIR/$f.pid ]] && kill -0 "$(cat "$DIR/$f.pid")" 2>/dev/null; then
            die "$f already running from $DIR (pid $(cat "$DIR/$f.pid")); stop it first"
        fi
    done
    local ctld_port=${SLURM_CTLD_PORT:-6817} slurmd_port=${SLURMD_PORT:-6818}
    local cpus=${SLURM_CPUS:-$(nproc)}
    local mem_total_mb=$(($(awk '/^MemTotal:/ {print $2}' /proc/meminfo) / 1024))
    local mem_mb=${SLURM_MEM_MB:-$((mem_total_mb - 1024))}
    # Default memory per CPU: the node's memory shared among its CPUs, so that a job
    # without --mem does not reserve the whole node.
    local def_mem=$((mem_mb / cpus))
    mkdir -p "$DIR"/{munge,state,spool,log}
    chmod 700 "$DIR/munge"

    # munge: own key, socket, pid and log, under DIR.
    if [[ ! -s $DIR/munge/munge.key ]]; then
        dd if=/dev/urandom of="$DIR/munge/munge.key" bs=1024 count=1 status=none
        chmod 400 "$DIR/munge/munge.key"
    fi
    local sock=$DIR/munge/munge.socket
    start_daemon munged "$DIR/log/munged.out" munged -F --force \
        --key-file="$DIR/munge/munge.key" --socket="$sock" \
        --pid-file="$DIR/munge/munged.pid" --log-file="$DIR/log/munged.log" \
        --seed-file="$DIR/munge/munged.seed"
    wait_for_file "$sock" 20 || { cat "$DIR/log/munged.out" >&2; die "munged did not start"; }

    cat >"$DIR/slurm.conf" <<EOF
# Written by tools/slurm_cluster.sh: a single-node test cluster, no accounting.
ClusterName=uastpr
SlurmctldHost=localhost(127.0.0.1)
SlurmctldPort=$ctld_port
SlurmdPort=$slurmd_port
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$sock
StateSaveLocation=$DIR/state
SlurmdSpoolDir=$DIR/spool
SlurmctldPidFile=$DIR/slurmctld.daemon.pid
SlurmdPidFile=$DIR/slurmd.daemon.pid
SlurmctldLogFile=$DIR/log/slurmctld.log
SlurmdLogFile=$DIR/log/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
MpiDefault=none
SwitchType=switch/none
MailProg=/bin/true
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU_Memory
DefMemPerCPU=$def_mem
ReturnToService=2
SlurmctldTimeout=30
SlurmdTimeout=30
InactiveLimit=0
KillWait=5
MinJobAge=600
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
JobCompType=jobcomp/filetxt
JobCompLoc=$DIR/log/jobcomp.log
NodeName=$NODE NodeAddr=127.0.0.1 NodeHostname=$NODE CPUs=$cpus RealMemory=$mem_mb State=UNKNOWN
PartitionName=debug Nodes=$NODE Default=YES MaxTime=INFINITE State=UP
EOF
    # Client wrappers that carry SLURM_CONF: the plugin's job step (slurm-jobstep) drops
    # every SLURM_* variable before its nested `srun`, so inside a job only PATH finds
    # this cluster's configuration (nothing is written to /etc/slurm).
    mkdir -p "$DIR/bin"
    local c real
    for c in sbatch srun salloc squeue scancel scontrol sinfo sacct sacctmgr sshare sstat sprio; do
        real=$(command -v "$c") || continue
        printf '#!/bin/sh\nSLURM_CONF=%q exec %q "$@"\n' "$DIR/slurm.conf" "$real" >"$DIR/bin/$c"
        chmod 755 "$DIR/bin/$c"
    done
    export SLURM_CONF=$DIR/slurm.conf
    start_daemon slurmctld "$DIR/log/slurmctld.out" slurmctld -D -i -f "$SLURM_CONF"
    start_daemon slurmd "$DIR/log/slurmd.out" slurmd -D -N "$NODE" -f "$SLURM_CONF"

    # The node can show "idle" in sinfo before it has registered: wait on a real job step.
    local timeout=${SLURM_START_TIMEOUT:-60} t0=$SECONDS
    until timeout 15 srun -N1 -n1 -t 1 --mem=10 true >/dev/null 2>&1; do
        for f in munged slurmctld slurmd; do
            kill -0 "$(cat "$DIR/$f.pid")" 2>/dev/null || {
                tail -n 20 "$DIR/log/$f.out" "$DIR/log/$f.log" >&2 2>/dev/null || true
                die "$f exited during start-up (logs in $DIR/log)"
            }
        done
        if ((SECONDS - t0 > timeout)); then
            tail -n 20 "$DIR/log/slurmctld.log" "$DIR/log/slurmd.log" >&2 2>/dev/null || true
            die "node not ready after ${timeout}s (logs in $DIR/log)"
        fi
        sleep 1
    done
    echo "slurm_cluster.sh: cluster up in $((SECONDS - t0)) s: node $NODE, $cpus CPUs, ${mem_mb} MB," \
        "ports $ctld_port/$slurmd_port; use: export SLURM_CONF=$SLURM_CONF PATH=$DIR/bin:\$PATH"
}

cmd_stop() {
    [[ -d $DIR ]] || return 0
    local f pid i
    # Cancel whatever is still queued or running on this cluster (its own SLURM_CONF),
    # so that no job step outlives slurmd; wait briefly for the steps to end.
    if [[ -s $DIR/slurmctld.pid ]] && kill -0 "$(cat "$DIR/slurmctld.pid")" 2>/dev/null; then
        export SLURM_CONF=$DIR/slurm.conf
        if [[ -n $(timeout 10 squeue -h -o %i 2>/dev/null) ]]; then
            timeout 10 scancel --full --quiet --user="$(id -un)" 2>/dev/null || true
            for ((i = 0; i < 30; i++)); do
                [[ -z $(timeout 5 squeue -h -t R,CG,PD -o %i 2>/dev/null) ]] && break
                sleep 0.5
            done
        fi
    fi
    # slurmd first, then the controller, then munge.
    for f in slurmd slurmctld munged; do
        [[ -s $DIR/$f.pid ]] || continue
        pid=$(cat "$DIR/$f.pid")
        if kill -0 "$pid" 2>/dev/null; then
            kill -TERM "$pid" 2>/dev/null || true
            for ((i = 0; i < 100; i++)); do
                kill -0 "$pid" 2>/dev/null || break
                sleep 0.1
            done
            kill -0 "$pid" 2>/dev/null && kill -KILL "$pid" 2>/dev/null || true
        fi
        rm -f "$DIR/$f.pid"
    done
    echo "slurm_cluster.sh: stopped the daemons of $DIR"
}

case ${1:-} in
    install) cmd_install ;;
    start | stop | env)
        [[ $# -eq 2 ]] || die "usage: $0 $1 DIR"
        DIR=$2
        case $1 in
            start) cmd_start ;;
            stop) cmd_stop ;;
            env) DIR=$(cd "$DIR" && pwd) && echo "export SLURM_CONF=$DIR/slurm.conf PATH=$DIR/bin:\$PATH" ;;
        esac
        ;;
    *) die "usage: $0 install | start DIR | stop DIR | env DIR" ;;
esac
