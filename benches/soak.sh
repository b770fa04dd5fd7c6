#!/usr/bin/env bash
# Soak: COUNT messages (default 10⁷) at RATE Hz (default 10 000; 10⁷ take 17 min) through the
# release node on the bundled five-link robot, inside a private network namespace (loopback
# only). The probe (benches/probe.rs) samples the node's resident memory and its CPU time per
# message every 10⁵ messages; after a warm-up (the first tenth) both must stay flat: RSS within
# 2 MiB, and no window's CPU per message above twice the median. Prints the series and the
# verdict (exit 1 if not flat); writes docs/speed/soak.md with the date, the machine and the
# command. Not a test. NODE=path runs another build of the node.
# usage: benches/soak.sh [COUNT] [RATE]
set -euo pipefail
cd "$(dirname "$0")/.."
COUNT=${1:-10000000}
RATE=${2:-10000}
cargo build --release --bin loopdyn_node --bench probe --quiet
PROBE=$(ls -t target/release/deps/probe-* | grep -v '\.d$' | head -1)
export COUNT RATE PROBE NODE ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
OUT=$(mktemp)
unshare -n bash -c '
  ip link set lo up && ip link set lo multicast on && ip route add 224.0.0.0/4 dev lo
  "${NODE:-target/release/loopdyn_node}" --ros-args -p joint_states_depth:=1000 > /dev/null 2>&1 & pid=$!
  sleep 1
  "$PROBE" /loopdyn/torques "$pid" --rate "$RATE" --count "$COUNT" --warmup 2 --rss-every 100000
  kill -INT "$pid"; wait "$pid" || true
' > "$OUT"
python3 - "$OUT" "$COUNT" "$RATE" <<'PY'
import json, platform, statistics, subprocess, sys, datetime
r = json.loads(open(sys.argv[1]).read().strip().splitlines()[-1])
count, rate = int(sys.argv[2]), int(sys.argv[3])
rss, cpu = r["rss_kib"], r["cpu_us_per_msg_windows"]
warm = max(1, len(rss) // 10)
rss_spread = max(rss[warm:]) - min(rss[warm:])
med = statistics.median(cpu[warm:]) if cpu[warm:] else 0.0
cpu_worst = max(cpu[warm:], default=0.0)
flat = rss_spread <= 2048 and cpu_worst <= 2 * med
cpu_model = next((l.split(":", 1)[1].strip() for l in open("/proc/cpuinfo") if l.startswith("model name")), "?")
lines = [
    "# Soak: the node under a long stream",
    "",
    f"- date: {datetime.date.today()}; machine: {cpu_model}, {subprocess.run(['nproc'], capture_output=True, text=True).stdout.strip()} cores, {platform.system()} {platform.release()}",
    f"- command: `bash benches/soak.sh {count} {rate}`",
    f"- {r['sent']} messages at {rate} Hz (achieved {r['achieved_rate']} Hz), {r['lost']} lost, latency p50 {r['p50_us']} µs, p99 {r['p99_us']} µs, max {r['max_us']} µs",
    f"- CPU {r['cpu_us_per_msg']} µs per message overall; per window of 10⁵ messages after the first tenth: median {med:.1f}, worst {cpu_worst:.1f}",
    f"- RSS {rss[0]} KiB at the start, {rss[-1]} KiB at the end; after the first tenth it spans {rss_spread} KiB",
    f"- verdict: {'flat' if flat else 'NOT flat'} (RSS within 2 MiB and no CPU window above twice the median)",
    "",
    "| messages | RSS (KiB) | CPU (µs/msg, window ending here) |",
    "|---|---|---|",
]
for k, m in enumerate(rss[1:-1]):
    lines.append(f"| {(k + 1) * 100000} | {m} | {cpu[k] if k < len(cpu) else ''} |")
text = "\n".join(lines) + "\n"
open("docs/speed/soak.md", "w").write(text)
print(text)
sys.exit(0 if flat else 1)
PY
