#!/usr/bin/env bash
# Sites on separate network segments, joined by Zenoh routers, emulated with network
# namespaces on one Linux machine (needs root). S sites, each its own LAN (a bridge in its own
# namespace, its own multicast) with N robot peers that scout only there and one site router
# (`swarm router`); the routers also sit on a backbone segment and dial each other; the sim
# has one link to each site router and publishes each robot's frames through its own site's
# router. Nothing is added to the host's interfaces; every namespace is named swsite-*.
#
#   deploy/sites-netns.sh up S N [SECONDS] [--secure]   build, start routers, robots and sim
#   deploy/sites-netns.sh cut | heal                    backbone links down / up
#   deploy/sites-netns.sh status                        namespaces, processes, decisions
#   deploy/sites-netns.sh down                          stop the processes, delete everything
#
# Robots are r1..r(S*N), site k holding the k-th block of N; routers site1..siteS. Addresses:
# site k LAN 10.80.k.0/24 (router .254), backbone 10.78.0.0/24 (router k .k), sim link k
# 10.79.k.0/24. Logs, configs and pids go to $SWARM_RUN (default /tmp/swarm-sites); configs:
# $SWARM_RUN/conf/*.json5 (secure: $SWARM_RUN/members/*/zenoh.json5 and the fleet in
# $SWARM_RUN/fleet). See docs/deploy.md, "Sites joined by routers".
set -euo pipefail

HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
ROOT="$(cd "$HERE/.." && pwd)"
RUN="${SWARM_RUN:-/tmp/swarm-sites}"
PY="${SWARM_PYTHON:-$ROOT/.venv/bin/python}"

die() { echo "sites-netns: $*" >&2; exit 2; }
[ "$(id -u)" -eq 0 ] || die "needs root (ip netns)"
[ -x "$PY" ] || die "no $PY (make install first, or set SWARM_PYTHON)"
cd "$ROOT"
sites() { exec "$PY" -m peer.sites --run "$RUN" "$@"; }

case "${1:-}" in
  up)
    shift
    secure=()
    args=()
    for a in "$@"; do
      if [ "$a" = "--secure" ]; then secure=(--secure); else args+=("$a"); fi
    done
    [ "${#args[@]}" -ge 2 ] || die "up S N [SECONDS] [--secure]"
    sites up "${args[0]}" "${args[1]}" --seconds "${args[2]:-60}" "${secure[@]}" ;;
  down) sites down ;;
  cut) sites cut ;;
  heal) sites heal ;;
  status)
    ip netns list | grep -o '^swsite-[^ ]*' | tr '\n' ' '; echo
    for f in "$RUN"/r*.log; do
      [ -e "$f" ] || continue
      echo "$(basename "$f" .log): $(grep -c '"event":"decision"' "$f" || true) decisions, last mode: $(grep '"event":"mode"' "$f" | tail -1 | sed 's/.*"to":"\([^"]*\)".*/\1/')"
    done ;;
  *) sed -n '2,20p' "$0"; exit 2 ;;
esac
