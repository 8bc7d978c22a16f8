"""The Runge-Kutta core: self-checking tableaus, the one status table, the
stepper on other right-hand sides, and numba's on-disk cache.

References: closed forms (harmonic and damped oscillators), the README's
status table, hand-broken tableaus, and a second process for the cache.
"""

from __future__ import annotations

import dataclasses
import json
import math
import re
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest
from click.testing import CliRunner
from numba import njit

from pendres import integrate as ig
from pendres import modulation as M
from pendres.models import PRIMARY
from pendres.models.integration import SLOW_METHOD, integrate as integrate_slow
from pendres.models.primary.flow import slow_rhs
from pendres.cli.main import cli
from pendres.models.primary.flow import SlowFlow
from pendres.status import MESSAGES, Status, describe
from pendres.tableaus import DOP853, DOPRI5, ButcherTableau
from conftest import subprocess_env

ROOT = Path(__file__).resolve().parent.parent
FIG2 = str(ROOT / "configs" / "fig2.yaml")


# --- tableaus ---------------------------------------------------------------------
def test_tableaus_refuse_inconsistent_coefficients():
    fields = {f.name: getattr(DOPRI5, f.name) for f in dataclasses.fields(DOPRI5)}
    bad_c = dict(fields, c=DOPRI5.c + np.r_[0, 1e-9, 0, 0, 0, 0])
    with pytest.raises(ValueError, match="row sums"):
        ButcherTableau(**bad_c)
    bad_b = dict(fields, b=DOPRI5.b * (1 + 1e-9))
    with pytest.raises(ValueError, match="weights b"):
        ButcherTableau(**bad_b)
    bad_e = dict(fields, error=DOPRI5.error + 1e-9)
    with pytest.raises(ValueError, match="error weights"):
        ButcherTableau(**bad_e)
    implicit = DOPRI5.A.copy()
    implicit[1, 1] = 0.1
    with pytest.raises(ValueError, match="lower triangular"):
        ButcherTableau(**dict(fields, A=implicit))
    # and the shipped ones are read-only data
    with pytest.raises(ValueError):
        DOP853.A[0, 0] = 1.0


# --- status table -----------------------------------------------------------------
def test_status_integers_are_the_full_odes_and_every_status_has_a_message():
    assert {s.name: int(s) for s in Status} == {
        "SUCCESS": 0, "PAUSED": 1, "DOMAIN": -1, "NONFINITE": -2, "MAX_STEPS": -3,
        "STEP_TOO_SMALL": -4}
    assert set(MESSAGES) == set(Status)
    for s in Status:
        assert describe(s, t=1.0, t_bad=2.0, t_end=3.0).startswith(MESSAGES[s]) \
            or s is Status.MAX_STEPS
    assert describe(Status.MAX_STEPS, t=2.5, max_steps=7) == "max_steps = 7 steps taken; stopped at t = 2.5"
    assert ig.SUCCESS is Status.SUCCESS and ig.STEP_TOO_SMALL is Status.STEP_TOO_SMALL


def test_readme_documents_the_status_table():
    """Every row of the README's table is the code's (integer, name, text)."""
    text = (ROOT / "README.md").read_text()
    rows = re.findall(r"^\| (-?\d+) \| `(\w+)` \| (.+?) \|$", text, flags=re.M)
    assert len(rows) == len(Status) - 1          # PAUSED never reaches a file
    for code, name, msg in rows:
        s = Status[name]
        assert int(code) == int(s)
        assert msg.split(" (full ODE")[0] == MESSAGES[s]


FLOW = SlowFlow(c1=0.002, c2=0.004, sigma1=-0.02, sigma2=0.03, F1=5e-4, F2=1e-3,
                alpha=0.5, beta=-0.3, gamma=0.2)
Y0 = np.array([0.01, -0.02, 0.0, 0.03])


def test_slow_flow_statuses_are_the_shared_ones():
    t = np.linspace(0.0, 1000.0, 101)
    sol = integrate_slow(PRIMARY, FLOW, Y0, t, max_steps=5)
    assert sol.status == Status.MAX_STEPS == -3
    assert sol.nsteps == 5 and sol.message.startswith("max_steps = 5 steps taken")
    reached = t <= sol.t_final
    assert np.isfinite(sol.y[reached]).all() and np.isnan(sol.y[~reached]).all()
    # a non-finite start: NONFINITE (-2), not the slow flow's old -3
    sol = integrate_slow(PRIMARY, FLOW, np.array([np.nan, 0, 0, 0]), t)
    Y, status = sol.y, int(sol.status)
    assert status == Status.NONFINITE == -2 and np.isnan(Y[1:]).all()
    # negative damping, linear flow: a1 = 0.0224 exp(1000 t), and the kernel's a1^2
    # overflows (1e308) at t = ln(sqrt(1.8e308) / 0.0224) / 1000 = 0.3587; no step avoids it
    blow = SlowFlow(c1=-2000.0, c2=0.0, sigma1=0.0, sigma2=0.0, F1=0.0, F2=0.0,
                    alpha=0.0, beta=0.0, gamma=0.0)
    sol = integrate_slow(PRIMARY, blow, Y0, t, max_steps=100_000)
    assert sol.status in (Status.NONFINITE, Status.STEP_TOO_SMALL), sol.message
    assert 0.355 < sol.t_final <= 0.3587


def test_modulate_and_simulate_files_carry_the_same_status_and_message(tmp_path):
    common = ["--set", "time.end=400", "--set", "solver.max_steps=20"]
    mod_out, sim_out = tmp_path / "m.h5", tmp_path / "s.h5"
    r = CliRunner().invoke(cli, ["modulate", FIG2, *common, "-o", str(mod_out), "--format", "json"])
    assert r.exit_code in (0, 3), r.output
    summary = json.loads(r.stdout)
    r = CliRunner().invoke(cli, ["simulate", FIG2, *common, "-o", str(sim_out), "-q"])
    assert r.exit_code == 3, r.output
    for out in (mod_out, sim_out):
        with h5py.File(out, "r") as f:
            assert f.attrs["status"] == int(Status.MAX_STEPS)
            assert f.attrs["complete"] == 0 and f.attrs["steps"] == 20
            assert f.attrs["message"].startswith("max_steps = 20 steps taken; stopped at t = ")
    assert summary["slow_flow"]["status"] == -3
    assert summary["slow_flow"]["message"].startswith("max_steps = 20 steps taken")


# --- the stepper on other right-hand sides -------------------------------------------
@njit(cache=True)
def oscillator_rhs(t, y, p, out):
    """y0'' = -p0^2 y0 as a first-order system of dimension 2."""
    out[0] = y[1]
    out[1] = -p[0] * p[0] * y[0]


@njit(cache=True)
def damped_rhs(t, y, p, out):
    """The same with damping p1: y0'' = -p0^2 y0 - p1 y0' (same code shape, other result)."""
    out[0] = y[1]
    out[1] = -p[0] * p[0] * y[0] - p[1] * y[1]


@pytest.mark.parametrize("method", ["dop853", "dopri5"])
def test_stepper_integrates_any_dimension_and_keeps_right_hand_sides_apart(method):
    t = np.linspace(0.0, 20.0, 201)
    om, c = 1.3, 0.2
    osc = ig.solve(ig.make_stepper(oscillator_rhs, 2, method), [om, c], [1.0, 0.0], t,
                   rtol=1e-11, atol=1e-13)
    dmp = ig.solve(ig.make_stepper(damped_rhs, 2, method), [om, c], [1.0, 0.0], t,
                   rtol=1e-11, atol=1e-13)
    assert osc.status == dmp.status == Status.SUCCESS
    np.testing.assert_allclose(osc.y[:, 0], np.cos(om * t), atol=1e-8)
    wd = math.sqrt(om ** 2 - c ** 2 / 4)      # closed form of the damped oscillator
    exact = np.exp(-c * t / 2) * (np.cos(wd * t) + c / (2 * wd) * np.sin(wd * t))
    np.testing.assert_allclose(dmp.y[:, 0], exact, atol=1e-8)
    assert ig.make_stepper(oscillator_rhs, 2, method) is not ig.make_stepper(damped_rhs, 2, method)


def test_make_stepper_refuses_bad_requests():
    with pytest.raises(ValueError, match="method"):
        ig.make_stepper(oscillator_rhs, 2, "rk4")
    with pytest.raises(ValueError, match="extrema"):
        ig.make_stepper(oscillator_rhs, 2, "dopri5", extrema=True)


def test_fingerprints_separate_right_hand_sides():
    from pendres import ode, ode_sweep
    a = ig.fingerprint(ode.rhs_kernel)
    assert "rhs_kernel" in a
    others = {ig.fingerprint(f) for f in (slow_rhs, ode_sweep.ramp_px_rhs, ode_sweep.ramp_p2_rhs)}
    assert a not in others and len(others) == 3


# --- numba's on-disk cache ----------------------------------------------------------
_PROBE = """
import json, sys
from pendres import integrate as ig, modulation as M, ode
from pendres.models.integration import SLOW_METHOD
from pendres.models.primary.flow import slow_rhs
from pendres.config import load_scene
from pendres.simulation import simulate_scene
sc = load_scene(sys.argv[1], ["time.end=20"])
simulate_scene(sc)
M.modulate_scene(sc)
out = {}
for name, k in (("full", ode.get_kernel("dop853")),
                ("slow", ig.make_stepper(slow_rhs, 4, SLOW_METHOD))):
    out[name] = [sum(k.stats.cache_hits.values()), sum(k.stats.cache_misses.values())]
print(json.dumps(out))
"""


@pytest.mark.slow
def test_kernels_load_from_the_disk_cache_in_a_new_process():
    """Two fresh processes: the second (at the latest) loads both kernels from the cache."""
    env = subprocess_env()
    for _ in range(2):
        r = subprocess.run([sys.executable, "-c", _PROBE, FIG2], capture_output=True, text=True,
                           env=env, timeout=600)
        assert r.returncode == 0, r.stderr
    stats = json.loads(r.stdout)
    assert stats == {"full": [1, 0], "slow": [1, 0]}, stats
