#!/usr/bin/env bash
# N robot peers and the sim on this machine, loopback only (what `swarm demo` automates,
# by hand so that each process can be killed and restarted from another terminal).
#
#   deploy/run-local.sh N [SECONDS [DROP [PORT]]]
#
# r1 listens on tcp/127.0.0.1:PORT (default 7447); the others and the sim connect to it.
# Logs: $SWARM_RUN (default /tmp/swarm-local)/rK.log (JSON events). Ctrl-C stops everything.
# Meanwhile, from another terminal:  .venv/bin/swarm watch -e tcp/127.0.0.1:PORT
# The peers run at nice $SWARM_PEER_NICE (default 10), as in `swarm demo`: the sim is the
# cameras' clock and must not slow down when the robots saturate the machine.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
SWARM="${SWARM_BIN:-$ROOT/.venv/bin/swarm}"
N="${1:-4}"; SECONDS_="${2:-60}"; DROP="${3:-0.3}"; PORT="${4:-7447}"
RUN="${SWARM_RUN:-/tmp/swarm-local}"
mkdir -p "$RUN"
Z="--no-multicast-scouting"
NICE="nice -n ${SWARM_PEER_NICE:-10}"
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill -INT "$p" 2>/dev/null || true; done
  for p in "${pids[@]}"; do wait "$p" 2>/dev/null || true; done
}
trap cleanup EXIT INT TERM
$NICE "$SWARM" peer --robot r1 --drop "$DROP" --seed 1 --log-json $Z --listen "tcp/127.0.0.1:$PORT" \
  ${SWARM_WEIGHTS:+--weights "$SWARM_WEIGHTS"} > "$RUN/r1.log" 2> "$RUN/r1.err" &
pids+=($!)
for i in $(seq 2 "$N"); do
  $NICE "$SWARM" peer --robot "r$i" --drop "$DROP" --seed "$i" --log-json $Z \
    --listen tcp/127.0.0.1:0 --connect "tcp/127.0.0.1:$PORT" \
    ${SWARM_WEIGHTS:+--weights "$SWARM_WEIGHTS"} > "$RUN/r$i.log" 2> "$RUN/r$i.err" &
  pids+=($!)
done
echo "peers: ${pids[*]} (kill one: kill -9 <pid>; restart it with the same command line)"
"$SWARM" sim --robots "$N" --seconds "$SECONDS_" --wait-robots "$N" $Z \
  --listen tcp/127.0.0.1:0 --connect "tcp/127.0.0.1:$PORT"
