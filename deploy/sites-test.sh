#!/usr/bin/env bash
# The sites test (issue #19): S sites x N robots in network namespaces (deploy/sites-netns.sh),
# first without routers (multicast must not cross sites), then joined through the site
# routers, partitioned (every router's backbone link down) and healed; writes the JSON report.
#
#   deploy/sites-test.sh S N --json PATH [--secure] [--phase-s SECONDS]
#
# JSON: multicast_isolated, phases (name joined|partitioned|healed, cross_site_decisions,
# modes, stalled_robots, ...), cut_s, heal_s; with --secure also spoof (a robot of site 1
# putting under a site-2 robot's keys through the routers: received_victim must be 0).
# Needs root. Runs in $SWARM_RUN (default /tmp/swarm-sites-test); the namespaces are deleted
# at the end, whatever happened.
set -euo pipefail
HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
ROOT="$(cd "$HERE/.." && pwd)"
PY="${SWARM_PYTHON:-$ROOT/.venv/bin/python}"
[ "$#" -ge 4 ] || { sed -n '2,12p' "$0"; exit 2; }
[ "$(id -u)" -eq 0 ] || { echo "sites-test: needs root (ip netns)" >&2; exit 2; }
cd "$ROOT"
exec "$PY" -m peer.sites --run "${SWARM_RUN:-/tmp/swarm-sites-test}" test "$@"
