"""The generic pseudo-arclength follower on curves known in closed form."""

from __future__ import annotations

import numpy as np
import pytest

from pendres.continuation import ContinuationError, correct, follow


def circle(x):
    return np.array([x[0] ** 2 + x[1] ** 2 - 1.0])


def test_circle_closes_and_stays_on_it():
    br = follow(circle, [1.0, 0.05], step=0.05, max_step=0.2)
    assert br.stop == "closed on itself"
    r = np.hypot(br.points[:, 0], br.points[:, 1])
    assert np.max(np.abs(r - 1.0)) < 1e-10
    # went all the way round: the polar angle covers (nearly) 2 pi
    ang = np.unwrap(np.arctan2(br.points[:, 1], br.points[:, 0]))
    assert abs(abs(ang[-1] - ang[0]) - 2 * np.pi) < 1e-9


def test_bounds_give_the_exact_boundary_point():
    br = follow(circle, [1.0, 0.0], direction=[0.0, 1.0], step=0.05,
                bounds=([np.nan, np.nan], [np.nan, 0.8]))
    assert br.stop == "left the box"
    last = br.points[-1]
    assert abs(last[1] - 0.8) < 1e-12 and abs(last[0] - 0.6) < 1e-10
    assert np.all(br.points[:-1, 1] < 0.8)


def test_direction_and_event_location():
    # the test function x changes sign at (0, 1) going anticlockwise from (1, 0)
    br = follow(circle, [1.0, 0.0], direction=[0.0, 1.0], step=0.07, max_points=40,
                tests={"x": lambda x, t: x[0]})
    first = br.events[0]
    assert first.name == "x" and first.converged
    np.testing.assert_allclose(first.x, [0.0, 1.0], atol=1e-10)


def test_limit_point_in_the_parameter_is_passed():
    # u^2 + lam - 1 = 0: a fold in lam at (u, lam) = (0, 1); continuation goes round it
    F = lambda x: np.array([x[0] ** 2 + x[1] - 1.0])  # noqa: E731
    br = follow(F, [-1.0, 0.0], direction=[1.0, 1.0], step=0.05, max_points=200,
                bounds=([-2.0, -1.0], [2.0, 2.0]),
                tests={"fold": lambda x, t: t[1]})
    assert br.stop == "left the box"
    assert br.points[-1, 0] > 1.0        # came out on the other side of the fold
    fold = [e for e in br.events if e.name == "fold"][0]
    np.testing.assert_allclose(fold.x, [0.0, 1.0], atol=1e-9)


def test_scaled_coordinates_follow_a_stretched_ellipse():
    F = lambda x: np.array([(x[0] / 1e-3) ** 2 + x[1] ** 2 - 1.0])  # noqa: E731
    br = follow(F, [1e-3, 0.0], scale=[1e-3, 1.0], step=0.05, max_step=0.2)
    assert br.stop == "closed on itself"
    assert np.max(np.abs(F(br.points.T))) < 1e-9
    assert len(br) < 200


def test_correct_refuses_a_point_with_no_curve_near():
    F = lambda x: np.array([x[0] ** 2 + x[1] ** 2 + 1.0])  # noqa: E731  (no real zero)
    with pytest.raises(ContinuationError):
        correct(F, [0.3, 0.2])


def test_every_way_to_stop_has_its_reason():
    from pendres.continuation import Stop
    assert follow(circle, [1.0, 0.05], step=0.05, max_step=0.2).reason is Stop.CLOSED
    box = follow(circle, [1.0, 0.0], direction=[0.0, 1.0], step=0.05,
                 bounds=([np.nan, np.nan], [np.nan, 0.8]))
    assert box.reason is Stop.LEFT_BOX and box.tag is None
    short = follow(circle, [1.0, 0.0], direction=[0.0, 1.0], step=0.05, max_points=5)
    assert short.reason is Stop.MAX_POINTS and len(short) == 5 and short.stop == "reached max_points = 5"
    # the caller's stop: its tag and message are kept, where it asked
    asked = follow(circle, [1.0, 0.0], direction=[0.0, 1.0], step=0.05,
                   stop_on=lambda x, t: ("top", f"reached y = {x[1]:.3f}") if x[1] > 0.5 else None)
    assert asked.reason is Stop.REQUESTED and asked.tag == "top"
    assert asked.stop.startswith("reached y = ") and asked.points[-1, 1] > 0.5
    assert np.all(asked.points[:-1, 1] <= 0.5)


def _cubic_system(x):
    """u1^3 - u1 - lam = 0, u2 = u1^2 (a 2 x 3 system: the chord's factor is a real matrix
    the corrector reuses); folds in lam at u1 = +-1/sqrt(3), lam = -+2/(3 sqrt(3))."""
    return np.array([x[0] ** 3 - x[0] - x[2], x[1] - x[0] ** 2])


def _cubic_jac(x):
    return np.array([[3 * x[0] ** 2 - 1.0, 0.0, -1.0], [-2 * x[0], 1.0, 0.0]])


def test_chord_follows_the_same_curve_and_finds_the_same_folds():
    kw = dict(jac=_cubic_jac, direction=[1.0, 0.0, 0.0], step=0.05, max_step=0.1, max_points=400,
              bounds=([-1.5, np.nan, np.nan], [1.5, np.nan, np.nan]), tol=1e-11,
              tests={"fold": lambda x, t: t[2]})
    calls = {"plain": 0, "chord": 0}

    def counted(name):
        def jac(x):
            calls[name] += 1
            return _cubic_jac(x)
        return jac

    x0 = [-1.4, 1.96, -1.4 ** 3 + 1.4]
    plain = follow(_cubic_system, x0, **{**kw, "jac": counted("plain")})
    chord = follow(_cubic_system, x0, chord=True, **{**kw, "jac": counted("chord")})
    # the chord evaluates the Jacobian about once per point, Newton once per iteration
    assert calls["chord"] < 0.7 * calls["plain"], calls
    assert plain.stop == chord.stop == "left the box"
    assert np.max(np.abs(_cubic_system(chord.points.T))) < 1e-9     # every point on the curve
    folds = [e.x for e in chord.events if e.name == "fold"]
    exact = [[1 / np.sqrt(3), 1 / 3, -2 / (3 * np.sqrt(3))], [-1 / np.sqrt(3), 1 / 3, 2 / (3 * np.sqrt(3))]]
    assert len(folds) == 2
    for f in folds:      # closed form, in either order
        assert min(np.max(np.abs(f - np.array(e))) for e in exact) < 1e-8
    assert chord.points[-1, 0] > 1.4     # through both folds to the far end, as plain does
    np.testing.assert_allclose(chord.points[-1], plain.points[-1], atol=1e-9)


def test_quadratic_event_location_finds_the_closed_form_zeros():
    """``quadratic_events`` (inverse quadratic interpolation with an a-posteriori stop) locates
    zeros to the same ``event_tol`` as the regula falsi: the zeros of x^3 - 0.2 and of y - 0.9
    on the unit circle (closed form: x = 0.2^(1/3), y = 0.9) and the fold of u^2 + lam = 1 at
    (0, 1); with event_tol 1e-9 of steps below 0.1 the located s is within 1e-10, and the
    points (Newton solutions to 1e-11) within a few 1e-10 of the closed form."""
    tests = {"cube": lambda x, t: x[0] ** 3 - 0.2, "y": lambda x, t: x[1] - 0.9}
    xc = 0.2 ** (1 / 3)
    want = {"cube": [xc, np.sqrt(1 - xc ** 2)], "y": [np.sqrt(1 - 0.81), 0.9]}
    for quadratic in (False, True):
        br = follow(circle, [1.0, 0.0], direction=[0.0, 1.0], step=0.07, max_step=0.1,
                    max_points=20, tests=tests, event_tol=1e-9, quadratic_events=quadratic)
        got = {e.name: e for e in br.events}
        assert set(got) == {"cube", "y"}
        for name, xy in want.items():
            assert got[name].converged
            np.testing.assert_allclose(got[name].x, xy, atol=1e-9)
    F = lambda x: np.array([x[0] ** 2 + x[1] - 1.0])  # noqa: E731
    br = follow(F, [-1.0, 0.0], direction=[1.0, 1.0], step=0.05, max_points=200,
                bounds=([-2.0, -1.0], [2.0, 2.0]), tests={"fold": lambda x, t: t[1]},
                event_tol=1e-9, quadratic_events=True)
    fold = [e for e in br.events if e.name == "fold"]
    assert len(fold) == 1
    # the fold's parameter is quadratic in s: lam to (1e-10)^2, u to 1e-10
    assert abs(fold[0].x[0]) < 1e-9 and abs(fold[0].x[1] - 1.0) < 1e-12


def test_a_sign_change_called_spurious_is_not_located():
    """A test's ``spurious(x0, x1)`` drops a sign change without locating it (no event); the
    test without it gives the event (the zero of x at (0, 1))."""
    seen = []

    def test(x, t):
        return x[0]

    def spurious(x0, x1):
        seen.append((x0.copy(), x1.copy()))
        return True
    test.spurious = spurious
    kw = dict(direction=[0.0, 1.0], step=0.07, max_points=40)
    br = follow(circle, [1.0, 0.0], tests={"x": test}, **kw)
    assert br.events == [] and len(seen) >= 1
    x0, x1 = seen[0]
    assert x0[0] > 0 > x1[0]                 # asked about the bracket of the sign change
    br = follow(circle, [1.0, 0.0], tests={"x": lambda x, t: x[0]}, **kw)
    assert [e.name for e in br.events][:1] == ["x"]
