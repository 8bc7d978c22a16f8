"""`pendres map --verify`: the slow flow against the full equations over a tiny grid.

References: the slow flow's stable steady states from the algebraic solver
(`model.solve`, not the time integration the map uses), `pendres.verify` run at
the same parameters (its rest start is the map's start), and the error formula
written out by hand.
"""

from __future__ import annotations

import json

import h5py
import numpy as np
import pytest
from click.testing import CliRunner

from pendres import models, verify as vf
from pendres.attractor import CLASSES
from pendres.cli.main import cli
from pendres.verify import VERDICTS
from pendres.config import load_scene
from pendres.params import Axis

from conftest import ROOT

FIG5 = str(ROOT / "configs" / "fig5.yaml")
SMALL = ("params.rx=0.0005", "params.f2=0.0003")
GRID = ["--x-from", "-0.012", "--x-to", "0.004", "--x-num", "3",
        "--y-from", "0.0002", "--y-to", "0.0006", "--y-num", "2"]


@pytest.fixture(scope="module")
def vmap():
    sc = load_scene(FIG5, SMALL)
    return sc, vf.validity_map(sc, Axis("sigma2", -0.012, 0.004, 3), Axis("f2", 0.0002, 0.0006, 2))


def test_validity_map_against_independent_references(vmap):
    sc, vm = vmap
    model = models.get(sc.model)
    assert vm.difference.shape == (2, 3) and vm.full_class.shape == (2, 3)
    compared = 0
    for j, f2 in enumerate(vm.y_values):
        for i, s2 in enumerate(vm.x_values):
            params = sc.params.replace(sigma2=float(s2), f2=float(f2))
            # the slow flow's answer is one of its stable steady states (algebraic solver)
            st = model.solve(model.flow(params, sc.coefficients))
            stable = [(float(st.a1[k]), float(st.a2[k])) for k in range(int(st.count)) if st.stable[k]]
            if vm.slow_steady[j, i]:
                assert min(abs(a2 - vm.slow_a2[j, i]) + abs(a1 - vm.slow_a1[j, i])
                           for a1, a2 in stable) < 1e-5
            # the full equations' attractor from rest is what pendres.verify's rest start finds
            ref = vf.verify(params, sc.coefficients, starts=0).starts[0]["measured"]
            assert CLASSES[vm.full_class[j, i]] == ref.kind
            if ref.kind == "steady":
                assert vm.full_a2[j, i] == pytest.approx(ref.a2, rel=1e-12)
            if np.isfinite(vm.difference[j, i]):
                compared += 1
                floors = (0.003, 0.005)          # 1 % of the validity bounds a1 <= 0.3, a2 <= 0.5
                by_hand = max(abs(vm.full_a1[j, i] - vm.slow_a1[j, i]) / max(vm.slow_a1[j, i], floors[0]),
                              abs(vm.full_a2[j, i] - vm.slow_a2[j, i]) / max(vm.slow_a2[j, i], floors[1]))
                assert vm.difference[j, i] == pytest.approx(by_hand, rel=1e-12)
    assert compared >= 4
    assert np.nanmax(vm.difference) < 0.05      # weak forcing: the slow flow within 5 %


def test_map_verify_hdf5_json_plot(tmp_path):
    out, fig = tmp_path / "m.h5", tmp_path / "m.png"
    args = ["map", "sigma2", "f2", FIG5, "--set", SMALL[0], "--set", SMALL[1], *GRID, "--verify",
            "--jobs", "1"]
    r = CliRunner().invoke(cli, [*args, "--format", "json", "-o", str(out), "--plot", str(fig)])
    d = json.loads(r.output)
    # one exit rule: 1 when a steady slow-flow answer inside the validity range is not confirmed
    counting = [v for row, ok in zip(d["verdict"], d["valid"]) for v, o in zip(row, ok)
                if v is not None and o]
    assert r.exit_code == (0 if all(v == "confirmed" for v in counting) else 1), r.output
    assert d["ok"] is (r.exit_code == 0)
    flat = [v for row in d["verdict"] for v in row if v is not None]
    assert d["counts"] == {v: flat.count(v) for v in VERDICTS}
    assert d["x"]["parameter"] == "sigma2" and len(d["difference"]) == 2 and len(d["difference"][0]) == 3
    assert d["start"] == {"z": 0.0, "zdot": 0.0, "phi": 0.0, "phidot": 0.0}
    with h5py.File(out, "r") as f:
        assert f.attrs["kind"] == "validity map" and f.attrs["map_x"] == "sigma2"
        assert f["difference"].shape == (2, 3)
        assert [f["difference"].dims[k].keys()[0] for k in (0, 1)] == ["f2", "sigma2"]
        got = f["difference"][()]
        codes = f["verdict"][()]
        assert f["verdict"].attrs["flag_meanings"] == " ".join(VERDICTS)
        assert [[None if c < 0 else VERDICTS[c] for c in row] for row in codes.tolist()] == d["verdict"]
    ref = np.array([[np.nan if v is None else v for v in row] for row in d["difference"]])
    np.testing.assert_array_equal(np.isnan(got), np.isnan(ref))
    assert fig.stat().st_size > 0


def test_map_verify_with_curves_is_refused():
    r = CliRunner().invoke(cli, ["map", FIG5, "--verify", "--curves"])
    assert r.exit_code == 2
    assert r.output.strip() == "Error: --verify: got 'with --curves', expected one of --verify, --curves"
