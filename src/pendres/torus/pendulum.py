"""The full equations (13)-(14) as an equation set of the harmonic balance, and their frame.

Pointwise residuals (exact trigonometry, no expansion), eq. (14) multiplied by the
squared spring length so that both are polynomial in z and its derivatives::

    R_z   = z'' + c1 z' - (1+z) phi'^2 + z + w^2 (1 - cos phi) - ax cos(k_x . theta) cos phi   (13)
    R_phi = (1+z)^2 phi'' + (c2 + 2 (1+z) z') phi' + w^2 (1+z) sin phi
            + ax (1+z) cos(k_x . theta) sin phi - f2 cos(k_2 . theta)                         (14)

with ``ax = rx px^2``. The excitations sit at lattice vectors ``k_x`` (support motion
at px) and ``k_2`` (moment at p2) of the base frequencies ``omega`` of the response:

* model ``primary``: ``omega = (px, p2)``, ``k_x = (1, 0)``, ``k_2 = (0, 1)`` (one
  base frequency when only one excitation acts);
* model ``internal-1:2``: the swing answers at px/2, so ``omega = (px/2,)``, the
  support motion at ``k_x = 2`` and the moment (at p2 = px/2, the model's own
  condition) at ``k_2 = 1``.

The force f1 cos(p1 t) and the horizontal support motion ry would add base
frequencies (p1, py) that the two-frequency box does not carry: scenes with f1 or ry
non-zero are refused (:func:`frame`), never solved with the term dropped.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import SceneError
from ..params import split_ident

#: The scalars the residual depends on (besides the base frequencies), in order.
SCALARS = ("w2", "c1", "c2", "ax", "f2")


@dataclass(frozen=True)
class Frame:
    """Where the response lives: base frequencies and the lattice vectors that matter.

    ``kx``, ``k2``: lattice vectors of the two excitations (None: absent);
    ``named``: frequency name -> lattice vector, the components a table reports
    (e.g. ``{"px": (1, 0), "p2": (0, 1)}``); ``slow``: for the slow flow's amplitudes
    a1, a2, the (field, lattice vector) they describe to first order.
    """

    model: str
    names: tuple                 # names of the base frequencies, e.g. ("px", "p2") or ("px/2",)
    kx: tuple | None
    k2: tuple | None
    named: dict
    slow: tuple                  # ((0, k_a1), (1, k_a2)); a k is None where that amplitude is absent

    @property
    def m(self) -> int:
        return len(self.names)

    def omega(self, params) -> np.ndarray:
        """The base frequencies of ``params`` (m,)."""
        values = {"px": params.px, "p2": params.p2, "px/2": 0.5 * params.px}
        return np.array([values[n] for n in self.names], float)


def refuse(params, model: str = "primary", key_prefix: str = "params") -> None:
    """One-line refusal of what the two-frequency harmonic balance does not carry."""
    for name, what in (("f1", "the force along the pendulum at p1"),
                       ("ry", "the horizontal support motion at py")):
        v = float(getattr(params, name))
        if v != 0.0:
            raise SceneError(f"{key_prefix}.{name}", v,
                             f"0 for the exact response (--exact): {what} adds a base frequency "
                             "the two-frequency harmonic balance does not carry")


def frame(params, model: str = "primary", varying=()) -> Frame:
    """The frame of the response of ``params`` under ``model`` (module doc).

    ``varying``: parameters that a continuation will move (an excitation that is zero at
    the start but swept is kept in the frame).
    """
    refuse(params, model)
    model = split_ident(model)[0]   # the frame is the case's, at every order of its expansion
    has_x = params.rx > 0 or "rx" in varying
    has_2 = params.f2 > 0 or "f2" in varying
    if model == "internal-1:2":
        return Frame(model, ("px/2",), (2,) if has_x else None, (1,) if has_2 else None,
                     {"px": (2,), "px/2": (1,)}, ((0, (2,)), (1, (1,))))
    if model != "primary":
        raise SceneError("model", model, "primary or internal-1:2 for the exact response")
    if has_x and has_2:
        return Frame(model, ("px", "p2"), (1, 0), (0, 1), {"px": (1, 0), "p2": (0, 1)},
                     ((0, (1, 0)), (1, (0, 1))))
    if has_2:
        return Frame(model, ("p2",), None, (1,), {"p2": (1,)}, ((0, None), (1, (1,))))
    return Frame(model, ("px",), (1,) if has_x else None, None, {"px": (1,)}, ((0, (1,)), (1, None)))


def scalars(params) -> np.ndarray:
    """(w^2, c1, c2, rx px^2, f2) of ``params`` (:data:`SCALARS`)."""
    return np.array([params.w ** 2, params.c1, params.c2, params.rx * params.px ** 2, params.f2])


def _phase(k, theta):
    if k is None:
        return None
    k = tuple(k) + (0,) * (2 - len(k))
    return k[0] * theta[0] + k[1] * theta[1]


def _trig(phi):
    """(1 - cos phi, sin phi, cos phi) from the half angle's sine and cosine (1 - cos phi
    without cancellation; two transcendental evaluations instead of three)."""
    sh, ch = np.sin(0.5 * phi), np.cos(0.5 * phi)
    omc = 2.0 * sh * sh
    return omc, 2.0 * sh * ch, 1.0 - omc


class Pendulum:
    """Equation set (:class:`pendres.torus.hb.Equations`) of (13)-(14) for one frame.

    ``s`` = :func:`scalars` of the parameter point (changed in place by continuation).
    """

    nf = 2
    scalars = SCALARS

    def __init__(self, fr: Frame, s):
        self.frame = fr
        self.s = np.asarray(s, float)
        self._cache = {}

    def _forcing(self, theta):
        key = (theta[0].shape, id(theta[0]))
        hit = self._cache.get(key)
        if hit is None or hit[0] is not theta[0]:
            px = _phase(self.frame.kx, theta)
            p2 = _phase(self.frame.k2, theta)
            cx = np.cos(px) if px is not None else np.zeros(theta[0].shape)
            c2 = np.cos(p2) if p2 is not None else np.zeros(theta[0].shape)
            if len(self._cache) > 8:
                self._cache.clear()
            hit = self._cache[key] = (theta[0], cx, c2)
        return hit[1], hit[2]

    def pointwise(self, u, du, ddu, theta, jacobian: bool = False, trig=None):
        w2, c1, c2, ax, f2 = np.asarray(self.s, float).tolist()
        z, phi = u[0], u[1]
        zd, phid = du[0], du[1]
        zdd, phidd = ddu[0], ddu[1]
        cx, cf = self._forcing(theta)
        omc, s, c = _trig(phi) if trig is None else trig
        L = 1.0 + z
        A = ax * cx
        R = np.empty_like(u)
        R0, R1, t = R[0], R[1], np.empty_like(z)
        # R0 = zdd + c1 zd - L phid^2 + z + w2 omc - A c and
        # R1 = L^2 phidd + (c2 + 2 L zd) phid + (w2 + A) L s - f2 cf, left to right, in place
        # (the residual is evaluated at every iteration of the corrector)
        np.multiply(zd, c1, out=R0)
        R0 += zdd
        np.multiply(L, phid, out=t)
        t *= phid
        R0 -= t
        R0 += z
        np.multiply(omc, w2, out=t)
        R0 += t
        np.multiply(A, c, out=t)
        R0 -= t
        np.multiply(L, L, out=R1)
        R1 *= phidd
        np.multiply(L, 2.0, out=t)
        t *= zd
        t += c2
        t *= phid
        R1 += t
        np.add(A, w2, out=t)
        t *= L
        t *= s
        R1 += t
        np.multiply(cf, f2, out=t)
        R1 -= t
        if not jacobian:
            return R
        P = np.zeros((3, 2, 2) + z.shape)
        P[0, 0, 0] = 1.0 - phid * phid
        P[0, 0, 1] = (w2 + A) * s
        P[1, 0, 0] = c1
        P[1, 0, 1] = -2.0 * L * phid
        P[2, 0, 0] = 1.0
        P[0, 1, 0] = 2.0 * L * phidd + 2.0 * zd * phid + (w2 + A) * s
        P[0, 1, 1] = (w2 + A) * L * c
        P[1, 1, 0] = 2.0 * L * phid
        P[1, 1, 1] = c2 + 2.0 * L * zd
        P[2, 1, 1] = L * L
        return R, P

    def scale(self, u, du, ddu, theta, trig=None):
        w2, c1, c2, ax, f2 = np.abs(self.s)
        z, phi = u[0], u[1]
        zd, phid = du[0], du[1]
        zdd, phidd = ddu[0], ddu[1]
        cx, cf = self._forcing(theta)
        omc, s, c = _trig(phi) if trig is None else trig
        L = np.abs(1.0 + z)
        S = np.empty_like(u)
        S[0] = (np.abs(zdd) + c1 * np.abs(zd) + L * phid * phid + np.abs(z) + w2 * omc
                + ax * np.abs(cx * c))
        S[1] = (L * L * np.abs(phidd) + (c2 + 2 * L * np.abs(zd)) * np.abs(phid)
                + (w2 + ax * np.abs(cx)) * L * np.abs(s) + f2 * np.abs(cf))
        return S

    def pointwise_and_scale(self, u, du, ddu, theta):
        """:meth:`pointwise` and :meth:`scale` from one evaluation of the trigonometry (what
        costs most of either)."""
        trig = _trig(u[1])
        return self.pointwise(u, du, ddu, theta, trig=trig), self.scale(u, du, ddu, theta, trig=trig)

    def parameter_partials(self, u, du, ddu, theta):
        z, phi = u[0], u[1]
        zd, phid = du[0], du[1]
        cx, cf = self._forcing(theta)
        omc, s, c = _trig(phi)
        L = 1.0 + z
        D = np.zeros((5, 2) + z.shape)
        D[0, 0] = omc                    # w^2
        D[0, 1] = L * s
        D[1, 0] = zd                     # c1
        D[2, 1] = phid                   # c2
        D[3, 0] = -cx * c                # ax = rx px^2
        D[3, 1] = cx * L * s
        D[4, 1] = -cf                    # f2
        return D
