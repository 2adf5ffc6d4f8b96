#!/usr/bin/env bash
# An emulated LAN on one Linux machine: N robot network namespaces and one sim namespace on a
# bridge, each running its process, finding the others by Zenoh multicast scouting as real
# robots on one LAN would. Needs root (ip netns). Every address lives inside the namespaces
# (10.77.0.0/24 on a bridge that itself sits in its own namespace): nothing is added to the
# host's interfaces or routes, and nothing leaves the machine.
#
#   deploy/lan-netns.sh up N [SECONDS [DROP]]   build the LAN, start one peer per namespace
#                                               and the sim (SECONDS of simulation, default 60)
#   deploy/lan-netns.sh up --secure N [...]     the same as a secure fleet: a fleet made in
#                                               $SWARM_RUN/fleet (SANs: the LAN addresses),
#                                               mutual TLS, access control, TLS multicast scouting
#   deploy/lan-netns.sh status                  namespaces, processes, last mode changes
#   deploy/lan-netns.sh down                    stop the processes, delete the namespaces
#
# Logs and pids go to $SWARM_RUN (default /tmp/swarm-netns); $SWARM_WEIGHTS picks a model bank
# other than the packaged one. Inside a namespace, a Zenoh tool
# joins the LAN like a robot: ip netns exec swarm-sim .venv/bin/swarm watch --once
#   --config deploy/zenoh/netns-lan.json5
# (secure: ip netns exec swarm-sim .venv/bin/swarm watch --once --secure /tmp/swarm-netns/fleet
#   --cfg 'scouting/multicast/interface:"swarm0"')
set -euo pipefail

HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
ROOT="$(cd "$HERE/.." && pwd)"
RUN="${SWARM_RUN:-/tmp/swarm-netns}"
SWARM="${SWARM_BIN:-$ROOT/.venv/bin/swarm}"
CONF="$HERE/zenoh/netns-lan.json5"
LAN_NS="swarm-lan"
SUBNET="10.77.0"

die() { echo "lan-netns: $*" >&2; exit 1; }
need_root() { [ "$(id -u)" -eq 0 ] || die "needs root (ip netns)"; command -v ip >/dev/null || die "needs iproute2"; }

add_host() {  # add_host NAME INDEX: namespace swarm-NAME with swarm0 = $SUBNET.INDEX on the bridge
  local name="$1" idx="$2" ns="swarm-$1"
  ip netns add "$ns"
  echo "$ns" >> "$RUN/namespaces"
  ip link add swarm0 netns "$ns" type veth peer name "v-$name" netns "$LAN_NS"
  ip -n "$LAN_NS" link set "v-$name" master br0 up
  ip -n "$ns" link set lo up
  ip -n "$ns" addr add "$SUBNET.$idx/24" dev swarm0
  ip -n "$ns" link set swarm0 up
  ip -n "$ns" route add 224.0.0.0/4 dev swarm0
}

start_in() {  # start_in NAME ARGS...: run swarm ARGS inside swarm-NAME, log + pid in $RUN
  local name="$1"; shift
  ip netns exec "swarm-$name" "$SWARM" "$@" > "$RUN/$name.log" 2> "$RUN/$name.err" &
  echo $! > "$RUN/$name.pid"
}

up() {
  local secure=""
  if [ "${1:-}" = "--secure" ]; then secure=1; shift; fi
  local n="${1:-}" seconds="${2:-60}" drop="${3:-0.0}"
  [[ "$n" =~ ^[1-6]$ ]] || die "up N: N robots, 1..6"
  need_root
  [ -x "$SWARM" ] || die "no $SWARM (make install first, or set SWARM_BIN)"
  [ ! -e "$RUN/namespaces" ] || die "already up ($RUN/namespaces exists): run down first"
  mkdir -p "$RUN"
  : > "$RUN/namespaces"
  ip netns add "$LAN_NS"
  echo "$LAN_NS" >> "$RUN/namespaces"
  ip -n "$LAN_NS" link set lo up
  ip -n "$LAN_NS" link add br0 type bridge
  ip -n "$LAN_NS" link set br0 up
  add_host sim 100
  for i in $(seq 1 "$n"); do add_host "r$i" "$i"; done
  # Plain: the netns config. Secure: each member's own config, scouting on the LAN interface.
  local -a zargs=(--config "$CONF")
  if [ -n "$secure" ]; then
    local -a ips=("$SUBNET.100") robots=()
    for i in $(seq 1 "$n"); do ips+=("$SUBNET.$i"); robots+=("r$i"); done
    rm -rf "$RUN/fleet"
    "$SWARM" fleet init "$RUN/fleet" --robots "${robots[@]}" --ip "${ips[@]}" --dns localhost \
      --days 2 > "$RUN/fleet.log"
    zargs=(--secure "$RUN/fleet" --cfg 'scouting/multicast/interface:"swarm0"')
  fi
  for i in $(seq 1 "$n"); do
    start_in "r$i" peer --robot "r$i" --drop "$drop" --seed "$i" --log-json "${zargs[@]}" \
      ${SWARM_WEIGHTS:+--weights "$SWARM_WEIGHTS"}
  done
  start_in sim sim --robots "$n" --seconds "$seconds" --wait-robots "$n" "${zargs[@]}"
  echo "up${secure:+ (secure fleet in $RUN/fleet)}: $n robots on $SUBNET.0/24 (namespaces: $(tr '\n' ' ' < "$RUN/namespaces")); logs in $RUN"
}

status() {
  [ -e "$RUN/namespaces" ] || { echo "down"; return 0; }
  echo "namespaces: $(tr '\n' ' ' < "$RUN/namespaces")"
  for f in "$RUN"/*.pid; do
    [ -e "$f" ] || continue
    local name pid; name="$(basename "$f" .pid)"; pid="$(cat "$f")"
    if kill -0 "$pid" 2>/dev/null; then echo "$name: running (pid $pid)"; else echo "$name: exited"; fi
  done
  for f in "$RUN"/r*.log; do
    [ -e "$f" ] || continue
    echo "$(basename "$f" .log): $(grep -c '"event":"decision"' "$f" || true) decisions, last mode: $(grep '"event":"mode"' "$f" | tail -1 | sed 's/.*"to":"\([^"]*\)".*/\1/')"
  done
}

down() {
  need_root
  if compgen -G "$RUN/*.pid" > /dev/null; then
    for f in "$RUN"/*.pid; do
      local pid; pid="$(cat "$f")"
      kill -INT "$pid" 2>/dev/null || true
    done
    for f in "$RUN"/*.pid; do
      local pid; pid="$(cat "$f")"
      for _ in $(seq 1 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
      kill -KILL "$pid" 2>/dev/null || true
      rm -f "$f"
    done
  fi
  if [ -e "$RUN/namespaces" ]; then
    # Robots and sim first, the bridge namespace last (their veth peers vanish with them).
    tac "$RUN/namespaces" | while read -r ns; do ip netns del "$ns" 2>/dev/null || true; done
    rm -f "$RUN/namespaces"
  fi
  echo "down"
}

case "${1:-}" in
  up) shift; up "$@" ;;
  down) down ;;
  status) status ;;
  *) sed -n '2,24p' "$0"; exit 2 ;;
esac
