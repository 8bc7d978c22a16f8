"""Maps and curves at order 2: the states continued over the plane of two parameters.

The second order's solver alone continues the first-order states into the second-order
terms, so past a *first-order* fold it lacks the pair that the second order still has
(``test_order2_sweep.py``). ``count_map`` continues the states over the grid (neighbours
along x and along y, ``sweeps.continue_on``) and ``curves.line_seeds`` along each seeding
line. References, independent of the solver and of the continuation:

* the number of roots of the second-order field by many-start scipy ``fsolve`` on
  ``model.rhs`` alone (starts on a grid of amplitudes and phases covering the states of
  the scene: the small-swing pair at a2 ~ 0.25-0.33 and the large swing at a2 ~ 0.65);
* the fold of the second order by ``fsolve`` on the extended system (f = 0, det J = 0), J by
  central differences of ``model.rhs`` (``test_order2_sweep._fold_by_fsolve``).

Fig. 5 near sigma1 = -0.005: the first order's fold of the small-swing pair is at
sigma2 = -0.0070244, the second order's at -0.0067536.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import fsolve

from pendres import curves, models, sweeps
from pendres.errors import SceneError

from test_order2_sweep import FIG5, M2, _fixed, _fold_by_fsolve, _fsolve_roots

#: The map: sigma2 across both folds (x), sigma1 around Fig. 5's value (y).
XS = np.linspace(-0.0072, -0.0064, 9)
YS = np.linspace(-0.0055, -0.0045, 3)


def _fsolve_count(sigma1, sigma2):
    """Distinct roots of the order-2 field at (sigma1, sigma2) from 108 starts."""
    fl = _fixed(M2.flow(FIG5.params, "derived", sigma1=np.float64(sigma1), sigma2=np.float64(sigma2)))
    out = []
    th = np.linspace(-np.pi, np.pi, 3, endpoint=False) + 0.3
    for a1 in (0.05, 0.12, 0.2):
        for a2 in (0.1, 0.25, 0.35, 0.7):
            for t1 in th:
                for t2 in th:
                    y0 = np.array([a1 * np.cos(t1), a1 * np.sin(t1), a2 * np.cos(t2), a2 * np.sin(t2)])
                    # full_output: the verdict by the residual below, not fsolve's warning
                    y = fsolve(lambda v: M2.rhs(v, fl), y0, xtol=1e-13, full_output=True)[0]
                    if M2.residual(y, fl) <= 1e-10 and not any(np.max(np.abs(y - r)) < 1e-7 for r in out):
                        out.append(y)
    return len(out)


@pytest.fixture(scope="module")
def order2_map():
    return sweeps.count_map(FIG5.params, "derived", "sigma2", XS, "sigma1", YS, model=FIG5.model_ref)


@pytest.mark.slow
def test_map_counts_the_states_past_the_first_order_fold(order2_map):
    m = order2_map
    alone = np.asarray(M2.solve(M2.flow(FIG5.params, "derived", sigma2=XS[None, :],
                                        sigma1=YS[:, None])).count)
    # the solver alone misses the pair at points the map has it (else this test shows nothing)
    assert np.any(m.count > alone) and np.all(m.count >= alone)
    # (row, column) points: past the first order's fold reached only along y (the row
    # sigma1 = -0.0055 lacks the pair at every one of its points when each is solved alone),
    # between the two folds, past the second order's fold, and a point of the top row
    for i, j in ((0, 0), (0, 2), (1, 4), (1, 5), (2, 8)):
        assert m.count[i, j] == _fsolve_count(YS[i], XS[j]), (i, j, m.count[i, j])
    assert alone[0, 0] == 1 and m.count[0, 0] == 3


@pytest.mark.slow
def test_map_does_not_depend_on_the_orientation_of_the_grid(order2_map):
    """The transposed map (sigma1 along x) counts the same: the continuation runs along both
    axes; and where a sweep along a row is seeded from the row itself it agrees (the
    middle and top rows, where the row alone carries the pair up to the fold)."""
    t = sweeps.count_map(FIG5.params, "derived", "sigma1", YS, "sigma2", XS, model=FIG5.model_ref)
    np.testing.assert_array_equal(t.count.T, order2_map.count)
    np.testing.assert_array_equal(t.stable.T, order2_map.stable)
    for i in (1, 2):
        sw = sweeps.sweep(FIG5.params.replace(sigma1=float(YS[i])), "derived", "sigma2", XS,
                          model=FIG5.model_ref, refine=False)
        np.testing.assert_array_equal(np.asarray(sw.states.count), order2_map.count[i])
        np.testing.assert_array_equal(np.sum(np.asarray(sw.states.stable), axis=-1),
                                      order2_map.stable[i])


def test_map_of_a_continued_model_says_completeness_is_not_certified():
    """The counts of a model not certified complete carry that in their note (text, JSON and
    HDF5 read it), as the sweep's states do; a certified model's map has none."""
    from pendres import records
    m2 = sweeps.count_map(FIG5.params, "derived", "sigma2", XS[:3], "sigma1", YS[:2],
                          model=FIG5.model_ref)
    assert sweeps.CONTINUED_MAP in m2.note and "not certified" in m2.note
    assert records.record(m2)["note"] == m2.note
    assert f"note: {m2.note}" in records.summary(m2)
    m1 = sweeps.count_map(FIG5.params, "derived", "sigma2", XS[:3], "sigma1", YS[:2])
    assert m1.note == "" and "note" not in records.record(m1)


def test_map_of_a_continued_model_is_bounded():
    with pytest.raises(SceneError, match="map.y.num"):
        sweeps.count_map(FIG5.params, "derived", "sigma2", np.linspace(-0.01, 0, 1001), "sigma1",
                         np.linspace(-0.01, 0, 1001), model=FIG5.model_ref)


def test_curve_seed_lies_at_the_second_order_fold():
    """The seeding line sigma1 = -0.005 brackets the second order's fold (its states
    continued along the line), not the first order's."""
    box = curves.Box(np.array([XS[0], YS[0]]), np.array([XS[-1], YS[-1]]))
    seeds = curves.line_seeds(FIG5.params, "derived", "sigma2", "sigma1", box, lines=(1, 0),
                              num=17, model=FIG5.model_ref)
    folds = [s for s in seeds if s.kind == "fold"]
    assert len(folds) == 1
    pair = [r for r in _fsolve_roots(-0.0068, (0.1, 0.13), (0.23, 0.3), phases=3)
            if 0.2 < np.hypot(r[2], r[3]) < 0.32]
    assert len(pair) == 2
    _, fold = _fold_by_fsolve(0.5 * (pair[0] + pair[1]), -0.0068)
    lo, hi = sorted(folds[0].interval)
    assert lo < fold < hi
    first = curves.line_seeds(FIG5.params, "derived", "sigma2", "sigma1", box, lines=(1, 0),
                              num=17, model="primary")
    assert len(first) == 1 and not min(first[0].interval) < fold < max(first[0].interval)
