"""Accuracy near a singular loop configuration, against the 80-digit reference of
tests/singular.py: a planar five-bar and a slider-crank driven at the piston, each approached
to 1e-12 rad (1e-11 m) of the configuration where its two assembly branches meet. τ_c and
the passive positions stay within 10× of what double precision can do at best there; the
`loop_condition` column grows as the distance's inverse square root and is warned about past
1e4; at the singular configuration itself `solve` fails with the reason."""

import csv
import io
import os
import subprocess

import mpmath as mp
import pytest

from singular import FiveBar, SliderCrank, floor

BIN = os.environ.get("LOOPDYN_BIN", "target/release/loopdyn")
CASES = [(FiveBar(), [1e-1, 1e-2, 1e-4, 1e-6, 1e-8, 1e-10, 1e-12]),
         (SliderCrank(), [1e-1, 1e-2, 1e-4, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10, 1e-11])]


def solve(tmp_path, mech, rows):
    urdf = tmp_path / "mech.urdf"
    urdf.write_text(mech.urdf())
    header = ["t"] + [f"{k}:{j}" for k in ("q", "dq", "ddq") for j in mech.ACTUATED]
    lines = [",".join(header)] + [",".join(repr(float(v)) for v in [i] + list(r)) for i, r in enumerate(rows)]
    states = tmp_path / "states.csv"
    states.write_text("\n".join(lines) + "\n")
    return subprocess.run([BIN, "solve", str(urdf), "--states", str(states)], capture_output=True, text=True, timeout=60)


@pytest.mark.parametrize("moving", [False, True], ids=["static", "moving"])
@pytest.mark.parametrize("mech,deltas", CASES, ids=["five_bar", "slider_crank"])
def test_torques_near_a_singular_loop_are_as_exact_as_doubles_allow(tmp_path, mech, deltas, moving):
    na = len(mech.ACTUATED)
    dqa, ddqa = ([0.3, -0.2][:na], [0.5, 0.1][:na]) if moving else ([0.0] * na, [0.0] * na)
    states = [mech.toward(d) + dqa + ddqa for d in deltas]
    p = solve(tmp_path, mech, states)
    assert p.returncode == 0, p.stderr
    out = list(csv.DictReader(io.StringIO(p.stdout)))
    assert len(out) == len(deltas)
    conditions = []
    for d, row, o in zip(deltas, states, out):
        tau, tau_floor, q, q_floor = floor(mech, row[:na], dqa, ddqa)
        got = [mp.mpf(o[f"tau:{j}"]) for j in mech.ACTUATED]
        scale = max(1, max(abs(t) for t in tau))
        err = max(abs(g - t) for g, t in zip(got, tau))
        assert err <= 10 * max(tau_floor, mp.mpf(1e-15) * scale), (d, err, tau_floor)
        got_q = [mp.mpf(o[f"q:{j}"]) for j in mech.PASSIVE]
        err_q = max(abs(g - t) for g, t in zip(got_q, q))
        assert err_q <= 10 * max(q_floor, mp.mpf(1e-15)), (d, err_q, q_floor)
        conditions.append(float(o["loop_condition"]))
    # κ ∝ δ^(-1/2) where two branches meet: the same constant within a factor of 2.
    scaled = [c * d ** 0.5 for c, d in zip(conditions, deltas) if d <= 1e-4]
    assert max(scaled) < 2 * min(scaled), scaled
    past = sum(c > 1e4 for c in conditions)
    assert past > 0
    assert f"{past} rows are near a singular loop configuration" in p.stderr, p.stderr


@pytest.mark.parametrize("mech,deltas", CASES, ids=["five_bar", "slider_crank"])
def test_the_singular_configuration_itself_is_an_error(tmp_path, mech, deltas):
    na = len(mech.ACTUATED)
    rows = [mech.toward(d) + [0.0] * 2 * na for d in (1e-2, 1e-6, 0.0)]
    p = solve(tmp_path, mech, rows)
    assert p.returncode == 1 and p.stdout == "", (p.returncode, p.stdout)
    assert "states.csv:4: t = 2: the loop is singular here" in p.stderr, p.stderr
