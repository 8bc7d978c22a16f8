"""The torus representation: grid values <-> Fourier coefficients, evaluation, derivatives.

References are closed forms of trigonometric polynomials written by hand."""

import numpy as np
import pytest

from pendres.torus import fourier as F
from pendres.torus import Torus


def _poly(t1, t2):
    # a real trigonometric polynomial inside the box |k1| <= 2, |k2| <= 3
    return 0.3 + np.cos(t1) - 0.2 * np.sin(2 * t1 + 3 * t2) + 0.05 * np.cos(t1 - 2 * t2 + 0.4)


def _grid(n1, n2):
    t1 = 2 * np.pi * np.arange(n1) / n1
    t2 = 2 * np.pi * np.arange(n2) / n2
    return np.meshgrid(t1, t2, indexing="ij")


def test_evaluate_matches_closed_form_and_derivative():
    omega = np.array([1.01, 0.2])
    vals = np.stack([_poly(*_grid(5, 7)), 2 * _poly(*_grid(5, 7))])
    t = np.linspace(0.0, 300.0, 5001)
    u = F.evaluate(vals, omega, t)
    exact = _poly(omega[0] * t, omega[1] * t)
    assert np.max(np.abs(u[0] - exact)) < 1e-12
    assert np.max(np.abs(u[1] - 2 * exact)) < 1e-12
    h = 1e-5  # central difference of the closed form; error ~ h^2 |u'''| ~ 1e-10
    dexact = (_poly(omega[0] * (t + h), omega[1] * (t + h)) - _poly(omega[0] * (t - h), omega[1] * (t - h))) / (2 * h)
    du = F.evaluate(vals, omega, t, order=1)
    assert np.max(np.abs(du[0] - dexact)) < 1e-8


def test_resample_is_exact_inside_the_box_and_derivative_on_grid():
    vals = _poly(*_grid(5, 7))
    fine = F.resample(vals, 2, (11, 15))
    assert np.max(np.abs(fine - _poly(*_grid(11, 15)))) < 1e-13
    back = F.resample(fine, 2, (5, 7))
    assert np.max(np.abs(back - vals)) < 1e-13
    omega = (1.0, 0.5)
    d = F.derivative(vals, omega)
    t1, t2 = _grid(5, 7)
    # closed form of omega . grad(_poly)
    exact = (-np.sin(t1) * 1.0 - 0.2 * np.cos(2 * t1 + 3 * t2) * (2 * 1.0 + 3 * 0.5)
             - 0.05 * np.sin(t1 - 2 * t2 + 0.4) * (1.0 - 2 * 0.5))
    assert np.max(np.abs(d - exact)) < 1e-13


def test_torus_harmonics_and_state():
    t1, t2 = _grid(5, 7)
    tor = Torus(omega=[1.0, 0.3], values=np.stack([_poly(t1, t2), np.sin(t2)]))
    assert abs(tor.harmonic((0, 0))[0] - 0.3) < 1e-14
    assert abs(abs(tor.harmonic((1, 0))[0]) - 1.0) < 1e-14
    assert abs(abs(tor.harmonic((2, 3))[0]) - 0.2) < 1e-14
    assert abs(abs(tor.harmonic((0, 1))[1]) - 1.0) < 1e-14
    assert np.all(tor.harmonic((9, 0)) == 0)
    s = tor.state([0.0, 1.0])
    assert s.shape == (4, 2)
    assert abs(s[3, 0] - 0.3) < 1e-13  # d/dt sin(0.3 t) at t = 0


def test_one_frequency_torus_is_a_periodic_orbit():
    n = 9
    th = 2 * np.pi * np.arange(n) / n
    tor = Torus(omega=[0.5], values=np.stack([np.cos(th) + 0.1 * np.cos(3 * th), np.sin(2 * th)]))
    t = np.linspace(0, 40, 101)
    s = tor.state(t)
    assert np.max(np.abs(s[0] - (np.cos(0.5 * t) + 0.1 * np.cos(1.5 * t)))) < 1e-13
    assert np.max(np.abs(s[2] - np.sin(t))) < 1e-13


@pytest.mark.parametrize("shape", [(4,), (5, 6), ()])
def test_even_or_empty_grids_are_refused(shape):
    with pytest.raises(ValueError):
        F._check_grid(shape)
