"""The compiled right-hand side of eqs. (13)-(14) against an independent NumPy
transcription (conftest.full_ode_rhs), and the skipping of absent terms."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pendres import ode
from pendres.params import Params

finite = dict(allow_nan=False, allow_infinity=False)
amp = st.one_of(st.just(0.0), st.floats(1e-4, 0.5, **finite))
freq = st.floats(0.0, 8.0, **finite)


@st.composite
def param_sets(draw):
    return Params(w=draw(st.floats(0.05, 3.0, **finite)), c1=draw(amp), c2=draw(amp),
                  f1=draw(amp), f2=draw(amp), p1=draw(freq), p2=draw(freq),
                  rx=draw(amp), px=draw(freq), ry=draw(amp), py=draw(freq))


states = st.tuples(st.floats(-0.9, 2.0, **finite), st.floats(-3, 3, **finite),
                   st.floats(-7, 7, **finite), st.floats(-3, 3, **finite))


@settings(max_examples=200, deadline=None)
@given(param_sets(), states, st.floats(0.0, 1e4, **finite))
def test_rhs_matches_independent_transcription(reference_rhs, params, y, t):
    got = ode.rhs(t, np.array(y), params)
    want = reference_rhs(params)(t, np.array(y))
    # the two differ only by rounding: the kernel uses half-angle forms and
    # another grouping; the bound is relative to the size of the largest term
    L = 1.0 + y[0]
    size = 1.0 + abs(y[0]) + y[3] ** 2 * L + params.w ** 2 + params.rx * params.px ** 2 \
        + params.ry * params.py ** 2 + params.f1 + params.c1 * abs(y[1])
    size_phi = size / L ** 2 * (1 + abs(y[1]) * abs(y[3]) + params.c2 * abs(y[3]) + params.f2)
    np.testing.assert_allclose(got[[0, 2]], np.array(y)[[1, 3]], rtol=0, atol=0)
    assert abs(got[1] - want[1]) <= 1e-13 * size
    assert abs(got[3] - want[3]) <= 1e-13 * size_phi


def test_param_array_follows_param_order():
    p = Params(w=0.3, c1=0.01, c2=0.02, f1=0.03, f2=0.04, p1=1.1, p2=1.2, rx=0.05, px=1.3,
               ry=0.06, py=1.4)
    arr = ode.param_array(p)
    assert [arr[i] for i in range(11)] == [getattr(p, k) for k in ode.PARAM_ORDER]


#: the frequency of each forcing term (dampings have none)
_FREQUENCY = {"rx": "px", "ry": "py", "f1": "p1", "f2": "p2"}


@pytest.mark.parametrize("term", ode.TERMS)
def test_absent_terms_are_skipped(reference_rhs, term):
    """A term with zero amplitude is not evaluated at all (its frequency may be NaN:
    no trigonometric call is made) and changes nothing; with its amplitude it does
    contribute. One compiled right-hand side serves every combination of terms."""
    p = np.array([0.23, 0.1, 0.2, 0.3, 1.7, 0.4, 0.3, 0.5, 0.9, 0.6, 7.3])
    y = np.array([0.1, 0.2, 0.3, 0.4])
    t = 1.234
    k = ode.PARAM_ORDER.index(term)
    full, without, poisoned = np.empty(4), np.empty(4), np.empty(4)
    ode.rhs_kernel(t, y, p, full)
    p_zero = p.copy()
    p_zero[k] = 0.0
    ode.rhs_kernel(t, y, p_zero, without)
    assert not np.allclose(without, full)   # with its amplitude the term does contribute
    if term in _FREQUENCY:
        p_nan = p_zero.copy()
        p_nan[ode.PARAM_ORDER.index(_FREQUENCY[term])] = np.nan
        ode.rhs_kernel(t, y, p_nan, poisoned)
        np.testing.assert_array_equal(poisoned, without)   # bitwise: never evaluated
    # the independent transcription without the term (conftest.full_ode_rhs)
    params = Params(**{name: float(v) for name, v in zip(ode.PARAM_ORDER, p_zero)})
    want = reference_rhs(params)(t, y)
    np.testing.assert_allclose(without, want, rtol=1e-13, atol=1e-15)


def test_all_terms_off_is_the_pendulum_equation():
    out = np.empty(4)
    ode.rhs_kernel(0.0, np.array([0.0, 0.0, 0.5, 0.0]), ode.param_array(Params(w=0.5)), out)
    # pendulum equation alone: phi'' = -w^2 sin(phi), z'' = -w^2 (1 - cos phi)
    np.testing.assert_allclose(out, [0.0, -0.25 * (1 - np.cos(0.5)), 0.0, -0.25 * np.sin(0.5)],
                               rtol=1e-15)
