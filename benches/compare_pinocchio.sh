#!/usr/bin/env bash
# loopdyn against Pinocchio (the `pin` wheel's compiled library), side by side in one run:
# builds benches/pinocchio_timing.cpp against the wheel, times the same algorithms on the same
# URDF files the same way, alternating the two programs for several rounds, and prints the
# median of each: model, algorithm, loopdyn ns, Pinocchio ns, ratio; last line the worst ratio.
# Not a test (speed is measured here, never asserted). usage: benches/compare_pinocchio.sh [ROUNDS]
set -euo pipefail
cd "$(dirname "$0")/.."
ROUNDS=${1:-3}
VENV=benches/.venv
if [ ! -x "$VENV/bin/python" ]; then
  python3 -m venv "$VENV"
  "$VENV/bin/pip" install --quiet --disable-pip-version-check pin==4.1.0 example-robot-data==6.0.0 cmeel-eigen cmeel-urdfdom-headers
fi
P=$(ls -d "$VENV"/lib/python3*/site-packages/cmeel.prefix)
R="$P/share/example-robot-data/robots"
BIN=target/pinocchio_timing
if [ ! -x "$BIN" ] || [ benches/pinocchio_timing.cpp -nt "$BIN" ]; then
  mkdir -p target
  # The wheel's library is a baseline x86-64 build: compile against it with the same ABI
  # (no -march=native), and the definitions its CMake config exports.
  g++ -O3 -std=c++17 -DNDEBUG \
    -DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS -DBOOST_MPL_LIMIT_LIST_SIZE=30 -DBOOST_MPL_LIMIT_VECTOR_SIZE=30 \
    -DBOOST_FUSION_INVOKE_MAX_ARITY=12 -DPINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION -DPINOCCHIO_WITH_URDFDOM \
    -DPINOCCHIO_URDFDOM_HEADERS_MAJOR_VERSION=3 -DPINOCCHIO_URDFDOM_HEADERS_MINOR_VERSION=0 -DPINOCCHIO_URDFDOM_HEADERS_PATCH_VERSION=0 \
    -I"$P/include" -I"$P/include/eigen3" -I"$P/include/urdfdom_headers" -I"$P/include/urdfdom" \
    benches/pinocchio_timing.cpp -o "$BIN" \
    -L"$P/lib" -lpinocchio_default -lpinocchio_parsers -lurdfdom_model -lboost_filesystem -lboost_serialization -Wl,-rpath,"$P/lib"
fi
MODELS=(five_link urdf/five_link.urdf palletizer urdf/palletizer.urdf
        ur5 "$R/ur_description/urdf/ur5_robot.urdf" panda "$R/panda_description/urdf/panda.urdf"
        talos "$R/talos_data/robots/talos_full_v2.urdf")
cargo build --release --bench compare --quiet 2>/dev/null || cargo build --release --bench compare
LOOPDYN=$(ls -t target/release/deps/compare-* | grep -v '\.d$' | head -1)
OUT=$(mktemp -d)
for r in $(seq "$ROUNDS"); do
  "$LOOPDYN" "${MODELS[@]}" > "$OUT/loopdyn.$r"
  "$BIN" "${MODELS[@]}" > "$OUT/pinocchio.$r"
done
python3 - "$OUT" "$ROUNDS" <<'PY'
import statistics, sys
out, rounds = sys.argv[1], int(sys.argv[2])
def read(who):
    t = {}
    for r in range(1, rounds + 1):
        for line in open(f"{out}/{who}.{r}"):
            model, alg, ns = line.split()
            t.setdefault((model, alg), []).append(float(ns))
    return {k: statistics.median(v) for k, v in t.items()}
mine, theirs = read("loopdyn"), read("pinocchio")
print(f"{'model':<12} {'algorithm':<18} {'loopdyn ns':>11} {'Pinocchio ns':>13} {'ratio':>7}")
worst = None
for k in mine:
    ratio = mine[k] / theirs[k]
    print(f"{k[0]:<12} {k[1]:<18} {mine[k]:>11.0f} {theirs[k]:>13.0f} {ratio:>7.2f}")
    if worst is None or ratio > worst[0]:
        worst = (ratio, k)
print(f"worst ratio {worst[0]:.2f} ({worst[1][0]}, {worst[1][1]})")
PY
