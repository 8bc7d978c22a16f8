"""Resonance conditions: the table of pendres.resonances is what the derivation reveals, the
distances are right, and `pendres resonances` reports them."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
import sympy as sp

from pendres import resonances
from pendres.params import Params
from conftest import subprocess_env

ROOT = Path(__file__).resolve().parent.parent


@pytest.mark.slow
def test_table_is_the_derivations_small_denominators(derivation):
    """Every linear denominator of the generic expansion is one condition of the table and
    vice versa: each condition's distance, as a function of the frequencies, is (up to the
    sign of |1 - w|) a multiple of one derived factor."""
    d = derivation
    factors = d.denominators()
    P, P1, P2, PY, W = d.px, d.p1, d.p2, d.py, d.w
    # the table's conditions as expressions (|1 - w| gives the two factors py -+ (1 - w))
    table = {"px~1": [P - 1], "p1~1": [P1 - 1], "p2~w": [P2 - W], "py~w": [PY - W],
             "px~2w": [P - 2 * W], "1~2w": [W - sp.Rational(1, 2)],
             "py~1+w": [PY - W - 1], "py~|1-w|": [PY + W - 1, PY - W + 1]}
    assert set(table) == set(resonances.BY_KEY)
    flat = [sp.expand(e) for es in table.values() for e in es]
    assert {sp.expand(f) for f in factors} == set(flat)
    # and the table's distance functions vanish exactly there
    p = Params(w=0.3, px=0.6, p1=1.0, p2=0.3, py=0.7, rx=1, ry=1, f1=1, f2=1)
    assert resonances.BY_KEY["px~2w"].distance(p) == pytest.approx(0)
    assert resonances.BY_KEY["p1~1"].distance(p) == 0
    assert resonances.BY_KEY["p2~w"].distance(p) == 0
    assert resonances.BY_KEY["py~|1-w|"].distance(p) == pytest.approx(0)
    assert resonances.BY_KEY["py~1+w"].distance(Params(w=0.3, py=1.3)) == pytest.approx(0)
    assert resonances.BY_KEY["1~2w"].distance(Params(w=0.5)) == 0


def test_distances_near_and_coverage():
    p = Params(w=0.51, px=1.01, rx=1e-3, ry=1e-3, py=0.5)
    rows = {r["key"]: r for r in resonances.table(p)}
    assert rows["1~2w"]["distance"] == pytest.approx(-0.02) and rows["1~2w"]["near"]
    assert rows["px~1"]["near"] and rows["px~2w"]["distance"] == pytest.approx(-0.01)
    assert rows["py~w"]["near"] and rows["py~w"]["covered_by"] == []
    assert not rows["p1~1"]["matters"] and not rows["p1~1"]["near"]   # f1 = 0
    assert rows["1~2w"]["covered_by"] == ["internal-1:2"]
    near = {r["key"] for r in resonances.uncovered_near(p, "primary")}
    assert near == {"1~2w", "px~2w", "py~w", "py~|1-w|"}
    assert {r["key"] for r in resonances.uncovered_near(p, "internal-1:2")} == {"py~w", "py~|1-w|"}
    lines = resonances.warning_lines(p, "primary")
    assert any("1 = 2w" in x and "internal-1:2 covers it" in x for x in lines)
    assert all(x.startswith("Warning: ") and "\n" not in x for x in lines)


def _run(*args):
    env = subprocess_env()
    return subprocess.run([sys.executable, "-m", "pendres.cli.main", *args], capture_output=True,
                          text=True, env=env, cwd=ROOT)


def test_cli_json_and_text():
    r = _run("resonances", "configs/fig2.yaml", "--format", "json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    keys = [x["key"] for x in out["resonances"]]
    assert keys == [c.key for c in resonances.CONDITIONS]
    px = {x["key"]: x for x in out["resonances"]}["px~1"]
    assert px["distance"] == pytest.approx(-0.02) and px["near"]
    r = _run("resonances", "configs/fig2.yaml", "--set", "params.w=0.5")
    assert r.returncode == 0 and "1 = 2w" in r.stdout
    r = _run("resonances", "configs/fig2.yaml", "--set", "params.w=-1")
    assert r.returncode == 2 and r.stderr.startswith("Error: params.w") and r.stderr.count("\n") == 1
