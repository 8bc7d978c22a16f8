"""The representation of an invariant torus and the spectral operations on it.

A torus with base frequencies ``omega`` (shape ``(m,)``, m = 1 or 2) is held by the
values of z and phi on the uniform grid of the torus angles::

    values[c, j_1, ..., j_m] = U_c(2 pi j_1 / N_1, ..., 2 pi j_m / N_m),   c = 0 (z), 1 (phi),

with every N_j odd. Those N_1 x ... x N_m values are in one-to-one correspondence
with the Fourier coefficients of the box ``|k_j| <= H_j = (N_j - 1) / 2`` (no
Nyquist mode, so the trigonometric interpolant is real and unique): grid values
and box truncation are two coordinates of one harmonic-balance unknown. The
angles are ``theta_j = omega_j t`` with zero phase at t = 0, so that
``u(t) = sum_k c_k exp(i (k . omega) t)``.

Everything here is pure numpy on arrays; nothing knows the equations of motion.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

#: Samples evaluated at once by :func:`evaluate` (bounds the (T, N) work arrays).
CHUNK = 4096


def _check_grid(shape) -> None:
    if not shape or any(n < 1 or n % 2 == 0 for n in shape):
        raise ValueError(f"torus grid sizes must be odd and positive, got {tuple(shape)}")


def wavenumbers(n: int) -> np.ndarray:
    """Integer wavenumbers of an odd grid of size n in FFT order: 0, 1, ..., H, -H, ..., -1."""
    _check_grid((n,))
    return np.rint(np.fft.fftfreq(n) * n).astype(int)


def coefficients(values: np.ndarray, m: int) -> np.ndarray:
    """Complex Fourier coefficients ``c_k`` over the last ``m`` axes (FFT order), ``values`` real."""
    axes = tuple(range(-m, 0))
    _check_grid(values.shape[-m:])
    return np.fft.fftn(values, axes=axes) / np.prod(values.shape[-m:])


def grid_values(coeffs: np.ndarray, m: int) -> np.ndarray:
    """Inverse of :func:`coefficients` (the real part; the coefficients are Hermitian)."""
    axes = tuple(range(-m, 0))
    return np.fft.ifftn(coeffs * np.prod(coeffs.shape[-m:]), axes=axes).real


def frequency_factors(shape, omega) -> np.ndarray:
    """``i (k . omega)`` on the coefficient grid of ``shape`` (the time derivative in Fourier)."""
    omega = np.asarray(omega, float)
    ks = np.meshgrid(*[wavenumbers(n) for n in shape], indexing="ij")
    return 1j * sum(k * w for k, w in zip(ks, omega))


def resample(values: np.ndarray, m: int, shape) -> np.ndarray:
    """Trigonometric interpolation of ``values`` (last m axes) onto an odd grid of ``shape``.

    Exact for the box of the source grid when ``shape`` is at least as fine (zero
    padding); a coarser ``shape`` truncates the box (a projection).
    """
    _check_grid(shape)
    src = values.shape[-m:]
    c = coefficients(values, m)
    out = np.zeros(values.shape[:-m] + tuple(shape), complex)
    index_src, index_dst = [], []
    for n_src, n_dst in zip(src, shape):
        h = (min(n_src, n_dst) - 1) // 2
        k = np.r_[0:h + 1, -h:0]
        index_src.append(np.mod(k, n_src))
        index_dst.append(np.mod(k, n_dst))
    lead = (slice(None),) * (values.ndim - m)
    out[lead + np.ix_(*index_dst)] = c[lead + np.ix_(*index_src)]
    return grid_values(out, m)


def derivative(values: np.ndarray, omega, order: int = 1) -> np.ndarray:
    """d^order/dt^order of the torus function along its flow (``omega . grad_theta``), on the grid."""
    omega = np.asarray(omega, float)
    m = omega.size
    c = coefficients(values, m) * frequency_factors(values.shape[-m:], omega) ** order
    return grid_values(c, m)


def evaluate(values: np.ndarray, omega, t, order: int = 0) -> np.ndarray:
    """The torus function (or its ``order``-th time derivative) at times ``t``.

    ``values (..., N_1, ..., N_m)``, ``t (T,)`` -> ``(..., T)``; exact trigonometric
    interpolation, separable in the angles, in chunks of :data:`CHUNK` samples.
    """
    omega = np.asarray(omega, float)
    m = omega.size
    shape = values.shape[-m:]
    c = coefficients(values, m) * frequency_factors(shape, omega) ** order
    t = np.atleast_1d(np.asarray(t, float))
    lead = values.shape[:-m]
    c = c.reshape((-1,) + shape)
    out = np.empty((c.shape[0], t.size))
    ks = [wavenumbers(n) for n in shape]
    for start in range(0, t.size, CHUNK):
        tt = t[start:start + CHUNK]
        acc = c
        # contract the last angle first: (B, N_1, ..., N_j) x (T, N_j) -> (B, T, N_1, ..., N_{j-1})
        phase = [np.exp(1j * np.outer(tt, k * w)) for k, w in zip(ks, omega)]
        acc = np.einsum("b...k,tk->bt...", acc, phase[-1])
        for j in range(m - 2, -1, -1):
            acc = np.einsum("bt...k,tk->bt...", acc, phase[j])
        out[:, start:start + CHUNK] = acc.real
    return out.reshape(lead + (t.size,))


@dataclass(frozen=True)
class Torus:
    """One invariant torus of the full equations: grid values of (z, phi) and base frequencies.

    ``values`` has shape ``(2, N_1, ..., N_m)`` (module doc); ``omega`` shape ``(m,)``;
    ``params`` the :class:`~pendres.params.Params` it solves. ``info`` carries what the
    solver measured (residual, truncation estimate, ...), free-form.
    """

    omega: np.ndarray
    values: np.ndarray
    params: Any = None
    info: dict | None = None

    def __post_init__(self):
        omega = np.atleast_1d(np.asarray(self.omega, float))
        values = np.asarray(self.values, float)
        if omega.ndim != 1 or omega.size not in (1, 2):
            raise ValueError(f"a torus has 1 or 2 base frequencies, got omega={omega}")
        if values.ndim != omega.size + 1 or values.shape[0] != 2:
            raise ValueError(f"torus values must have shape (2, N_1[, N_2]), got {values.shape}")
        _check_grid(values.shape[1:])
        object.__setattr__(self, "omega", omega)
        object.__setattr__(self, "values", values)

    @property
    def m(self) -> int:
        return self.omega.size

    @property
    def shape(self) -> tuple[int, ...]:
        return self.values.shape[1:]

    def coefficients(self) -> np.ndarray:
        """Complex coefficients ``(2, N_1, ..., N_m)`` in FFT order (:func:`coefficients`)."""
        return coefficients(self.values, self.m)

    def harmonic(self, k) -> np.ndarray:
        """Complex amplitude ``2 c_k`` of z and phi at lattice vector ``k`` (``c_0`` for k = 0).

        The real signal's component at frequency ``k . omega`` is ``|2 c_k| cos(...)``.
        """
        k = tuple(int(v) for v in np.atleast_1d(k))
        c = self.coefficients()
        idx = tuple(np.mod(kj, n) for kj, n in zip(k, self.shape))
        if any(abs(kj) > (n - 1) // 2 for kj, n in zip(k, self.shape)):
            return np.zeros(2, complex)
        scale = 1.0 if all(kj == 0 for kj in k) else 2.0
        return scale * c[(slice(None),) + idx]

    def state(self, t) -> np.ndarray:
        """Full-ODE state ``(z, zdot, phi, phidot)`` at times ``t``: shape ``(4, T)``."""
        u = evaluate(self.values, self.omega, t)
        du = evaluate(self.values, self.omega, t, order=1)
        return np.stack([u[0], du[0], u[1], du[1]])
