#!/usr/bin/env bash
# The node against the DDS floor and the rclpy peer, in one run, inside a private network
# namespace (loopback only). Not a test. Targets:
#   relay      a bare ros2-client node republishing /joint_states (benches/relay.rs)
#   loopdyn    the release node on the bundled five-link robot (τ_c + tree + 5 mass η topics)
#   pinocchio  an rclpy node computing τ_c with Pinocchio (benches/rclpy_pinocchio_node.py)
# All three subscribe /joint_states best effort, keep last 1000 (loopdyn: -p joint_states_depth:=1000,
# for high rates). The probe (benches/probe.rs, Rust, so that it is never what saturates)
# publishes /joint_states stamped with the send time and receives ~/torques. Three parts:
#   1. RATE Hz (default 1000), COUNT messages, REPS (default 3) runs alternating the targets:
#      medians of latency p50/p99, worst max, total loss, CPU µs per message, RSS;
#   2. the highest rate of SWEEP each target sustains with zero loss (2 s per rate);
#   3. LONG messages (default 10⁶) at LONG_RATE (default 10000) Hz through loopdyn: RSS every
#      10⁵ messages (must stay flat), loss, CPU.
# The output, with the date, the machine and the command, is written to docs/speed/node.md.
# usage: benches/node_latency.sh [RATE] [COUNT] [LONG]     (LONG=0 skips part 3)
set -euo pipefail
cd "$(dirname "$0")/.."
RATE=${1:-1000}
COUNT=${2:-5000}
LONG=${3:-1000000}
LONG_RATE=${LONG_RATE:-10000}
REPS=${REPS:-3}
SWEEP=${SWEEP:-"1000 2000 3000 5000 7500 10000 15000 20000"}
VENV=tests/.venv
[ -x "$VENV/bin/python" ] || { echo "run 'bash tests/run' once first (it creates $VENV)"; exit 2; }
cargo build --release --bin loopdyn_node --bench relay --bench probe --quiet
bin() { ls -t target/release/deps/"$1"-* | grep -v '\.d$' | head -1; }
export RATE COUNT REPS LONG LONG_RATE SWEEP RELAY=$(bin relay) PROBE=$(bin probe) PY="$VENV/bin/python"
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
RESULT=$(mktemp)
unshare -n bash -c '
  ip link set lo up && ip link set lo multicast on && ip route add 224.0.0.0/4 dev lo
  target() { # name -> topic and command
    case $1 in
      relay) echo "/relay/torques $RELAY" ;;
      loopdyn) echo "/loopdyn/torques target/release/loopdyn_node --ros-args -p joint_states_depth:=1000" ;;
      pinocchio) echo "/pin/torques $PY benches/rclpy_pinocchio_node.py" ;;
    esac
  }
  probe() { # name rate count [probe args...] -> one JSON line
    local name=$1 rate=$2 count=$3; shift 3
    set -- $(target "$name") "$@"
    local topic=$1; shift
    local cmd=("$1"); case $name in pinocchio) cmd=("$1" "$2") ;; loopdyn) cmd=("$1" "$2" "$3" "$4") ;; esac
    "${cmd[@]}" > /dev/null 2>&1 & local pid=$!
    sleep 1
    "$PROBE" "$topic" "$pid" --rate "$rate" --count "$count" "${@:${#cmd[@]}+1}"
    # SIGINT ends every target cleanly; an rclpy one can hang in its shutdown now and then.
    kill -INT "$pid"
    for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
    kill -KILL "$pid" 2>/dev/null || true; wait "$pid" 2>/dev/null || true
  }
  field() { python3 -c "import json,sys; print(json.loads(sys.argv[1])[sys.argv[2]])" "$1" "$2"; }
  echo "== $RATE Hz, $COUNT messages, medians of $REPS alternating runs"
  for rep in $(seq "$REPS"); do
    for t in relay loopdyn pinocchio; do echo "$t $(probe $t "$RATE" "$COUNT")"; done
  done | python3 benches/latency_summary.py
  echo "== highest zero-loss rate (2 s per rate, of: $SWEEP)"
  for t in relay loopdyn pinocchio; do
    best=0; line=""
    for r in $SWEEP; do
      j=$(probe $t "$r" $((2 * r)))
      if [ "$(field "$j" lost)" = 0 ]; then best=$r; line="p50 $(field "$j" p50_us) us, cpu $(field "$j" cpu_us_per_msg) us/msg"; else
        line="$line; at $r Hz lost $(field "$j" lost)/$((2 * r))"; break; fi
    done
    printf "%-10s %6s msg/s  (%s)\n" $t "$best" "$line"
  done
  if [ "$LONG" -gt 0 ]; then
    echo "== $LONG messages at $LONG_RATE Hz through loopdyn"
    j=$(probe loopdyn "$LONG_RATE" "$LONG" --warmup 2 --rss-every 100000)
    echo "$j"
  fi
' | tee "$RESULT"
mkdir -p docs/speed
{
  echo "# The node's latency, throughput, CPU and memory"
  echo
  echo "Written by \`benches/node_latency.sh\`; do not edit by hand."
  echo
  echo "- date: $(date -u '+%Y-%m-%d %H:%M UTC')"
  echo "- machine: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ *//'), $(nproc) cores, Linux $(uname -r)"
  echo "- command: \`bash benches/node_latency.sh $RATE $COUNT $LONG\` (REPS=$REPS)"
  echo "- targets: relay = a bare ros2-client node republishing /joint_states (the DDS floor); loopdyn = loopdyn_node on the five-link robot (τ_c, tree joint states, 5 mass η); pinocchio = an rclpy node computing τ_c with Pinocchio. Latency = receive time − send stamp, in µs; CPU in µs per message."
  echo
  echo '```'
  cat "$RESULT"
  echo '```'
} > docs/speed/node.md
rm -f "$RESULT"
