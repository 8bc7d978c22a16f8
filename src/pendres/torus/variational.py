"""The compiled kernels of :mod:`pendres.torus.stability` (a module of their own, so that
editing the stability code does not invalidate numba's on-disk cache of these).

* :func:`jacobian_grid`: ``ode.jacobian_at`` at many points;
* :func:`rk4_products`: fixed-step RK4 fundamental matrices of ``Y' = A(t) Y``;
* :func:`variational_rhs`: the right-hand side ``rhs(t, y, p, out)`` of the variational
  equations along a torus for the one Runge-Kutta core (``integrate.make_stepper``), the
  torus evaluated from its Fourier coefficients stored in ``p``
  (:func:`variational_parameters`).
"""

from __future__ import annotations

import math

import numpy as np
from ..jit import njit

from .. import ode

@njit(cache=True)
def jacobian_grid(Y, AX, AY, G2, p):
    """``ode.jacobian_at`` at G points: ``Y`` (4, G), the excitations (G,) -> (G, 4, 4)."""
    n = Y.shape[1]
    out = np.empty((n, 4, 4))
    y = np.empty(4)
    for g in range(n):
        for i in range(4):
            y[i] = Y[i, g]
        ode.jacobian_at(y, AX[g], AY[g], G2[g], p, out[g])
    return out


@njit(cache=True)
def rk4_products(A, h):
    """Classical RK4 for Y' = A(t) Y, Y(0) = I, with A (2 s + 1, J, 4, 4) at the step ends
    and midpoints: Y (J, 4, 4) after s steps of size h."""
    steps = (A.shape[0] - 1) // 2
    nj = A.shape[1]
    out = np.empty((nj, 4, 4))
    for j in range(nj):
        Y = np.eye(4)
        for i in range(steps):
            a0 = A[2 * i, j]
            am = A[2 * i + 1, j]
            a1 = A[2 * i + 2, j]
            k1 = a0 @ Y
            k2 = am @ (Y + 0.5 * h * k1)
            k3 = am @ (Y + 0.5 * h * k2)
            k4 = a1 @ (Y + h * k3)
            Y = Y + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        out[j] = Y
    return out


# parameter array of the variational kernel: ode.PARAM_ORDER, then the torus
V_H1, V_H2, V_W1, V_W2, V_COEF = 11, 12, 13, 14, 15


@njit(cache=True, inline="always")
def _torus_point(t, p, u):
    """(z, z', phi, phi') of the torus stored in ``p`` at time ``t`` into ``u`` (4,).

    ``p[V_COEF:]``: the weighted coefficients ``C_k`` of z then phi over
    k1 = 0..H1, k2 = -H2..H2 (real, imaginary interleaved), u = Re sum C_k e^{i k.theta}.
    """
    h1 = int(p[V_H1])
    h2 = int(p[V_H2])
    w1 = p[V_W1]
    w2 = p[V_W2]
    n2 = 2 * h2 + 1
    nk = (h1 + 1) * n2
    e1 = complex(math.cos(w1 * t), math.sin(w1 * t))
    e2 = complex(math.cos(w2 * t), math.sin(w2 * t))
    start2 = 1.0 + 0.0j
    for _ in range(h2):
        start2 /= e2
    z = 0.0
    zd = 0.0
    ph = 0.0
    phd = 0.0
    a1 = 1.0 + 0.0j
    for k1 in range(h1 + 1):
        b = a1 * start2
        for j in range(n2):
            q = V_COEF + 2 * (k1 * n2 + j)
            fr = k1 * w1 + (j - h2) * w2
            vz = complex(p[q], p[q + 1]) * b
            vp = complex(p[q + 2 * nk], p[q + 2 * nk + 1]) * b
            z += vz.real
            zd -= fr * vz.imag
            ph += vp.real
            phd -= fr * vp.imag
            b *= e2
        a1 *= e1
    u[0] = z
    u[1] = zd
    u[2] = ph
    u[3] = phd


@njit(cache=True)
def variational_rhs(t, y, p, out):
    """(V) for a 4 x 4 matrix ``Y`` (row-major in ``y``, (16,)): ``out = A(t) Y``.

    ``p`` from :func:`variational_parameters`. One kernel for every scene: the
    excitation terms are evaluated even when their amplitude is zero (three cosines
    against the torus's sum over its box: not worth a specialisation, whose compile
    costs seconds).
    """
    u = np.empty(4)
    _torus_point(t, p, u)
    ax = p[ode.RX] * p[ode.PX] * p[ode.PX] * math.cos(p[ode.PX] * t)
    ay = p[ode.RY] * p[ode.PY] * p[ode.PY] * math.sin(p[ode.PY] * t)
    g2 = p[ode.F2] * math.cos(p[ode.P2] * t)
    A = np.empty((4, 4))
    ode.jacobian_at(u, ax, ay, g2, p, A)
    for i in range(4):
        for j in range(4):
            acc = 0.0
            for k in range(4):
                acc += A[i, k] * y[4 * k + j]
            out[4 * i + j] = acc


def variational_parameters(torus, params) -> np.ndarray:
    """The parameter array of the variational kernel: (11 + 4 + 4 (H1+1)(2 H2+1),)."""
    m = torus.m
    c = torus.coefficients()  # (2, N1[, N2]) FFT order
    if m == 1:
        c = c[:, :, None]
    h1 = (c.shape[1] - 1) // 2
    h2 = (c.shape[2] - 1) // 2
    k1 = np.arange(h1 + 1)
    k2 = np.arange(-h2, h2 + 1)
    C = c[:, np.mod(k1, c.shape[1])][:, :, np.mod(k2, c.shape[2])]  # (2, h1+1, 2 h2+1)
    weight = np.full((h1 + 1, 2 * h2 + 1), 2.0)
    weight[0, :h2] = 0.0
    weight[0, h2] = 1.0
    C = C * weight
    omega = np.r_[torus.omega, 0.0][:2]
    coef = np.stack([C.real, C.imag], axis=-1).reshape(2, -1).ravel()
    return np.concatenate([ode.param_array(params), [h1, h2, omega[0], omega[1]], coef])
