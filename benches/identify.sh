#!/usr/bin/env bash
# The identification workflow's speed: `loopdyn identify` of 100 s of palletizer data at 1 kHz
# (10⁵ samples: positions and torques) per method, and the closed-chain regressor's
# throughput (`identify`'s stack: closure, Y_c and its rows, per sample) on the five-link
# robot, the five-link robot with explicit couplings and the palletizer, from criterion. The
# data: `loopdyn excite` (100 s, 5 harmonics of 0.1 Hz), torques by `loopdyn solve` with 0.5 N·m
# Gaussian noise. Each identify is run RUNS times (default 5), the median kept. Writes
# docs/speed/identify.md with the date, the machine and the command. Not a test.
# usage: benches/identify.sh [RUNS]
set -euo pipefail
cd "$(dirname "$0")/.."
RUNS=${1:-5}
cargo build --release --bin loopdyn
L=target/release/loopdyn
W=$(mktemp -d)
trap 'rm -rf "$W"' EXIT
U=urdf/palletizer.urdf
$L excite "$U" --duration 100 --harmonics 5 --base-frequency 0.1 --rate 1000 --iterations 100 -o "$W/traj.csv" 2> "$W/excite.txt"
$L solve "$U" --states "$W/traj.csv" > "$W/solved.csv"
# t and q: of the trajectory, tau: of the solve, noise by Box–Muller from a fixed seed.
awk -F, 'BEGIN { srand(1); OFS = "," }
  NR == FNR { if (FNR == 1) { for (i = 1; i <= NF; i++) if ($i ~ /^tau:/) tc[++nt] = i; h = "" ; for (k = 1; k <= nt; k++) h = h "," $tc[k] ; th = h } else { for (k = 1; k <= nt; k++) tau[FNR, k] = $tc[k] } ; next }
  FNR == 1 { line = $1; for (i = 2; i <= NF; i++) if ($i ~ /^q:/) { qc[++nq] = i; line = line "," $i } ; print line th; next }
  { line = $1; for (k = 1; k <= nq; k++) line = line "," $qc[k]
    for (k = 1; k <= nt; k++) { u = rand(); v = rand(); if (u < 1e-300) u = 1e-300
      line = line "," (tau[FNR, k] + 0.5 * sqrt(-2 * log(u)) * cos(6.283185307179586 * v)) }
    print line }' "$W/solved.csv" "$W/traj.csv" > "$W/data.csv"
ROWS=$(($(wc -l < "$W/data.csv") - 1))
median() { sort -g | awk '{ a[NR] = $1 } END { print a[int((NR + 1) / 2)] }'; }
declare -A T
for method in ols wls physical; do
  T[$method]=$(for _ in $(seq "$RUNS"); do
    s=$(date +%s.%N)
    $L identify "$U" --data "$W/data.csv" --method "$method" -o "$W/out.urdf" 2> "$W/identify.txt"
    e=$(date +%s.%N)
    echo "$e - $s" | bc -l
  done | median)
done
USED=$(grep -o 'from [0-9]* samples' "$W/identify.txt" | grep -o '[0-9]*')
cargo bench --bench dynamics -- identify_stack > "$W/bench.txt" 2>&1
CPU=$(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ *//')
python3 - "$ROWS" "$USED" "${T[ols]}" "${T[wls]}" "${T[physical]}" "$CPU, $(nproc) cores, Linux $(uname -r)" "$RUNS" <<'PY'
import datetime, json, pathlib, sys
rows, used, ols, wls, physical, machine, runs = sys.argv[1:]
crit = pathlib.Path("target/criterion")
lines = []
for robot in ("five_link", "five_link_explicit", "palletizer"):
    e = json.loads((crit / f"{robot}_identify_stack" / "1000 samples" / "new" / "estimates.json").read_text())
    per = e["median"]["point_estimate"] / 1000 / 1000  # µs per sample
    lines.append(f"| {robot} | {per:.2f} | {1 / per:.2f} |")
date = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
out = pathlib.Path("docs/speed/identify.md")
with out.open("w") as f:
    f.write("# Identification\n\nWritten by `bash benches/identify.sh`; do not edit by hand.\n\n")
    f.write(f"- date: {date}\n- machine: {machine}\n- command: `bash benches/identify.sh {runs}`\n\n")
    f.write(f"`loopdyn identify urdf/palletizer.urdf` on {rows} samples (100 s at 1 kHz; {used} used after "
            "filtering, decimation and the samples near velocity reversals), wall time including the "
            f"load, the base parameters and the outputs, median of {runs} runs:\n\n")
    f.write("| method | s |\n|---|---:|\n")
    f.write(f"| ols | {float(ols):.2f} |\n| wls | {float(wls):.2f} |\n| physical | {float(physical):.2f} |\n\n")
    f.write("The closed-chain regressor as `identify` stacks it (closure warm-started along a 1 kHz stream, "
            "Y_c of every standard parameter, its rows; criterion median over 1000 samples):\n\n")
    f.write("| robot | µs per sample | 10⁶ samples/s |\n|---|---:|---:|\n")
    f.write("\n".join(lines) + "\n")
print(out.read_text())
PY
