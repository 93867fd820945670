#!/usr/bin/env bash
# A single-node Slurm on this machine, from the distribution's packages, for trying hitch's
# cluster recipe (scripts/slurm/) without a cluster. Needs root; no systemd or cgroups.
#   scripts/slurm-local.sh up     install (apt) if needed, configure for this machine, start
#   scripts/slurm-local.sh down   stop the daemons (the configuration stays)
set -euo pipefail
conf=/etc/slurm/slurm.conf
case "${1:-}" in
up)
  if ! command -v slurmctld >/dev/null || ! command -v munged >/dev/null; then
    DEBIAN_FRONTEND=noninteractive apt-get install -y -q slurm-wlm munge >/dev/null
  fi
  # Never over another Slurm's configuration.
  if [ -e "$conf" ] && ! grep -q "Written by hitch's scripts/slurm-local.sh" "$conf"; then
    echo "$conf exists and is not this script's: not touching it (move it away to use this script)" >&2
    exit 1
  fi
  host=$(hostname -s)
  # The node as slurmd sees it (overstated memory would drain it).
  node=$(slurmd -C | head -n 1)
  mkdir -p /etc/slurm /var/spool/slurmctld /var/spool/slurmd /var/log/slurm /run/munge
  cat > "$conf" <<CONF
# Written by hitch's scripts/slurm-local.sh: one node, this machine.
ClusterName=hitch-local
SlurmctldHost=$host
SlurmUser=root
AuthType=auth/munge
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SchedulerType=sched/backfill
MpiDefault=none
ReturnToService=2
StateSaveLocation=/var/spool/slurmctld
SlurmdSpoolDir=/var/spool/slurmd
SlurmctldPidFile=/run/slurmctld.pid
SlurmdPidFile=/run/slurmd.pid
SlurmctldLogFile=/var/log/slurm/slurmctld.log
SlurmdLogFile=/var/log/slurm/slurmd.log
$node State=UNKNOWN
PartitionName=local Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
  # munge first, as the munge user, with a key of its own.
  if [ ! -s /etc/munge/munge.key ]; then
    dd if=/dev/urandom of=/etc/munge/munge.key bs=1 count=1024 status=none
  fi
  chown -R munge:munge /etc/munge /run/munge /var/lib/munge /var/log/munge 2>/dev/null || true
  chmod 0400 /etc/munge/munge.key
  pgrep -x munged >/dev/null || runuser -u munge -- /usr/sbin/munged
  pgrep -x slurmctld >/dev/null || slurmctld
  pgrep -x slurmd >/dev/null || slurmd
  for _ in $(seq 1 30); do
    if sinfo -h -o %T 2>/dev/null | grep -qE '^(idle|mixed|allocated)'; then
      sinfo
      exit 0
    fi
    sleep 1
  done
  echo "slurm did not come up: see /var/log/slurm/" >&2
  sinfo >&2 || true
  exit 1
  ;;
down)
  pkill -x slurmd || true
  pkill -x slurmctld || true
  pkill -x munged || true
  ;;
*)
  echo "usage: $0 up|down" >&2
  exit 2
  ;;
esac
