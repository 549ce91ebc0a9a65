"""numba kernels of the plan velocity and the waypoint sequencing (``kernels = "compiled"``).

Imported only through :func:`hasim.kernels.import_kernels`. The reference path is
:func:`hasim.saa.guidance.waypoint_velocity` (UAS),
:func:`hasim.dynamics.state.heading_pitch_to_velocity` (manned) as combined by the
stepper's plan velocity (:func:`hasim.sim.motion.plan_velocity`), and
:func:`hasim.saa.guidance.advance_waypoints`. The
kernels repeat their arithmetic in its order (the 3-term dot products in numpy's
einsum order, :func:`hasim.saa.scan_kernel.dot3`; ``np.clip`` and ``np.maximum`` by
:mod:`hasim.kernel_ops`, signed zeros included; sine, cosine, square root and
``hypot``, whose numba versions agree with numpy's on every argument measured,
docs/benchmarks.md "Kernels"), one loop over the aircraft instead of about thirty
numpy passes; ``tests/test_dynamics_compiled.py``
checks the same bits.
"""

from __future__ import annotations

import numba
import numpy as np

import hasim.kernel_cache  # noqa: F401  (stamps the cache with the dependencies)
from hasim.kernel_ops import fclip, fmax
from hasim.saa.scan_kernel import dot3
from hasim.types import BoolArray, FloatArray, Int8Array, IntArray

__all__ = ["advance_waypoints", "finished_manned", "plan_velocity"]

_UAS: int = 1  # hasim.dynamics.state.UAS
_MANNED: int = 0  # hasim.dynamics.state.MANNED


@numba.njit(cache=True, nogil=True)
def plan_velocity(
    pos: FloatArray,
    waypoints: FloatArray,
    wp_index: IntArray,
    n_waypoints: IntArray,
    speed: FloatArray,
    psi_cmd: FloatArray,
    theta_cmd: FloatArray,
    kind: IntArray,
    max_climb: float,
    max_descent: float,
) -> FloatArray:
    """(W, N, 3) velocity each aircraft flies without a conflict, m/s: a UAS towards its
    current waypoint at its speed (vertical rate clipped), a manned aircraft along its
    commanded heading and pitch."""
    n_w, n = speed.shape
    out = np.empty((n_w, n, 3))
    for w in range(n_w):
        for a in range(n):
            spd = speed[w, a]
            if kind[w, a] == _UAS:
                k = min(wp_index[w, a], n_waypoints[w, a] - 1)
                dx = waypoints[w, a, k, 0] - pos[w, a, 0]
                dy = waypoints[w, a, k, 1] - pos[w, a, 1]
                dz = waypoints[w, a, k, 2] - pos[w, a, 2]
                dn = np.sqrt(dot3(dx, dy, dz, dx, dy, dz))
                dh = np.hypot(dx, dy)
                vz = spd * dz / (dn if dn > 0.0 else 1.0)
                vz = fclip(vz, -max_descent, max_climb)
                vh = np.sqrt(fmax(spd * spd - vz * vz, 0.0))
                ex = dx / dh if dh > 0.0 else 0.0
                ey = dy / dh if dh > 0.0 else 1.0
                out[w, a, 0], out[w, a, 1], out[w, a, 2] = vh * ex, vh * ey, vz
            else:
                psi, th = psi_cmd[w, a], theta_cmd[w, a]
                ct = np.cos(th)
                out[w, a, 0] = spd * np.sin(psi) * ct
                out[w, a, 1] = spd * np.cos(psi) * ct
                out[w, a, 2] = spd * np.sin(th)
    return out


@numba.njit(cache=True, nogil=True)
def advance_waypoints(
    pos: FloatArray,
    prev_pos: FloatArray,
    wp_index: IntArray,
    waypoints: FloatArray,
    n_waypoints: IntArray,
    capture_radius_m: float,
) -> tuple[IntArray, BoolArray]:
    """:func:`hasim.saa.guidance.advance_waypoints`: (new index, reached the last)."""
    n_w, n = wp_index.shape
    n_k = waypoints.shape[2]
    new = np.empty((n_w, n), np.int64)
    reached = np.empty((n_w, n), np.bool_)
    cr2 = capture_radius_m * capture_radius_m
    for w in range(n_w):
        for a in range(n):
            idx, nwp = wp_index[w, a], n_waypoints[w, a]
            k = min(max(min(idx, nwp - 1), 0), n_k - 1)
            rx = pos[w, a, 0] - waypoints[w, a, k, 0]
            ry = pos[w, a, 1] - waypoints[w, a, k, 1]
            rz = pos[w, a, 2] - waypoints[w, a, k, 2]
            if k >= 1:
                km1 = k - 1
                lx = waypoints[w, a, k, 0] - waypoints[w, a, km1, 0]
                ly = waypoints[w, a, k, 1] - waypoints[w, a, km1, 1]
                lz = waypoints[w, a, k, 2] - waypoints[w, a, km1, 2]
            else:
                lx = waypoints[w, a, k, 0] - prev_pos[w, a, 0]
                ly = waypoints[w, a, k, 1] - prev_pos[w, a, 1]
                lz = waypoints[w, a, k, 2] - prev_pos[w, a, 2]
            captured = dot3(rx, ry, rz, rx, ry, rz) <= cr2
            passed = dot3(rx, ry, rz, lx, ly, lz) >= 0.0
            nxt = idx + 1 if idx < nwp and (captured or passed) else idx
            new[w, a] = nxt
            reached[w, a] = nxt >= nwp
    return new, reached


@numba.njit(cache=True, nogil=True)
def finished_manned(
    pos: FloatArray, kind: Int8Array, start: FloatArray, leg: FloatArray, length2: FloatArray
) -> BoolArray:
    """:func:`hasim.sim.motion.finished_manned`: (W, N) manned aircraft whose horizontal
    progress along the start -> destination leg reached its length (the destination's
    plane). The same products and sum as numpy's two-term einsum."""
    n_w, n = kind.shape
    done = np.zeros((n_w, n), np.bool_)
    for w in range(n_w):
        for a in range(n):
            if kind[w, a] != _MANNED or not length2[w, a] > 0.0:
                continue
            along = (pos[w, a, 0] - start[w, a, 0]) * leg[w, a, 0] + (
                pos[w, a, 1] - start[w, a, 1]
            ) * leg[w, a, 1]
            done[w, a] = along >= length2[w, a]
    return done
