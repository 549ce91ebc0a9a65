"""numba kernel of the step loop's tail (``kernels = "compiled"``; needs numba).

Imported only through :func:`hasim.kernels.import_kernels`, by
:func:`hasim.sim.motion.fly_and_retire`. :func:`tail` does in one call what the step
loop otherwise does in five kernel calls and the numpy between them (module docstring
of :mod:`hasim.sim.stepper`, steps 3-4): the UAS command clipped to its envelope
(:func:`hasim.dynamics.dynamics_kernel.uas_command`), the dynamics step
(:func:`hasim.dynamics.dynamics_kernel.step`), waypoint sequencing and the manned
finish test (:func:`hasim.saa.guidance_kernel.advance_waypoints`,
:func:`hasim.saa.guidance_kernel.finished_manned`), the box test, and who retires.
It calls those kernels, so the bits are theirs; the glue is boolean.
``tests/test_dynamics_compiled.py`` checks it against the step-by-step path.
"""

from __future__ import annotations

import numba
import numpy as np

import hasim.kernel_cache  # noqa: F401  (stamps the cache with the dependencies)
from hasim.dynamics.dynamics_kernel import step, uas_command
from hasim.saa.guidance_kernel import advance_waypoints, finished_manned
from hasim.types import BoolArray, FloatArray, Int8Array, IntArray

__all__ = ["tail"]


@numba.njit(cache=True, nogil=True)
def tail(
    pos: FloatArray,
    vel: FloatArray,
    speed: FloatArray,
    psi: FloatArray,
    theta: FloatArray,
    kind: Int8Array,
    active: BoolArray,
    psi_c: FloatArray,
    th_c: FloatArray,
    v_cmd: FloatArray,
    uas: BoolArray,
    theta_cmd: FloatArray,
    vel_cmd: FloatArray,
    lim: FloatArray,
    lags: FloatArray,
    floor: float,
    ceiling: float,
    wp_index: IntArray,
    waypoints: FloatArray,
    n_waypoints: IntArray,
    capture: float,
    start: FloatArray,
    leg: FloatArray,
    length2: FloatArray,
    tracked: BoolArray,
    box: FloatArray,
    latched: IntArray,
) -> tuple[
    FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray,
    BoolArray, IntArray, BoolArray, BoolArray, IntArray,
]:  # fmt: skip
    """One step's motion and retirements (module docstring).

    Args (as the kernels called take them): the state's arrays; ``psi_c``, ``th_c``
    the effective manned commands (rad); ``v_cmd`` (W, N, 3) the SAA's command (m/s);
    ``uas`` (W, N) the UAS slots; ``lim`` the UAS limits of
    :func:`hasim.sim.motion.uas_command`; ``lags`` = (k_half, k_full, dt, k_u, tau_u)
    of :func:`hasim.dynamics.integrate.step_dynamics`; floor and ceiling (m); the
    plans' waypoints and the capture radius (m); the finish test's start, leg and
    squared length; the aircraft flown from recorded tracks (``tracked``); ``box`` =
    (x_min, x_max, y_min, y_max) (m); the latched intruders.

    Returns:
        ``(pos, vel, psi, theta, theta_cmd, vel_cmd, v_u, clipped, wp_index, active,
        uas_done, latched)`` after the step: the dynamics kernel's eight (the UAS
        heading and pitch still to be set from ``v_u``), the new waypoint indices, who
        is still active, the UAS that reached their last waypoint, and the latches
        (-1 for an aircraft that retired).
    """
    vel_c = uas_command(v_cmd, uas, vel_cmd, lim)
    pos_o, vel_o, psi_o, th_o, thc_o, vc_o, v_u, clipped = step(
        pos, vel, speed, psi, theta, kind, active, psi_c, th_c, vel_c, theta_cmd, vel_cmd,
        lags[0], lags[1], lags[2], lags[3], lags[4], floor, ceiling,
    )  # fmt: skip
    new_wp, reached = advance_waypoints(pos_o, pos, wp_index, waypoints, n_waypoints, capture)
    fin = finished_manned(pos_o, kind, start, leg, length2)
    n_w, n = active.shape
    wp_o = np.empty((n_w, n), np.int64)
    act_o = np.empty((n_w, n), np.bool_)
    done = np.empty((n_w, n), np.bool_)
    lat_o = np.empty((n_w, n), np.int64)
    for w in range(n_w):
        for a in range(n):
            flying_uas = uas[w, a] and active[w, a]
            done[w, a] = reached[w, a] and flying_uas and not tracked[w, a]
            wp_o[w, a] = new_wp[w, a] if flying_uas else wp_index[w, a]
            x, y = pos_o[w, a, 0], pos_o[w, a, 1]
            outside = x < box[0] or x > box[1] or y < box[2] or y > box[3]
            gone = outside or done[w, a] or (fin[w, a] and not tracked[w, a])
            act_o[w, a] = active[w, a] and not gone
            lat_o[w, a] = latched[w, a] if act_o[w, a] else -1
    return pos_o, vel_o, psi_o, th_o, thc_o, vc_o, v_u, clipped, wp_o, act_o, done, lat_o
