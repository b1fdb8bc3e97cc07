#!/usr/bin/env bash
# A single-node Slurm on localhost, in a folder of its own, for testing `feldspar study submit
# --slurm` against a real scheduler (crates/feldspar-cli/tests/study_slurm.rs, docs/studies.md).
#
#   scripts/slurm-local.sh start DIR   munged, slurmctld and slurmd with everything in DIR
#                                      (key, state, spool, logs, slurm.conf); prints the
#                                      `export SLURM_CONF=...` line for the clients
#   scripts/slurm-local.sh stop DIR    stops exactly the daemons that `start DIR` started
#
# Needs Debian's munge, slurmctld, slurmd and slurm-client (.ci/run installs them) and root
# (SlurmUser=root); nothing under /etc is read or written. The node is `hostname -s` with 2
# CPUs, the partition `debug`; the ports are the first free ones from 16817.
set -euo pipefail
export PATH="/usr/sbin:/usr/bin:/sbin:/bin:$PATH"

usage() {
    echo "usage: $0 start DIR | stop DIR" >&2
    exit 2
}

# PID file of a daemon we started, DIR/pids/NAME
pidfile() { echo "$1/pids/$2"; }

# whether PID is alive and still the daemon we started (its command line names DIR)
ours() {
    local pid=$1 dir=$2
    [ -r "/proc/$pid/cmdline" ] && tr '\0' ' ' < "/proc/$pid/cmdline" | grep -qF -- "$dir/"
}

# stop DIR: TERM to each recorded daemon, KILL after 10 s, slurmd first and munged last
stop() {
    local dir=$1 name pid t
    for name in slurmd slurmctld munged; do
        local f
        f=$(pidfile "$dir" "$name")
        [ -f "$f" ] || continue
        pid=$(cat "$f")
        if [[ "$pid" =~ ^[0-9]+$ ]] && ours "$pid" "$dir"; then
            kill -TERM "$pid" 2>/dev/null || true
            for t in $(seq 100); do
                ours "$pid" "$dir" || break
                sleep 0.1
            done
            if ours "$pid" "$dir"; then
                echo "$name ($pid) still running after 10 s: SIGKILL" >&2
                kill -KILL "$pid" 2>/dev/null || true
            fi
        fi
        rm -f "$f"
    done
}

# free TCP port on 127.0.0.1 at or after $1 (nothing accepts a connection there)
free_port() {
    local p=$1
    while (exec 3<>"/dev/tcp/127.0.0.1/$p") 2>/dev/null; do
        p=$((p + 1))
    done
    echo "$p"
}

# fail DIR MESSAGE: print MESSAGE and the logs' tails and exit 1 (start's EXIT trap stops what
# started)
fail() {
    local dir=$1
    shift
    echo "slurm-local: $*" >&2
    for l in "$dir"/log/*.log; do
        [ -f "$l" ] || continue
        echo "--- $l" >&2
        tail -n 20 "$l" >&2
    done
    exit 1
}

# the folder that `start` is bringing up: on any failure or signal before the node is idle,
# the EXIT trap stops the daemons started so far
STARTING=
on_exit() {
    local rc=$?
    if [ -n "$STARTING" ] && [ "$rc" -ne 0 ]; then
        stop "$STARTING"
    fi
}
trap on_exit EXIT
trap 'exit 130' INT TERM
trap 'exit 141' PIPE

# wait_for PATTERN SECONDS PID COMMAND...: until COMMAND prints a line matching PATTERN; fails
# after SECONDS, or as soon as the daemon PID has exited
wait_for() {
    local want=$1 secs=$2 pid=$3
    shift 3
    local end=$((SECONDS + secs))
    while [ "$SECONDS" -lt "$end" ]; do
        if "$@" 2>/dev/null | grep -qE -- "$want"; then
            return 0
        fi
        # gone, or a zombie (an empty command line)
        [ -n "$({ tr -d '\0' < "/proc/$pid/cmdline"; } 2>/dev/null)" ] || return 1
        sleep 0.1
    done
    return 1
}

start() {
    local dir=$1
    for p in munged munge unmunge slurmctld slurmd sinfo scontrol; do
        command -v "$p" >/dev/null || {
            echo "slurm-local: $p not found (apt-get install munge slurmctld slurmd slurm-client)" >&2
            exit 1
        }
    done
    mkdir -p "$dir"
    dir=$(cd "$dir" && pwd)
    for name in munged slurmctld slurmd; do
        if [ -f "$(pidfile "$dir" "$name")" ]; then
            echo "slurm-local: $dir already has a $name (run stop first)" >&2
            exit 1
        fi
    done
    STARTING=$dir
    mkdir -p "$dir/pids" "$dir/log" "$dir/state" "$dir/spool" "$dir/munge"
    chmod 700 "$dir/munge"
    local host
    host=$(hostname -s)

    # munged with a key of our own
    local key="$dir/munge/munge.key" sock="$dir/munge/munge.socket"
    if [ "${#sock}" -gt 100 ]; then
        fail "$dir" "$sock: too long for a Unix socket (108 bytes at most); use a shorter DIR"
    fi
    rm -f "$key"
    head -c 1024 /dev/urandom > "$key"
    chmod 0400 "$key"
    munged --foreground --force --key-file="$key" --socket="$sock" \
        --pid-file="$dir/munge/munged.pid" --log-file="$dir/log/munged.log" \
        --seed-file="$dir/munge/munged.seed" < /dev/null > "$dir/log/munged.out" 2>&1 &
    echo $! > "$(pidfile "$dir" munged)"
    munge_ok() { munge -n -S "$sock" | unmunge -S "$sock"; }
    wait_for "STATUS: *Success" 30 "$(cat "$(pidfile "$dir" munged)")" munge_ok ||
        fail "$dir" "munged did not answer on $sock within 30 s (or it exited)"

    local ctld_port slurmd_port
    ctld_port=$(free_port 16817)
    slurmd_port=$(free_port $((ctld_port + 1)))
    local conf="$dir/slurm.conf"
    cat > "$conf" <<EOF
# written by scripts/slurm-local.sh: a single-node cluster in $dir
ClusterName=feldspar-local
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=$ctld_port
SlurmdPort=$slurmd_port
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$sock
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/state/slurmctld.pid
SlurmdPidFile=$dir/spool/slurmd.pid
SlurmctldLogFile=$dir/log/slurmctld.log
SlurmdLogFile=$dir/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
SwitchType=switch/none
MpiDefault=none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SlurmdParameters=config_overrides
ReturnToService=2
MailProg=/bin/true
SchedulerParameters=batch_sched_delay=0
NodeName=$host NodeAddr=127.0.0.1 NodeHostname=$host CPUs=2 State=UNKNOWN
PartitionName=debug Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
    export SLURM_CONF="$conf"

    slurmctld -D -f "$conf" < /dev/null > "$dir/log/slurmctld.out" 2>&1 &
    echo $! > "$(pidfile "$dir" slurmctld)"
    wait_for "is UP" 30 "$(cat "$(pidfile "$dir" slurmctld)")" scontrol ping ||
        fail "$dir" "slurmctld not UP within 30 s (or it exited)"

    slurmd -D -f "$conf" -N "$host" < /dev/null > "$dir/log/slurmd.out" 2>&1 &
    echo $! > "$(pidfile "$dir" slurmd)"
    wait_for "^idle" 30 "$(cat "$(pidfile "$dir" slurmd)")" sinfo -h -N -o %T ||
        fail "$dir" "node $host not idle within 30 s (or slurmd exited)"

    STARTING=
    printf 'export SLURM_CONF=%q\nexport PATH=/usr/sbin:"$PATH"\n' "$conf" > "$dir/env.sh"
    echo "export SLURM_CONF=$conf"
}

[ $# -eq 2 ] || usage
case "$1" in
    start) start "$2" ;;
    stop)
        [ -d "$2" ] || exit 0
        stop "$(cd "$2" && pwd)"
        ;;
    *) usage ;;
esac
