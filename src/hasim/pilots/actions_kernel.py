"""numba kernel of :func:`hasim.pilots.actions.apply_actions` (``kernels = "compiled"``).

Imported only through :func:`hasim.kernels.import_kernels`. The same arithmetic as
the numpy function, element by element: the heading change added (0.0 for the
actions that do not turn, so a -0.0 heading becomes 0.0 as there), wrapped by
:func:`hasim.kernel_ops.wrap_pi`; the pitch change added and clipped by
:func:`hasim.kernel_ops.fclip`. ``tests/test_actions.py`` checks the bits.
"""

from __future__ import annotations

import numba

import hasim.kernel_cache  # noqa: F401  (stamps the cache with the dependencies)
from hasim.kernel_ops import fclip, wrap_pi
from hasim.pilots.actions import DOWN, LEFT, PITCH_STEP_RAD, RIGHT, TURN_RAD, UP
from hasim.types import BoolArray, FloatArray, Int8Array

__all__ = ["apply_actions"]


@numba.njit(cache=True, nogil=True)
def apply_actions(
    psi_cmd: FloatArray,
    theta_cmd: FloatArray,
    actions: Int8Array,
    mask: BoolArray,
    max_pitch_rad: float,
) -> tuple[FloatArray, FloatArray]:
    """:func:`hasim.pilots.actions.apply_actions` of (W, N) arrays: new copies."""
    n_w, n = mask.shape
    psi, theta = psi_cmd.copy(), theta_cmd.copy()
    for w in range(n_w):
        for k in range(n):
            if not mask[w, k]:
                continue
            a = actions[w, k]
            dpsi = -TURN_RAD if a == LEFT else (TURN_RAD if a == RIGHT else 0.0)
            dth = PITCH_STEP_RAD if a == UP else (-PITCH_STEP_RAD if a == DOWN else 0.0)
            psi[w, k] = wrap_pi(psi_cmd[w, k] + dpsi)
            theta[w, k] = fclip(theta_cmd[w, k] + dth, -max_pitch_rad, max_pitch_rad)
    return psi, theta
