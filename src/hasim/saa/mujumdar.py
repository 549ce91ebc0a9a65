"""SAA2: aiming-point resolution of Mujumdar & Padhi (2011), paper eq 3 (DESIGN 5).

With ``v^ = unit(v_rel)``, ``s = r . v^`` (distance to the CPA along the relative
path) and the miss vector ``r_m = r - v_rel t_cpa = r - s v^`` (the intruder's
position relative to the UAS at the CPA), the aiming point is the point of the
protected sphere straight out along the miss direction, and the aim direction is::

    g = unit(s v^ - (R - |r_m|) r_m^).

The paper prints ``-v_A (r0 . v_AB/|v_AB|) - (R - |r_m|) r_m^``, a velocity times a
length added to a length; the expression above is the dimensionally consistent form
it stands for (DESIGN 5): for a static intruder at (5000, 500, 0) and v = (100, 0, 0)
with R = 1000 it gives the aim vector (5000, -500, 0), a point at distance R from the
intruder. Scaling (DESIGN 5):

* ``"relative"`` (default): ``v_own = v_int + lambda g`` with ``lambda >= 0`` and
  ``|v_own| = speed``, so the *relative* motion follows g. ``lambda`` is the larger
  root of ``|g|^2 l^2 + 2 (v_int . g) l + |v_int|^2 - speed^2 = 0``. When no root is
  ``>= 0`` (the intruder is faster than ``speed`` and moving so that no own velocity
  of that speed makes the relative motion point along g) we take the lambda >= 0
  that minimises ``| |v_int + lambda g| - speed |``, which is
  ``max(0, -(v_int . g) / |g|^2)`` (the closest approach of the line to the origin,
  since every point of it is then faster than ``speed``). The command is then
  slower than cruise only by the unavoidable amount, never faster.
* ``"absolute"``: ``v_own = speed * g``, the literal reading (in closed loop it can
  settle inside the zone; an option only).

Speeds are measured in *real* space: with ``z_scale = R_h / R_v`` the norm is
``|(x, y, z / z_scale)|``, so the command flies at cruise speed even when g has a
vertical part in sphere space. ``z_scale = 1`` (default) measures in the given space;
:func:`hasim.saa.detection.sense_and_avoid` supplies ``R_h / R_v`` through
:meth:`Mujumdar.with_z_scale`.
"""

from __future__ import annotations

import numpy as np

from hasim.geometry.cpa import V_EPS
from hasim.saa.base import PAR_EPS, MujumdarMode, _as_rows, _dot, _norm, _right_unit
from hasim.types import FloatArray

__all__ = ["Mujumdar"]


class Mujumdar:
    """SAA2 resolver (paper eq 3, Mujumdar & Padhi 2011) on M conflicts at once.

    Args:
        mode: ``"relative"`` (default) or ``"absolute"`` scaling, see module doc.
        z_scale: ``R_h / R_v`` used to measure speeds in real space (1 = as given).

    Degenerate cases: head-on ``r_m = 0`` takes ``r_m^ = -unit(r x z^)``, so g
    points to the right as in SAA1; ``|v_rel|`` below ``V_EPS`` keeps the own
    velocity; a pair that is not closing (``s <= 0``, which includes an intruder at
    the same point) or whose miss distance is already ``>= R`` keeps the own
    velocity (the aim point would lie behind, or pull towards the intruder).
    """

    name: str = "mujumdar"

    def __init__(self, mode: MujumdarMode = "relative", z_scale: float = 1.0) -> None:
        if mode not in ("relative", "absolute"):
            raise ValueError(f"Mujumdar mode must be 'relative' or 'absolute', got {mode!r}")
        if not z_scale > 0.0:
            raise ValueError(f"Mujumdar z_scale must be > 0, got {z_scale}")
        self.mode: MujumdarMode = mode
        self.z_scale: float = float(z_scale)

    def __repr__(self) -> str:
        return f"Mujumdar(mode={self.mode!r}, z_scale={self.z_scale!r})"

    def with_z_scale(self, z_scale: float) -> Mujumdar:
        """This resolver measuring speeds with ``z_scale`` (self if already so).

        Called by :func:`hasim.saa.detection.sense_and_avoid` with ``R_h / R_v``.
        """
        if z_scale == self.z_scale:
            return self
        return Mujumdar(self.mode, z_scale)

    def aim_direction(
        self, r: FloatArray, v_own: FloatArray, v_int: FloatArray, radius: float
    ) -> tuple[FloatArray, FloatArray]:
        """Unit aim direction g (M, 3) and the mask of pairs it applies to (M,).

        Where the mask is False, g is an arbitrary finite unit vector.
        """
        r = _as_rows(r)
        v_rel = _as_rows(v_own) - _as_rows(v_int)
        vn = _norm(v_rel)
        moving = vn > V_EPS
        v_hat = v_rel / np.where(moving, vn, 1.0)[:, None]
        s = _dot(r, v_hat)
        r_m = r - s[:, None] * v_hat
        rm_n = _norm(r_m)
        head_on = rm_n <= PAR_EPS * (_norm(r) + radius)
        rm_hat = np.where(
            head_on[:, None],
            -_right_unit(r, v_rel),
            r_m / np.where(head_on, 1.0, rm_n)[:, None],
        )
        miss = np.where(head_on, 0.0, rm_n)
        aim = s[:, None] * v_hat - (radius - miss)[:, None] * rm_hat
        an = _norm(aim)
        ok = an > 0.0
        fallback = np.where(moving[:, None], v_hat, np.array([1.0, 0.0, 0.0]))
        g = np.where(ok[:, None], aim / np.where(ok, an, 1.0)[:, None], fallback)
        active = moving & (s > 0.0) & (miss < radius) & ok
        return np.asarray(g, dtype=np.float64), np.asarray(active)

    def resolve(
        self,
        r: FloatArray,
        v_own: FloatArray,
        v_int: FloatArray,
        radius: float,
        speed: FloatArray,
    ) -> FloatArray:
        """Commanded own velocity (M, 3), m/s, sphere space.

        >>> import numpy as np
        >>> sa = Mujumdar("absolute").resolve(np.array([[20000.0, 1000, 0]]),
        ...     np.array([[200.0, 0, 0]]), np.array([[-200.0, 0, 0]]), 3000.0,
        ...     np.array([200.0]))
        >>> sa.round(3)
        array([[199.007, -19.901,   0.   ]])
        """
        v_own = _as_rows(v_own)
        v_int = _as_rows(v_int)
        speed = np.broadcast_to(np.asarray(speed, dtype=np.float64), v_own.shape[:1])
        g, active = self.aim_direction(r, v_own, v_int, radius)
        metric = np.array([1.0, 1.0, 1.0 / self.z_scale])
        gm = g * metric
        if self.mode == "absolute":
            out = speed[:, None] * g / _norm(gm)[:, None]
        else:
            vim = v_int * metric
            a = _dot(gm, gm)
            b = _dot(vim, gm)
            c = _dot(vim, vim) - speed * speed
            disc = b * b - a * c
            sq = np.sqrt(np.maximum(disc, 0.0))
            # Larger root, written without cancellation: (-b + sq)/a == -c/(b + sq).
            pos_b = (b > 0.0) & (disc >= 0.0)
            big = np.where(pos_b, -c / np.where(pos_b, b + sq, 1.0), (sq - b) / a)
            has_root = (disc >= 0.0) & (big >= 0.0)
            lam = np.where(has_root, big, np.maximum(0.0, -b / a))
            out = v_int + lam[:, None] * g
        res = np.where(active[:, None], out, v_own)
        return np.asarray(res, dtype=np.float64)

    def resolve_compiled(
        self, r: FloatArray, v_own: FloatArray, v_int: FloatArray, radius: float, speed: FloatArray
    ) -> FloatArray:
        """:meth:`resolve` by :func:`hasim.saa.mujumdar_kernel.mujumdar` (the same bits)."""
        from hasim.kernels import as_contiguous, import_kernels

        k = import_kernels("hasim.saa.mujumdar_kernel")
        rows = _as_rows(v_own).shape[:1]
        r, v_own, v_int, spd = as_contiguous(
            np.float64, _as_rows(r), _as_rows(v_own), _as_rows(v_int),
            np.broadcast_to(np.asarray(speed, dtype=np.float64), rows),
        )  # fmt: skip
        out: FloatArray = k.mujumdar(
            r, v_own, v_int, float(radius), spd, 1.0 / self.z_scale, self.mode == "absolute"
        )
        return out
