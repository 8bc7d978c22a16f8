"""Hopf points of a one-parameter vector field: refinement and criticality.

A Hopf point (y*, q*) of ``y' = f(y, q)`` is an equilibrium whose Jacobian has a
pair of purely imaginary eigenvalues ``+-i omega``. It is refined by Newton on the
n + 1 equations

    f(y, q) = 0,        Re lambda_c(J(y, q)) = 0,

where lambda_c is the eigenvalue of the complex pair nearest to the imaginary
axis. Re lambda_c is used rather than the Hurwitz determinant Delta_{n-1} (for
n = 4: G1 G2 G3 - G3^2 - G1^2 G4, ``stability.characteristic_coefficients``):
both vanish at a Hopf point, but Delta_{n-1} also vanishes at a neutral saddle
(lambda = +-kappa real), where Re lambda_c does not. The last row and the q column
of the Newton matrix are central differences; f and J are exact, so the
iteration converges to rounding (``residual`` reports max |f| at the result).

Criticality: the first Lyapunov coefficient l1 (Kuznetsov's formula,
``pendres.normal_form.first_lyapunov``); l1 < 0 supercritical (a stable small
cycle is born on the side where the equilibrium is unstable), l1 > 0
subcritical. With the transversality ``mu' = d Re lambda_c / dq`` along the
equilibrium branch, the normal form predicts the small cycle's radius
``r^2 = -mu' (q - q*) / (omega l1)`` (Kuznetsov's normalisation <v, v> = 1 of the
critical eigenvector), i.e. a mean squared deviation from the mean state of 2 r^2.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Hopf:
    """A refined Hopf point."""

    q: float                    # the parameter value
    y: np.ndarray               # (n,) the equilibrium
    omega: float                # > 0, the imaginary part of the critical pair
    eigenvector: np.ndarray     # (n,) complex, J v = i omega v, <v, v> = 1
    transversality: float       # d Re lambda_c / dq along the equilibrium branch
    lyapunov: float             # first Lyapunov coefficient l1 (NaN when not computed)
    converged: bool
    residual: float             # max |f(y, q)| and |Re lambda_c| at the result

    @property
    def kind(self) -> str:
        if not np.isfinite(self.lyapunov):
            return "unknown"
        return "supercritical" if self.lyapunov < 0 else "subcritical" if self.lyapunov > 0 else "degenerate"

    @property
    def period(self) -> float:
        return 2 * np.pi / self.omega

    def radius_squared(self, q) -> np.ndarray:
        """Normal-form prediction of the small cycle's r^2 at q (negative: no cycle there)."""
        return -self.transversality * (np.asarray(q, float) - self.q) / (self.omega * self.lyapunov)

    def side(self) -> int:
        """+1 if the small cycles exist for q > q*, -1 for q < q*."""
        return int(np.sign(-self.transversality / (self.omega * self.lyapunov)))


def critical_pair(J) -> complex:
    """The eigenvalue with Im > 0 nearest to the imaginary axis, of J (n, n)."""
    lam = np.linalg.eigvals(J)
    cplx = lam[lam.imag > 1e-14 * max(1.0, np.max(np.abs(lam)))]
    if cplx.size == 0:
        return complex(np.nan, np.nan)
    return complex(cplx[np.argmin(np.abs(cplx.real))])


def _equilibrium(f, J, y, q, iterations=20):
    y = np.array(y, float)
    for _ in range(iterations):
        d = np.linalg.solve(J(y, q), -f(y, q))
        y = y + d
        if np.max(np.abs(d)) <= 1e-15 * max(1.0, np.max(np.abs(y))):
            break
    return y


def refine(f, J, y0, q0, *, lyapunov=True, iterations=30, dq=None) -> Hopf:
    """Newton on (f = 0, Re lambda_c = 0) from the guess (y0, q0); see the module doc."""
    y, q = np.array(y0, float), float(q0)
    n = y.size
    ys = max(1.0, float(np.max(np.abs(y))))
    converged = False
    for _ in range(iterations):
        eps_q = dq or 1e-6 * max(abs(q), 1e-2)
        Jy = J(y, q)
        g = np.concatenate([f(y, q), [critical_pair(Jy).real]])
        A = np.zeros((n + 1, n + 1))
        A[:n, :n] = Jy
        A[:n, n] = (f(y, q + eps_q) - f(y, q - eps_q)) / (2 * eps_q)
        A[n, n] = (critical_pair(J(y, q + eps_q)).real - critical_pair(J(y, q - eps_q)).real) / (2 * eps_q)
        for i in range(n):
            e = np.zeros(n)
            e[i] = 1e-6 * ys
            A[n, i] = (critical_pair(J(y + e, q)).real - critical_pair(J(y - e, q)).real) / (2e-6 * ys)
        d = np.linalg.solve(A, -g)
        y, q = y + d[:n], q + d[n]
        if not np.all(np.isfinite(d)):
            break
        if np.max(np.abs(d[:n])) <= 4e-16 * ys and abs(d[n]) <= 4e-16 * max(1.0, abs(q)):
            converged = True
            break
    Jy = J(y, q)
    lam_c = critical_pair(Jy)
    residual = float(max(np.max(np.abs(f(y, q))), abs(lam_c.real)))
    converged = converged or residual <= 1e-13 * max(1.0, float(np.max(np.abs(Jy))))
    omega = float(lam_c.imag)
    lam, vec = np.linalg.eig(Jy)
    v = vec[:, np.argmin(np.abs(lam - 1j * omega))]
    v = v / np.sqrt(np.vdot(v, v).real)
    # transversality along the equilibrium branch
    h = dq or 1e-5 * max(abs(q), 1e-2)
    mu = [critical_pair(J(_equilibrium(f, J, y, q + s * h), q + s * h)).real for s in (1, -1)]
    trans = (mu[0] - mu[1]) / (2 * h)
    l1 = np.nan
    if lyapunov:
        from . import normal_form
        l1 = float(normal_form.first_lyapunov(lambda z: f(z, q), y, J=Jy))
    return Hopf(q=q, y=y, omega=omega, eigenvector=v, transversality=float(trans),
                lyapunov=l1, converged=bool(converged), residual=residual)
