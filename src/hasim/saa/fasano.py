"""SAA1: collision-cone resolution of Fasano et al. (2008), paper eq 2 (DESIGN 5).

Seen from the UAS, the protected sphere of radius R around the intruder subtends a
collision cone of half-angle ``eta = asin(R/|r|)`` about ``r^``. A relative velocity
inside the cone (angle ``zeta`` to ``r`` below ``eta``) leads into the sphere.
SAA1 rotates ``v_rel`` in the plane of ``(r, v_rel)`` onto the cone edge and keeps
its projection there::

    w^ = unit(v_rel^ - cos(zeta) r^)            (in-plane unit normal to r^)
    u  = cos(eta) r^ + sin(eta) w^               (cone-edge direction)
    v_rel' = (v_rel . u) u,     v_own' = v_rel' + v_int.

Equality with the paper's printed expression: ``v_rel . u = |v_rel| (cos zeta cos
eta + sin zeta sin eta) = |v_rel| cos(eta - zeta)`` and, since ``w^ = (v_rel^ -
cos(zeta) r^) / sin(zeta)``,
``u = [sin(eta) v_rel^ + (cos(eta) sin(zeta) - sin(eta) cos(zeta)) r^] / sin(zeta)
= [sin(eta) v_rel^ - sin(eta - zeta) r^] / sin(zeta)``, so
``v_rel' = |v_rel| cos(eta - zeta) / sin(zeta) [sin(eta) v_rel^ - sin(eta - zeta) r^]``,
which is paper eq 2 with ``v_AB = v_rel``, ``v_B = v_int``.

Minimum norm: the cone surface is a union of half-lines ``t u'`` with ``u'`` at
angle eta to ``r^``; the nearest point of a half-line to ``v_rel`` is its
projection ``(v_rel . u') u'``, at distance ``|v_rel| sin(angle(v_rel, u'))``; that
angle is smallest (``eta - zeta``) for the edge in the plane of ``(r, v_rel)`` on
the side of ``v_rel``. Hence ``|v_rel' - v_rel| = |v_rel| sin(eta - zeta)`` is the
smallest change of own velocity that reaches the cone boundary, and the new
relative path is tangent to the sphere: ``d_cpa = |r| sin(eta) = R``.
"""

from __future__ import annotations

import numpy as np

from hasim.geometry.cpa import V_EPS
from hasim.saa.base import PAR_EPS, R_EPS, _as_rows, _dot, _norm, _right_unit
from hasim.types import FloatArray

__all__ = ["Fasano"]


class Fasano:
    """SAA1 resolver (paper eq 2, Fasano et al. 2008) on M conflicts at once.

    Degenerate cases (DESIGN 5):
        * ``zeta = 0`` (exact collision course): ``w^ = unit(r x z^)``, a right turn.
        * ``|r| < R`` (already inside, a LoS): ``eta = pi/2``, i.e. the closing
          component of ``v_rel`` along ``r^`` is removed (so an exactly closing
          pair inside is brought to zero relative velocity: it stops closing);
          a pair inside the zone that is already separating is left alone.
        * ``|v_rel|`` below ``V_EPS`` or ``|r|`` below 1e-9 m (no defined cone):
          the own velocity is kept.
        * A relative velocity already outside the cone (``zeta >= eta``: no
          conflict with this sphere) is kept: eq 2 would rotate it onto the edge,
          towards the intruder.

    Angles use ``atan2`` only; nothing divides by ``sin(zeta)``.
    """

    name: str = "fasano"

    def resolve(
        self,
        r: FloatArray,
        v_own: FloatArray,
        v_int: FloatArray,
        radius: float,
        speed: FloatArray,
    ) -> FloatArray:
        """Commanded own velocity (M, 3), m/s, sphere space (``speed`` is unused).

        >>> import numpy as np
        >>> Fasano().resolve(np.array([[10000.0, 0, 0]]), np.array([[200.0, 0, 0]]),
        ...                  np.array([[-200.0, 0, 0]]), 2000.0, np.array([200.0])).round(3)
        array([[184.   , -78.384,   0.   ]])
        """
        r = _as_rows(r)
        v_own = _as_rows(v_own)
        v_int = _as_rows(v_int)
        v_rel = v_own - v_int
        rn = _norm(r)
        vn = _norm(v_rel)
        r_hat = r / np.where(rn > R_EPS, rn, 1.0)[:, None]

        along = _dot(v_rel, r_hat)
        perp = v_rel - along[:, None] * r_hat
        pn = _norm(perp)
        zeta = np.arctan2(pn, along)
        inside = rn < radius
        eta = np.where(
            inside,
            0.5 * np.pi,
            np.arctan2(radius, np.sqrt(np.maximum(rn * rn - radius * radius, 0.0))),
        )
        active = (vn > V_EPS) & (rn > R_EPS) & (zeta < eta)

        head_on = pn <= PAR_EPS * vn
        w = np.where(
            head_on[:, None],
            _right_unit(r, v_rel),
            perp / np.where(head_on, 1.0, pn)[:, None],
        )
        # Re-orthogonalise against r^ so that the angle of u to r^ is eta to rounding.
        w = w - _dot(w, r_hat)[:, None] * r_hat
        w = w / np.maximum(_norm(w), 1e-300)[:, None]

        u = np.cos(eta)[:, None] * r_hat + np.sin(eta)[:, None] * w
        v_rel_new = _dot(v_rel, u)[:, None] * u
        out = np.where(active[:, None], v_rel_new + v_int, v_own)
        return np.asarray(out, dtype=np.float64)

    def resolve_compiled(
        self, r: FloatArray, v_own: FloatArray, v_int: FloatArray, radius: float, speed: FloatArray
    ) -> FloatArray:
        """:meth:`resolve` by :mod:`hasim.saa.fasano_kernel` (the same bits; the two
        arctan2 by numpy between its kernels; ``speed`` unused)."""
        from hasim.kernels import as_contiguous, import_kernels

        k = import_kernels("hasim.saa.fasano_kernel")
        r, v_own, v_int = as_contiguous(np.float64, _as_rows(r), _as_rows(v_own), _as_rows(v_int))
        pn, along, rn = k.fasano_pre(r, v_own, v_int)
        zeta = np.arctan2(pn, along)
        eta = np.where(
            rn < radius,
            0.5 * np.pi,
            np.arctan2(radius, np.sqrt(np.maximum(rn * rn - radius * radius, 0.0))),
        )
        out: FloatArray = k.fasano_post(r, v_own, v_int, zeta, eta)
        return out
