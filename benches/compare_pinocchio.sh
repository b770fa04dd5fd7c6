#!/usr/bin/env bash
# loopdyn against Pinocchio side by side in one run. Pinocchio is timed twice: the `pin` wheel's
# compiled library (baseline x86-64, reading the URDF files) and a header-only -march=native
# build of the same timing program (reading benches/pinocchio_dump.py's text of the models the
# wheel built, so that nothing of the differently aligned library is linked; both print a
# checksum of τ, compared here). The three programs alternate at the batch level for ROUNDS
# rounds (default 61), in an order that rotates every round: each run times one batch of 2000
# calls per cell, so a load that comes and goes hits all three alike. Each round gives a ratio per cell (loopdyn over the faster
# Pinocchio build of that round); the table gives the median times, the median ratio and its
# interquartile spread. Then the closed-chain line (five-link τ_c + η for every mass,
# warm-started as in a stream, against 1.5 × Pinocchio's tree RNEA); last line
# `worst ratio R (model, algorithm)`, from the median ratios.
# The same table, with the date, the machine and the command, is written to
# docs/speed/pinocchio.md. Not a test (speed is measured here, never asserted).
# usage: benches/compare_pinocchio.sh [ROUNDS]
set -euo pipefail
cd "$(dirname "$0")/.."
ROUNDS=${1:-61}
VENV=benches/.venv
if [ ! -x "$VENV/bin/python" ]; then
  python3 -m venv "$VENV"
  "$VENV/bin/pip" install --quiet --disable-pip-version-check pin==4.1.0 example-robot-data==6.0.0 cmeel-eigen cmeel-urdfdom-headers
fi
P=$(ls -d "$VENV"/lib/python3*/site-packages/cmeel.prefix)
R="$P/share/example-robot-data/robots"
DEFS="-DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS -DBOOST_MPL_LIMIT_LIST_SIZE=30 -DBOOST_MPL_LIMIT_VECTOR_SIZE=30 -DBOOST_FUSION_INVOKE_MAX_ARITY=12"
WHEEL=target/pinocchio_timing
NATIVE=target/pinocchio_timing_native
mkdir -p target/pinocchio_models
if [ ! -x "$WHEEL" ] || [ benches/pinocchio_timing.cpp -nt "$WHEEL" ]; then
  # Against the wheel's library: its ABI (no -march=native) and the definitions its CMake
  # config exports.
  g++ -O3 -std=c++17 -DNDEBUG $DEFS -DPINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION -DPINOCCHIO_WITH_URDFDOM \
    -DPINOCCHIO_URDFDOM_HEADERS_MAJOR_VERSION=3 -DPINOCCHIO_URDFDOM_HEADERS_MINOR_VERSION=0 -DPINOCCHIO_URDFDOM_HEADERS_PATCH_VERSION=0 \
    -I"$P/include" -I"$P/include/eigen3" -I"$P/include/urdfdom_headers" -I"$P/include/urdfdom" \
    benches/pinocchio_timing.cpp -o "$WHEEL" \
    -L"$P/lib" -lpinocchio_default -lpinocchio_parsers -lurdfdom_model -lboost_filesystem -lboost_serialization -Wl,-rpath,"$P/lib"
fi
if [ ! -x "$NATIVE" ] || [ benches/pinocchio_timing.cpp -nt "$NATIVE" ]; then
  echo "building the header-only -march=native Pinocchio peer (about 2 min)..." >&2
  g++ -O3 -march=native -std=c++17 -DNDEBUG $DEFS -DPINOCCHIO_FROM_DUMP -I"$P/include" -I"$P/include/eigen3" \
    benches/pinocchio_timing.cpp -o "$NATIVE"
fi
MODELS=(five_link urdf/five_link.urdf palletizer urdf/palletizer.urdf
        ur5 "$R/ur_description/urdf/ur5_robot.urdf" panda "$R/panda_description/urdf/panda.urdf"
        talos "$R/talos_data/robots/talos_full_v2.urdf")
DUMPS=()
for ((i = 0; i < ${#MODELS[@]}; i += 2)); do
  d="target/pinocchio_models/${MODELS[i]}.txt"
  "$VENV/bin/python" benches/pinocchio_dump.py "${MODELS[i + 1]}" > "$d"
  DUMPS+=("${MODELS[i]}" "$d")
done
cargo build --release --bench compare --quiet 2>/dev/null || cargo build --release --bench compare
LOOPDYN=$(ls -t target/release/deps/compare-* | grep -v '\.d$' | head -1)
OUT=$(mktemp -d)
mkdir -p docs/speed
export BATCHES=1
run() {
  case $1 in
    loopdyn) "$LOOPDYN" "${MODELS[@]}" > "$OUT/loopdyn.$2" ;;
    wheel) "$WHEEL" "${MODELS[@]}" > "$OUT/wheel.$2" ;;
    native) "$NATIVE" "${DUMPS[@]}" > "$OUT/native.$2" ;;
  esac
}
# The order rotates every round, so that none of the three always follows the same one.
ORDERS=("loopdyn wheel native" "wheel native loopdyn" "native loopdyn wheel")
for r in $(seq "$ROUNDS"); do
  for who in ${ORDERS[$((r % 3))]}; do run "$who" "$r"; done
done
CPU=$(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ *//')
MACHINE="$CPU, $(nproc) cores, Linux $(uname -r)"
python3 - "$OUT" "$ROUNDS" "$MACHINE" <<'PY'
import datetime, statistics, sys
out, rounds, machine = sys.argv[1], int(sys.argv[2]), sys.argv[3]
def read(who):
    """Per cell: the times of every round, in order."""
    t = {}
    for r in range(1, rounds + 1):
        for line in open(f"{out}/{who}.{r}"):
            model, alg, ns = line.split()
            t.setdefault((model, alg), []).append(float(ns))
    return t
def quartiles(v):
    q = statistics.quantiles(v, n=4, method="inclusive") if len(v) > 1 else [v[0]] * 3
    return q[0], statistics.median(v), q[2]
mine, wheel, native = read("loopdyn"), read("wheel"), read("native")
for k in wheel:
    if k[1] == "check" and abs(wheel[k][0] - native[k][0]) > 1e-9 * max(1.0, abs(wheel[k][0])):
        sys.exit(f"{k[0]}: the native build's model differs from the wheel's (sum of tau {native[k][0]} vs {wheel[k][0]})")
rows, lines = [], []
print(f"{'model':<12} {'algorithm':<17} {'loopdyn ns':>10} {'Pin. wheel':>11} {'Pin. native':>12} {'ratio':>6} {'spread':>13}")
worst = None
med = statistics.median
for k in mine:
    if k not in wheel or k[1] == "check":
        continue
    # The ratio of each round: the three programs ran one after the other in it.
    ratios = [m / min(w, n) for m, w, n in zip(mine[k], wheel[k], native[k])]
    lo, ratio, hi = quartiles(ratios)
    m, w, n = med(mine[k]), med(wheel[k]), med(native[k])
    print(f"{k[0]:<12} {k[1]:<17} {m:>10.0f} {w:>11.0f} {n:>12.0f} {ratio:>6.2f} {lo:>6.2f}-{hi:<6.2f}")
    rows.append(f"| {k[0]} | {k[1]} | {m:.0f} | {w:.0f} | {n:.0f} | {ratio:.2f} | {lo:.2f}–{hi:.2f} |")
    if worst is None or ratio > worst[0]:
        worst = (ratio, k)
for k in mine:
    if k[1] == "tau_c_mass_eta":
        ratios = [m / min(w, n) for m, w, n in zip(mine[k], wheel[(k[0], "rnea")], native[(k[0], "rnea")])]
        base = med([min(w, n) for w, n in zip(wheel[(k[0], "rnea")], native[(k[0], "rnea")])])
        # Every robot with passive joints (loops, or mimic joints as in Panda's and Talos's
        # grippers) gets this line; the target is the five-link robot's.
        target = "; target <= 1.5" if k[0] == "five_link" else ""
        line = f"constrained {k[0]}: tau_c + eta(all masses) {med(mine[k]):.0f} ns = {med(ratios):.2f} x Pinocchio's tree RNEA ({base:.0f} ns{target})"
        print(line)
        lines.append(line)
last = f"worst ratio {worst[0]:.2f} ({worst[1][0]}, {worst[1][1]})"
print(last)
date = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
with open("docs/speed/pinocchio.md", "w") as f:
    f.write("# loopdyn and Pinocchio, side by side\n\n")
    f.write("Written by `benches/compare_pinocchio.sh`; do not edit by hand.\n\n")
    f.write(f"- date: {date}\n- machine: {machine}\n- command: `bash benches/compare_pinocchio.sh {rounds}`\n")
    f.write(f"- method: {rounds} rounds; in each, the three programs run one after the other, in an order that rotates every round, each timing one batch of 2000 calls per cell on one state. A round's ratio is loopdyn over the faster Pinocchio build in that round; the table gives the median times (ns per call), the median ratio and the interquartile range of the ratios.\n\n")
    f.write("| model | algorithm | loopdyn ns | Pinocchio wheel ns | Pinocchio native ns | ratio | spread |\n|---|---|---:|---:|---:|---:|---:|\n")
    f.write("\n".join(rows) + "\n\n")
    for line in lines:
        f.write(f"- {line}\n")
    f.write(f"\n`{last}`\n")
PY
