#!/usr/bin/env python3
"""Summarizes lines "<target> <probe JSON>" (benches/node_latency.sh, part 1) as a table: per
target the medians of p50, p99, CPU per message and RSS over its runs, the worst max and the
total loss."""
import json
import statistics
import sys

runs = {}
for line in sys.stdin:
    name, js = line.split(" ", 1)
    runs.setdefault(name, []).append(json.loads(js))
print(f"{'target':<10} {'p50_us':>7} {'p99_us':>7} {'max_us':>7} {'lost':>5} {'cpu_us/msg':>10} {'rss_MB':>13}")
for name, rs in runs.items():
    med = lambda k: statistics.median(r[k] for r in rs)
    rss = f"{med('rss_kib_start') / 1024:.1f}->{med('rss_kib_end') / 1024:.1f}"
    print(f"{name:<10} {med('p50_us'):>7.0f} {med('p99_us'):>7.0f} {max(r['max_us'] for r in rs):>7.0f} "
          f"{sum(r['lost'] for r in rs):>5} {med('cpu_us_per_msg'):>10.1f} {rss:>13}")
