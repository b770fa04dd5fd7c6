#!/usr/bin/env bash
# loopdyn against RBDL (ORB-HD fork) on closed chains, side by side in one run. loopdyn's time
# includes solving the loop closure (warm-started along a 1 kHz stream of actuated states);
# RBDL's InverseDynamicsConstraints is handed the full consistent state loopdyn solved (q, q̇,
# q̈ of every joint) and computes the loop multipliers and the actuated torques, with only the
# loops' independent constraint rows. Both give τ_c of the same samples; the script stops if they
# differ. The robots: the four-bar, the five-link robot, the palletizer, GRBDA's two URDF+
# parallel chains (tests/urdfplus/), and the same planar parallel chains rebuilt by
# benches/parallel_chain.py at depth 5 to 40 and loop size 3 to 9. The two programs alternate at the batch level for ROUNDS rounds (default 61), the order
# swapping every round; each run times one batch of 2000 samples per cell. Each round gives a
# ratio per cell (loopdyn over RBDL); the table gives the median times, the median ratio and
# its interquartile spread; last line `worst ratio R (model)`, from the median ratios.
# The table, with the date, the machine and the command, is written to docs/speed/closed.md and
# the times against depth and loop size to docs/speed/closed.png. Not a test.
# Needs cmake, Eigen 3 (Debian: apt-get install cmake libeigen3-dev) and RBDL's source archive
# in ../shared/vendor (or $LOOPDYN_VENDOR); RBDL is built once into target/peers (about 2 min).
# usage: benches/compare_closed.sh [ROUNDS]
set -euo pipefail
cd "$(dirname "$0")/.."
ROUNDS=${1:-61}
VENDOR=${LOOPDYN_VENDOR:-../shared/vendor}
RBDL_TAR=$(ls "$VENDOR"/rbdl-orb-*.tar.gz 2>/dev/null | head -1 || true)
for tool in cmake g++; do
  command -v "$tool" > /dev/null || { echo "compare_closed.sh: needs $tool (apt-get install cmake g++ libeigen3-dev)" >&2; exit 1; }
done
[ -f /usr/include/eigen3/Eigen/Core ] || { echo "compare_closed.sh: needs Eigen 3 (apt-get install libeigen3-dev)" >&2; exit 1; }
[ -n "$RBDL_TAR" ] || { echo "compare_closed.sh: no rbdl-orb-*.tar.gz in $VENDOR (set LOOPDYN_VENDOR)" >&2; exit 1; }
PEERS=$PWD/target/peers
RBDL=$PEERS/rbdl-install
if [ ! -f "$RBDL/include/rbdl/rbdl.h" ]; then
  echo "building RBDL from $RBDL_TAR (about 2 min)..." >&2
  rm -rf "$PEERS/rbdl-src" "$PEERS/rbdl-build"
  mkdir -p "$PEERS/rbdl-src" "$PEERS/rbdl-build"
  tar xzf "$RBDL_TAR" -C "$PEERS/rbdl-src"
  SRC=$PEERS/rbdl-src
  # -march=native like the timing program: RBDL's Eigen members must be aligned alike on both sides.
  (cd "$PEERS/rbdl-build" && cmake "$SRC" -DCMAKE_BUILD_TYPE=Release -DRBDL_BUILD_EXECUTABLES=OFF \
      -DCMAKE_INSTALL_PREFIX="$RBDL" -DCMAKE_CXX_FLAGS="-O3 -march=native" > build.log &&
    make -j2 install >> build.log)
fi
TIMING=target/rbdl_timing
if [ ! -x "$TIMING" ] || [ benches/rbdl_timing.cpp -nt "$TIMING" ]; then
  g++ -O3 -march=native -std=c++17 -DNDEBUG -I"$RBDL/include" -I/usr/include/eigen3 \
    benches/rbdl_timing.cpp -o "$TIMING" -L"$RBDL/lib" -lrbdl -Wl,-rpath,"$RBDL/lib"
fi
VENV=benches/.venv
if [ ! -x "$VENV/bin/python" ]; then python3 -m venv "$VENV"; fi
"$VENV/bin/python" -c "import matplotlib" 2> /dev/null ||
  "$VENV/bin/pip" install --quiet --disable-pip-version-check matplotlib==3.10.8
cargo build --release --bench closed --quiet 2>/dev/null || cargo build --release --bench closed
LOOPDYN=$(ls -t target/release/deps/closed-* | grep -v '\.d$' | head -1)
OUT=$(mktemp -d)
MODELS=(four_bar urdf/four_bar.urdf five_link urdf/five_link.urdf palletizer urdf/palletizer.urdf
        urdfplus_d5_l3 tests/urdfplus/parallel_chain_depth5_loop_size3.urdf
        urdfplus_d10_l5 tests/urdfplus/parallel_chain_depth10_loop_size5.urdf)
for depth in 5 10 20 40; do
  for loop in 3 5; do MODELS+=("chain_d${depth}_l$loop" "$OUT/chain_d${depth}_l$loop.urdf"); done
done
for loop in 7 9; do MODELS+=("chain_d10_l$loop" "$OUT/chain_d10_l$loop.urdf"); done
MINE=() PEER=()
for ((i = 0; i < ${#MODELS[@]}; i += 2)); do
  name=${MODELS[i]} urdf=${MODELS[i + 1]}
  if [[ $name == chain_d* ]]; then
    d=${name#chain_d}; d=${d%_l*}; l=${name##*_l}
    python3 benches/parallel_chain.py "$d" "$l" > "$urdf"
  fi
  python3 benches/rbdl_dump.py "$urdf" > "$OUT/$name.model"
  MINE+=("$name" "$urdf" "$OUT/$name.states")
  PEER+=("$name" "$OUT/$name.model" "$OUT/$name.states")
done
export BATCHES=1
# loopdyn writes the samples the peer reads: it runs first in the first round.
for r in $(seq "$ROUNDS"); do
  if ((r % 2)); then
    "$LOOPDYN" "${MINE[@]}" > "$OUT/loopdyn.$r"; "$TIMING" "${PEER[@]}" > "$OUT/rbdl.$r"
  else
    "$TIMING" "${PEER[@]}" > "$OUT/rbdl.$r"; "$LOOPDYN" "${MINE[@]}" > "$OUT/loopdyn.$r"
  fi
done
CPU=$(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ *//')
MACHINE="$CPU, $(nproc) cores, Linux $(uname -r)"
"$VENV/bin/python" - "$OUT" "$ROUNDS" "$MACHINE" <<'PY'
import datetime, statistics, sys
import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
out, rounds, machine = sys.argv[1], int(sys.argv[2]), sys.argv[3]
def read(who):
    t, order = {}, []
    for r in range(1, rounds + 1):
        for line in open(f"{out}/{who}.{r}"):
            model, what, value = line.split()
            if model not in t:
                t[model] = {}
                order.append(model)
            t[model].setdefault(what, []).append(float(value))
    return t, order
mine, order = read("loopdyn")
peer, _ = read("rbdl")
# Sample by sample: RBDL's τ_c against the one loopdyn wrote with the samples.
for m in order:
    diff, scale = peer[m]["maxdiff"][0], max(1.0, peer[m]["scale"][0])
    if diff > 1e-10 * scale:
        sys.exit(f"{m}: loopdyn and RBDL disagree: |tau_c difference| up to {diff:.2e} N·m (|tau_c| up to {scale:.2e})")
def quartiles(v):
    q = statistics.quantiles(v, n=4, method="inclusive") if len(v) > 1 else [v[0]] * 3
    return q[0], statistics.median(v), q[2]
med = statistics.median
rows, worst = [], None
print(f"{'model':<16} {'loopdyn ns':>10} {'RBDL ns':>9} {'ratio':>6} {'spread':>11} {'max |dtau|':>10}")
for m in order:
    ratios = [x / y for x, y in zip(mine[m]["tau_c"], peer[m]["tau_c"])]
    lo, ratio, hi = quartiles(ratios)
    x, y, dt = med(mine[m]["tau_c"]), med(peer[m]["tau_c"]), peer[m]["maxdiff"][0]
    print(f"{m:<16} {x:>10.0f} {y:>9.0f} {ratio:>6.2f} {lo:>5.2f}-{hi:<5.2f} {dt:>10.1e}")
    rows.append(f"| {m} | {x:.0f} | {y:.0f} | {ratio:.2f} | {lo:.2f}–{hi:.2f} | {dt:.1e} |")
    if worst is None or ratio > worst[0]:
        worst = (ratio, m)
last = f"worst ratio {worst[0]:.3f} ({worst[1]})"
print(last)
fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 4))
for l, style in ((3, "o"), (5, "s")):
    ds = [d for d in (5, 10, 20, 40) if f"chain_d{d}_l{l}" in mine]
    for who, t, c in (("loopdyn", mine, "tab:blue"), ("RBDL", peer, "tab:red")):
        ax1.plot(ds, [med(t[f"chain_d{d}_l{l}"]["tau_c"]) / 1000 for d in ds], style + "-", color=c,
                 label=f"{who}, loop size {l}")
ax1.set(xlabel="depth (links per chain)", ylabel="µs per sample", title="parallel chain: depth", xscale="log", yscale="log")
ax1.set_xticks([5, 10, 20, 40], ["5", "10", "20", "40"])
ax1.minorticks_off()
ax1.legend(fontsize=8)
ls = [l for l in (3, 5, 7, 9) if f"chain_d10_l{l}" in mine]
for who, t, c in (("loopdyn", mine, "tab:blue"), ("RBDL", peer, "tab:red")):
    ax2.plot(ls, [med(t[f"chain_d10_l{l}"]["tau_c"]) / 1000 for l in ls], "o-", color=c, label=who)
ax2.set(xlabel="loop size (moving links in the loop)", ylabel="µs per sample", title="parallel chain of depth 10: loop size")
ax2.set_xticks([3, 5, 7, 9])
ax2.set_ylim(bottom=0)
ax2.legend(fontsize=8)
fig.tight_layout()
fig.savefig("docs/speed/closed.png", dpi=100)
date = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
with open("docs/speed/closed.md", "w") as f:
    f.write("# loopdyn and RBDL on closed chains, side by side\n\n")
    f.write("Written by `benches/compare_closed.sh`; do not edit by hand.\n\n")
    f.write(f"- date: {date}\n- machine: {machine}\n- command: `bash benches/compare_closed.sh {rounds}`\n")
    f.write(f"- method: {rounds} rounds; in each, the two programs run one after the other, the order swapping every round, each timing one batch of 2000 samples per robot (the same 1000 samples, cycled). loopdyn: `Pipeline::step` (closure solved, warm-started, and τ_c); RBDL: `InverseDynamicsConstraints` given the full consistent state. A round's ratio is loopdyn over RBDL; the table gives the median times (ns per sample), the median ratio, the interquartile range of the ratios, and the largest difference of τ_c over the samples (N·m).\n\n")
    f.write("| model | loopdyn ns | RBDL ns | ratio | spread | max \\|Δτ_c\\| |\n|---|---:|---:|---:|---:|---:|\n")
    f.write("\n".join(rows) + "\n\n")
    f.write("![time per sample against depth and loop size](closed.png)\n\n")
    f.write(f"`{last}`\n")
PY
