#!/usr/bin/env bash
# A single-node Slurm cluster on this machine (controller and compute node on localhost), for
# CI and for trying deploy/slurm-campaign.sh by hand. Debian; run as root. Idempotent: it
# installs what is missing, (re)writes the configuration, starts whatever is not running and
# waits until the node takes jobs.
#
#   bash deploy/slurm/local-cluster.sh         # install, configure, start
#   bash deploy/slurm/local-cluster.sh stop    # stop slurmd, slurmctld and munged
#
# Needs no systemd: munged, slurmctld and slurmd are started directly as daemons.
set -euo pipefail

HERE=$(cd "$(dirname "$0")" && pwd)
CONF_IN=$HERE/slurm.conf.in
CONF_DIR=/etc/slurm
CONF=$CONF_DIR/slurm.conf
LOG_DIR=/var/log/slurm
CTLD_PID=/run/slurmctld.pid
SLURMD_PID=/run/slurmd.pid
MUNGE_PID=/run/munge/munged.pid
MUNGE_KEY=/etc/munge/munge.key
NODE=$(hostname -s)

say() { echo "local-cluster: $*"; }

die() {
    echo "local-cluster: error: $*" >&2
    for f in "$LOG_DIR/slurmctld.log" "$LOG_DIR/slurmd.log" /var/log/munge/munged.log; do
        if [ -s "$f" ]; then
            echo "---- last lines of $f" >&2
            tail -n 40 "$f" >&2
        fi
    done
    exit 1
}

# Whether process $2 is the daemon $1 and alive: not a zombie that nobody has reaped yet, and
# not another process that has taken the pid of a stale pid file.
is_daemon() {
    local state
    [ "$(cat "/proc/$2/comm" 2>/dev/null)" = "$1" ] || return 1
    state=$(sed -n 's/^State:[[:space:]]*\([A-Z]\).*/\1/p' "/proc/$2/status" 2>/dev/null)
    [ -n "$state" ] && [ "$state" != Z ] && [ "$state" != X ]
}

# The pid in the pid file $2, if that process is the daemon $1 and alive.
alive_pid() {
    local pid
    [ -s "$2" ] || return 1
    pid=$(cat "$2")
    [ -n "$pid" ] && is_daemon "$1" "$pid" && echo "$pid"
}

# Stop the daemon whose pid file is $2 (named $1): SIGTERM, then wait up to 20 s.
stop_daemon() {
    local name=$1 pidfile=$2 pid i
    if ! pid=$(alive_pid "$name" "$pidfile"); then
        say "$name is not running"
        return 0
    fi
    say "stopping $name (pid $pid)"
    kill "$pid"
    for i in $(seq 1 40); do
        is_daemon "$name" "$pid" || { rm -f "$pidfile"; return 0; }
        sleep 0.5
    done
    die "$name (pid $pid) did not stop within 20 s"
}

if [ "$(id -u)" -ne 0 ]; then
    echo "local-cluster: error: run as root (it installs packages and starts daemons)" >&2
    exit 1
fi

case "${1:-start}" in
start) ;;
stop)
    stop_daemon slurmd "$SLURMD_PID"
    stop_daemon slurmctld "$CTLD_PID"
    stop_daemon munged "$MUNGE_PID"
    exit 0
    ;;
*)
    echo "usage: $0 [start|stop]" >&2
    exit 2
    ;;
esac

# ---- packages
missing=()
for cmd in munged slurmctld slurmd sbatch; do
    command -v "$cmd" >/dev/null 2>&1 || missing+=("$cmd")
done
if [ ${#missing[@]} -gt 0 ]; then
    say "installing Slurm and MUNGE (missing: ${missing[*]})"
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
        slurmctld slurmd slurm-client munge
fi
say "$(slurmctld -V), $(munged --version 2>&1 | head -n 1)"

# ---- MUNGE: the key and the daemon (runs as the munge user)
id munge >/dev/null 2>&1 || die "the munge package did not create the munge user"
install -d -o munge -g munge -m 0700 /etc/munge /var/lib/munge /var/log/munge
install -d -o munge -g munge -m 0755 /run/munge
if [ ! -s "$MUNGE_KEY" ]; then
    say "creating $MUNGE_KEY"
    if command -v mungekey >/dev/null 2>&1; then
        mungekey --create --keyfile="$MUNGE_KEY"
    else
        dd if=/dev/urandom of="$MUNGE_KEY" bs=1024 count=1 status=none
    fi
fi
chown munge:munge "$MUNGE_KEY"
chmod 0400 "$MUNGE_KEY"
if alive_pid munged "$MUNGE_PID" >/dev/null; then
    say "munged is running"
else
    say "starting munged"
    runuser -u munge -- munged || die "munged did not start"
fi
for i in $(seq 1 20); do
    munge -n </dev/null | unmunge >/dev/null 2>&1 && break
    [ "$i" -lt 20 ] || die "munged does not answer (munge -n | unmunge fails)"
    sleep 0.5
done
say "munge credentials round-trip"

# ---- Slurm configuration for this node
cpus=$(nproc)
mem_total_mb=$(awk '/^MemTotal:/ { print int($2 / 1024) }' /proc/meminfo)
# Below the machine's memory, or slurmd reports it low and the node is drained.
memory_mb=$((mem_total_mb * 9 / 10))
install -d -m 0755 "$CONF_DIR" "$LOG_DIR"
install -d -m 0700 /var/spool/slurmctld /var/spool/slurmd
new_conf=$(sed -e "s/@HOST@/$NODE/g" -e "s/@CPUS@/$cpus/g" -e "s/@MEMORY_MB@/$memory_mb/g" \
    "$CONF_IN")
conf_changed=0
if [ ! -f "$CONF" ] || [ "$(cat "$CONF")" != "$new_conf" ]; then
    say "writing $CONF (node $NODE, $cpus CPUs, ${memory_mb} MB)"
    printf '%s\n' "$new_conf" >"$CONF"
    conf_changed=1
fi

# A running daemon keeps the configuration it read at start: restart it when that changed.
if [ "$conf_changed" -eq 1 ]; then
    stop_daemon slurmd "$SLURMD_PID"
    stop_daemon slurmctld "$CTLD_PID"
fi

# ---- the daemons
if alive_pid slurmctld "$CTLD_PID" >/dev/null; then
    say "slurmctld is running"
else
    say "starting slurmctld"
    slurmctld || die "slurmctld did not start"
fi
for i in $(seq 1 60); do
    scontrol ping 2>/dev/null | grep -q "UP" && break
    [ "$i" -lt 60 ] || die "slurmctld does not answer scontrol ping after 30 s"
    sleep 0.5
done
say "slurmctld answers"
if alive_pid slurmd "$SLURMD_PID" >/dev/null; then
    say "slurmd is running"
else
    say "starting slurmd"
    slurmd || die "slurmd did not start"
fi

# ---- wait for the node to take jobs
state=""
resumed=""
for i in $(seq 1 60); do
    state=$(sinfo -h -N -n "$NODE" -o '%T' 2>/dev/null | head -n 1 || true)
    case "$state" in
    idle | mixed | allocated | completing) break ;;
    down* | drain*)
        # A node that was down (e.g. before a restart) stays down until resumed.
        if [ "$state" != "$resumed" ] || [ $((i % 10)) -eq 0 ]; then
            say "node $NODE is $state; resuming it"
            scontrol update nodename="$NODE" state=resume 2>/dev/null || true
            resumed=$state
        fi
        ;;
    esac
    [ "$i" -lt 60 ] || die "node $NODE is '${state:-unknown}' after 30 s, not idle"
    sleep 0.5
done
say "node $NODE is $state"
sinfo
