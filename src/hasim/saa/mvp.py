"""MVP: the Modified Voltage Potential resolver (Hoekstra), BlueSky's default (DESIGN 5).

Reference implementation read (not copied): TUDelft-CNS-ATM/bluesky,
``bluesky/traffic/asas/mvp.py`` (``MVP.MVP`` for one pair, ``MVP.resolve`` for the
sum over pairs). Per conflict pair MVP moves the predicted closest point of approach
out of the protected zone, like two like charges repelling:

Horizontal part. With ``t_h`` the horizontal time to CPA and ``d`` the intruder's
position relative to the own aircraft at that time (``d_h`` its horizontal part),
the own horizontal velocity changes by::

    dv_h = -(R - |d_h|) d_h / (|t_h| |d_h|)

i.e. away from the intruder, by the intrusion divided by the time left. When the
intruder is still outside the zone (``R < |r_h|`` and ``|d_h| < |r_h|``), BlueSky
replaces ``R - |d_h|`` by ``R / cos(asin(R/|r_h|) - asin(|d_h|/|r_h|)) - |d_h|`` so that
the new relative path is tangent to the zone rather than grazing into it; done here
too. ``|t_h|`` is used because t_h turns negative inside the zone. Head-on
(``|d_h| <= 10 m``): ``|d_h|`` is set to 10 m, perpendicular to ``r``.

Vertical part (BlueSky's ``iV`` / ``tsolV`` rules with the zone half-height equal to R
in sphere space): with ``dz`` the relative altitude and ``vz`` the intruder's minus the
own vertical speed, ``iV = R`` and ``tsolV = |dz / vz|`` when ``vz != 0``, else
``iV = R - |dz|`` and ``tsolV = t_LoS`` (the sphere entry time); when ``tsolV`` exceeds
the look-ahead, ``tsolV = t_LoS`` and ``iV = R``. The own vertical change has size
``iV / tsolV``.

Departures from BlueSky, all because here only the UAS resolves (BlueSky assumes
both aircraft of a pair run MVP):

* the vertical part is applied in full (BlueSky halves it, each aircraft taking half);
* the vertical direction is *away* from the intruder's relative altitude at the
  horizontal CPA (then at present, then BlueSky's rule: against the relative
  vertical speed, descending when level). BlueSky's rule alone lowers both
  aircraft of a level pair together (a no-op for the pair) and, applied by one side
  only, can push the UAS towards an intruder below it;
* head-on turns right (``d_h`` placed to the left of ``r``), as SAA1 and SAA2 do and as
  the rules of the air ask; BlueSky's substitute vector turns both aircraft left;
* times are floored at ``t_min_s`` (default 1 s, one SAA period) so the change is
  always finite. The speed magnitude is otherwise unconstrained.

For a single selected conflict the command is ``v_own + dv``.
"""

from __future__ import annotations

import numpy as np

from hasim.geometry.cpa import V_EPS, horizontal_cpa, sphere_entry_exit
from hasim.saa.base import _as_rows, _right_unit
from hasim.types import FloatArray

__all__ = ["MVP"]


class MVP:
    """Modified voltage potential resolver on M conflicts at once (sphere space).

    Args:
        lookahead_s: look-ahead T of the vertical rule, s (BlueSky ``dtlookahead``).
        t_min_s: floor on ``|t_h|`` and ``tsolV``, s.
        vertical: include the vertical part (False = horizontal only, which is
            BlueSky's default ``RMETHH`` setting).
        min_miss_m: head-on threshold and substitute miss distance, m (BlueSky: 10 m).
    """

    name: str = "mvp"

    def __init__(
        self,
        lookahead_s: float = 120.0,
        t_min_s: float = 1.0,
        vertical: bool = True,
        min_miss_m: float = 10.0,
    ) -> None:
        if not (lookahead_s > 0.0 and t_min_s > 0.0 and min_miss_m > 0.0):
            raise ValueError("MVP: lookahead_s, t_min_s and min_miss_m must be > 0")
        self.lookahead_s = float(lookahead_s)
        self.t_min_s = float(t_min_s)
        self.vertical = bool(vertical)
        self.min_miss_m = float(min_miss_m)

    def __repr__(self) -> str:
        return (
            f"MVP(lookahead_s={self.lookahead_s!r}, t_min_s={self.t_min_s!r}, "
            f"vertical={self.vertical!r}, min_miss_m={self.min_miss_m!r})"
        )

    def delta_v(
        self, r: FloatArray, v_own: FloatArray, v_int: FloatArray, radius: float
    ) -> tuple[FloatArray, FloatArray]:
        """Own velocity change (M, 3), m/s, and the mask of pairs in conflict (M,).

        A pair is in conflict when its straight relative path meets the open sphere
        and has not left it yet; elsewhere the change is zero.
        """
        r = _as_rows(r)
        v_own = _as_rows(v_own)
        v_int = _as_rows(v_int)
        vb = v_int - v_own  # BlueSky's vrel: intruder minus own; r(t) = r + vb t
        t_in, t_out, hit = sphere_entry_exit(r, vb, radius)
        active = np.asarray(hit, dtype=bool) & (t_out > 0.0)
        t_los = np.maximum(t_in, 0.0)

        # Horizontal part.
        t_h, _ = horizontal_cpa(r, vb)
        d = r + vb * t_h[:, None]
        d_h = d[:, :2]
        dh0 = np.hypot(d_h[:, 0], d_h[:, 1])
        dist_h = np.hypot(r[:, 0], r[:, 1])
        i_h = radius - dh0
        head = dh0 <= self.min_miss_m
        left = -_right_unit(r, -vb)[:, :2]
        d_h = np.where(head[:, None], self.min_miss_m * left, d_h)
        dh = np.where(head, self.min_miss_m, dh0)
        graze = (radius < dist_h) & (dh < dist_h)
        safe_dist = np.where(graze, dist_h, 1.0)
        ang = np.arcsin(np.where(graze, radius / safe_dist, 0.0)) - np.arcsin(
            np.where(graze, dh / safe_dist, 0.0)
        )
        erratum = np.cos(ang)
        mag_h = np.where(graze, radius / np.where(graze, erratum, 1.0) - dh, i_h)
        tt = np.maximum(np.abs(t_h), self.t_min_s)
        dv_h = -(mag_h / (tt * dh))[:, None] * d_h

        # Vertical part.
        if self.vertical:
            dz = r[:, 2]
            vz = vb[:, 2]
            movz = np.abs(vz) > V_EPS
            i_v = np.where(movz, radius, radius - np.abs(dz))
            t_sol = np.where(movz, np.abs(dz) / np.where(movz, np.abs(vz), 1.0), t_los)
            late = t_sol > self.lookahead_s
            t_sol = np.maximum(np.where(late, t_los, t_sol), self.t_min_s)
            i_v = np.where(late, radius, i_v)
            size = i_v / t_sol
            blue = np.where(movz, np.sign(vz), -1.0)
            away_now = np.where(dz != 0.0, -np.sign(dz), blue)
            sgn = np.where(d[:, 2] != 0.0, -np.sign(d[:, 2]), away_now)
            dv_z = size * sgn
        else:
            dv_z = np.zeros(r.shape[0])

        dv = np.concatenate([dv_h, dv_z[:, None]], axis=1)
        dv = np.where(active[:, None], dv, 0.0)
        return np.asarray(dv, dtype=np.float64), np.asarray(active)

    def resolve(
        self,
        r: FloatArray,
        v_own: FloatArray,
        v_int: FloatArray,
        radius: float,
        speed: FloatArray,
    ) -> FloatArray:
        """Commanded own velocity ``v_own + dv`` (M, 3), m/s (``speed`` is unused)."""
        dv, _ = self.delta_v(r, v_own, v_int, radius)
        return np.asarray(_as_rows(v_own) + dv, dtype=np.float64)

    def resolve_compiled(
        self, r: FloatArray, v_own: FloatArray, v_int: FloatArray, radius: float, speed: FloatArray
    ) -> FloatArray:
        """:meth:`resolve` by :mod:`hasim.saa.mvp_kernel` (the same bits; the arcsines
        of the tangent correction by numpy between its two kernels; ``speed`` unused)."""
        from hasim.kernels import as_contiguous, import_kernels

        k = import_kernels("hasim.saa.mvp_kernel")
        r, v_own, v_int = as_contiguous(np.float64, _as_rows(r), _as_rows(v_own), _as_rows(v_int))
        pre, args = k.mvp_pre(r, v_own, v_int, float(radius), self.min_miss_m)
        ang = np.arcsin(args[0]) - np.arcsin(args[1])
        out: FloatArray = k.mvp_post(
            r, v_own, v_int, float(radius), pre, ang, self.lookahead_s, self.t_min_s,
            self.vertical,
        )  # fmt: skip
        return out
