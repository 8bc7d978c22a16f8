"""Coarse sweeps (reliability issue, item 12): the folds and Hopf points of ``pendres sweep``
do not depend on the grid or on the sweep's direction.

Reference values: the folds and Hopf points of 20001-point sweeps of fig4 and fig5 (over the
scenes' ranges), computed once with the unrefined sweep and quoted in ``pendres.refine``:
fig4 folds 0.070291167, 0.075628479, 0.111603511, 0.117549766; fig5 folds -0.072888103,
-0.007024448 and Hopf points 0.0026717, 0.0138763. A fresh 4001-point unrefined sweep is
also computed here as an independent fine-grid reference. fig4's Hopf points: 0.0478175 (the
20001-point sweep) and 0.1116033207, 0.1175495736, each 2e-7 from a fold, from unrefined
4001-point sweeps over [0.1116, 0.111604] and [0.117546, 0.11755] (spacing 1e-9; Newton on
f = 0, Re lambda = 0 from there gives 0.11160332073, 0.11754957357).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pendres import sweeps
from pendres.config import load_scene
from pendres.params import Axis

ROOT = Path(__file__).resolve().parents[2]
FIG4 = load_scene(ROOT / "configs" / "fig4.yaml")
FIG5 = load_scene(ROOT / "configs" / "fig5.yaml")

FIG4_FOLDS = [0.070291167, 0.075628479, 0.111603511, 0.117549766]
FIG5_FOLDS = [-0.072888103, -0.007024448]
FIG5_HOPF = [0.0026717, 0.0138763]
FIG4_HOPF = [0.0478175, 0.1116033207, 0.1175495736]


def _run(scene, num, reverse=False, refine=True):
    a = scene.sweep
    start, stop = (a.stop, a.start) if reverse else (a.start, a.stop)
    return sweeps.sweep_scene(scene, Axis(a.parameter, start, stop, num), refine=refine)


def _hopf(s):
    return sorted(c.value for c in s.changes if c.kind == "hopf")


@pytest.mark.parametrize("num", [11, 21, 101])
@pytest.mark.parametrize("reverse", [False, True])
def test_fig5_folds_and_hopf_points_whatever_the_grid(num, reverse):
    s = _run(FIG5, num, reverse)
    np.testing.assert_allclose(sorted(f.value for f in s.folds), FIG5_FOLDS, atol=2e-9)
    assert all(f.converged for f in s.folds)
    np.testing.assert_allclose(_hopf(s), FIG5_HOPF, atol=1e-7)
    assert s.requested.sum() == num and np.all(np.diff(s.values) * (-1 if reverse else 1) > 0)


@pytest.mark.parametrize("num", [11, 101, 401])
@pytest.mark.parametrize("reverse", [False, True])
def test_fig4_folds_and_hopf_points_whatever_the_grid(num, reverse):
    """Two of the Hopf points lie 2e-7 from a fold, closer than any grid puts a value: the
    fold's spectrum tells that the stability changed between it and its grid neighbour."""
    s = _run(FIG4, num, reverse)
    np.testing.assert_allclose(sorted(f.value for f in s.folds), FIG4_FOLDS, atol=2e-9)
    assert all(f.converged for f in s.folds)
    np.testing.assert_allclose(_hopf(s), FIG4_HOPF, atol=1e-7)
    # each of the two beside a fold: the stable branch born there meets the unstable one
    at_fold = [c for c in s.changes if c.kind == "fold"]
    assert sum(any(abs(c.value - h) < 3e-7 for c in at_fold) for h in FIG4_HOPF[1:]) == 2


@pytest.mark.parametrize("scene", [FIG4, FIG5], ids=["fig4", "fig5"])
def test_direction_does_not_change_the_result(scene):
    up, down = _run(scene, 101), _run(scene, 101, reverse=True)
    # the same refined grid (linspace in the two directions differs in the last bit)
    np.testing.assert_allclose(up.values, down.values[::-1], rtol=0, atol=1e-15)
    np.testing.assert_allclose(sorted(f.value for f in up.folds), sorted(f.value for f in down.folds),
                               atol=1e-10)
    assert [c.kind for c in sorted(up.changes, key=lambda c: c.value)] == \
        [c.kind for c in sorted(down.changes, key=lambda c: c.value)]
    np.testing.assert_allclose(_hopf(up), _hopf(down), atol=1e-10)


@pytest.mark.slow
def test_coarse_refined_equals_fine_unrefined_reference():
    fine = _run(FIG5, 4001, refine=False)
    coarse = _run(FIG5, 21)
    np.testing.assert_allclose(sorted(f.value for f in coarse.folds),
                               sorted(f.value for f in fine.folds), atol=1e-9)
    np.testing.assert_allclose(_hopf(coarse), _hopf(fine), atol=1e-7)


def test_unrefined_coarse_grid_is_what_refinement_fixes():
    """The defect itself: without refinement the 11-point fig4 sweep misses or duplicates folds."""
    s = _run(FIG4, 11, refine=False)
    found = sorted(f.value for f in s.folds if f.converged)
    assert len(found) != 4 or not np.allclose(found, FIG4_FOLDS, atol=1e-6)


def test_family_members_share_the_refined_grid():
    fam = sweeps.sweep_scene(FIG5, Axis("sigma2", -0.1, 0.04, 11), ("c2", (0.003, 0.004)))
    v = fam.sweeps[0].values
    assert all(np.array_equal(s.values, v) for s in fam.sweeps) and v.size > 11
    np.testing.assert_allclose(sorted(f.value for f in fam.sweeps[0].folds), FIG5_FOLDS, atol=2e-9)
