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
