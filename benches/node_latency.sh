#!/usr/bin/env bash
# Publish → receive latency (p50/p99/max), loss, CPU time per message and resident memory of
# ~/torques of the release node, against (a) a bare ros2-client relay (the DDS floor) and (b) an
# rclpy node doing the same computation with Pinocchio, in one run, inside a private network
# namespace (loopback only). Not a test. usage: benches/node_latency.sh [RATE_HZ] [COUNT]
set -euo pipefail
cd "$(dirname "$0")/.."
RATE=${1:-1000}
COUNT=${2:-5000}
VENV=tests/.venv
[ -x "$VENV/bin/python" ] || { echo "run 'bash tests/run' once first (it creates $VENV)"; exit 2; }
cargo build --release --bin loopdyn_node --bench relay --quiet
RELAY=$(ls -t target/release/deps/relay-* | grep -v '\.d$' | head -1)
export RATE COUNT RELAY PY="$VENV/bin/python" ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
exec unshare -n bash -c '
  ip link set lo up && ip link set lo multicast on && ip route add 224.0.0.0/4 dev lo
  run() { # name topic command...
    local name=$1 topic=$2; shift 2
    "$@" > /dev/null 2>&1 & local pid=$!
    sleep 1
    printf "%-10s " "$name"; "$PY" benches/latency_probe.py "$topic" "$pid" --rate "$RATE" --count "$COUNT"
    kill -INT "$pid"; wait "$pid" 2>/dev/null || true
  }
  run relay /relay/torques "$RELAY"
  run loopdyn /loopdyn/torques target/release/loopdyn_node
  run pinocchio /pin/torques "$PY" benches/rclpy_pinocchio_node.py
'
