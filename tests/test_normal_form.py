"""First Lyapunov coefficient and the Hopf test function against closed forms."""

from __future__ import annotations

import numpy as np

from pendres.normal_form import bialternate, first_lyapunov, hopf_frequency, hopf_test


def stuart_landau(omega, a, b):
    """z' = i omega z + (a + i b) z |z|^2 in (x, y) = (Re z, Im z).

    With Kuznetsov's normalisation <q, q> = 1 the complex coordinate of (3.20) is
    z / sqrt(2), so its cubic coefficient is 2 (a + i b) and l1 = 2 a / omega.
    """
    def f(y):
        x, v = y[0], y[1]
        r2 = x * x + v * v
        return np.array([-omega * v + (a * x - b * v) * r2, omega * x + (b * x + a * v) * r2])
    return f


def test_stuart_landau_closed_form():
    for omega, a, b in ((1.0, -1.0, 0.0), (2.5, 0.3, -1.7), (0.2, -4.0, 3.0)):
        l1 = first_lyapunov(stuart_landau(omega, a, b), np.zeros(2))
        assert abs(l1 - 2 * a / omega) < 1e-8 * max(1.0, abs(2 * a / omega))


def test_invariant_under_rotation_and_extra_stable_modes():
    rng = np.random.default_rng(3)
    Q, _ = np.linalg.qr(rng.normal(size=(4, 4)))     # orthogonal: keeps |q| = 1
    sl = stuart_landau(1.3, -0.7, 0.4)

    def g(w):   # SL in (w0, w1), two stable linear modes in (w2, w3)
        return np.concatenate([sl(w[:2]), [-0.5 * w[2] + w[3], -w[2] - 0.8 * w[3]]])

    f = lambda y: Q @ g(Q.T @ y)  # noqa: E731
    l1 = first_lyapunov(f, np.zeros(4))
    assert abs(l1 - 2 * (-0.7 / 1.3)) < 1e-8


def test_invariant_under_a_near_identity_change_of_coordinates():
    """y = w + Q(w) with quadratic Q adds quadratic terms (B != 0) but leaves l1 unchanged."""
    omega, a, b = 1.0, -0.6, 0.9
    sl = stuart_landau(omega, a, b)

    def Q(w):
        return np.array([0.7 * w[0] * w[1] - 0.3 * w[1] ** 2, 0.5 * w[0] ** 2 + 0.2 * w[0] * w[1]])

    def DQ(w):
        return np.array([[0.7 * w[1], 0.7 * w[0] - 0.6 * w[1]], [w[0] + 0.2 * w[1], 0.2 * w[0]]])

    def f(y):
        w = y.copy()
        for _ in range(60):      # invert y = w + Q(w) by Newton
            w = w - np.linalg.solve(np.eye(2) + DQ(w), w + Q(w) - y)
        return (np.eye(2) + DQ(w)) @ sl(w)

    l1 = first_lyapunov(f, np.zeros(2), h=1e-3)
    assert abs(l1 - 2 * a / omega) < 1e-5


def test_bialternate_eigenvalues_are_pairwise_sums():
    rng = np.random.default_rng(7)
    J = rng.normal(size=(4, 4))
    lam = np.linalg.eigvals(J)
    sums = np.sort_complex(np.array([lam[i] + lam[j] for i in range(4) for j in range(i)]))
    got = np.sort_complex(np.linalg.eigvals(bialternate(J)))
    np.testing.assert_allclose(got, sums, atol=1e-10)
    np.testing.assert_allclose(hopf_test(J), np.prod(sums).real, rtol=1e-9)


def test_hopf_test_vanishes_on_an_imaginary_pair():
    J = np.array([[0.0, -2.0, 0, 0], [2.0, 0.0, 0, 0], [0, 0, -1.0, 0.3], [0, 0, 0, -0.2]])
    assert abs(hopf_test(J)) < 1e-12
    assert abs(hopf_frequency(J) - 2.0) < 1e-12
