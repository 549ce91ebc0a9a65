"""numba kernel of one instant of the DO-365 alerting logic (``compiled=True``).

:func:`alert_step` is, pair by pair, :func:`hasim.saa.alerting.raw_levels` of the
levels' intervals, then :meth:`hasim.saa.alerting.AlertHysteresis.update` (M of N,
hysteresis, persistence), then each ownship's most severe alert (the ``np.maximum.at``
of :meth:`hasim.saa.daa.DaaMonitor.update`). Integers and comparisons only (the times
are compared, and subtracted only in the reference's ``t - last_time`` and
``t - init_time``), so it gives the reference's bits; ``tests/test_alerting.py`` checks
them on random sequences.
Imported only through :func:`hasim.kernels.import_kernels`.
"""

from __future__ import annotations

import numba
import numpy as np

import hasim.kernel_cache  # noqa: F401  (stamps the cache with the dependencies)
from hasim.types import BoolArray, FloatArray, IntArray

__all__ = ["alert_step"]


@numba.njit(cache=True, nogil=True, error_model="numpy")
def alert_step(
    intervals: FloatArray, times: FloatArray, act: BoolArray, last: IntArray,
    queue: IntArray, last_time: FloatArray, init_time: FloatArray, last_alert: IntArray,
    t: float, m: int, hysteresis_s: float, persistence_s: float,
    w: IntArray, i: IntArray, per_ac: IntArray,
) -> tuple[IntArray, IntArray]:  # fmt: skip
    """One instant of every pair's alerting; the hysteresis state is updated in place.

    Args:
        intervals: (L, 2, P) each level's (t_in, t_out), s.
        times: (L, 2) each level's (alerting, early alerting) time, s.
        act: (P,) both aircraft active (else raw and alert are 0).
        last: (P,) each pair's alert at the previous instant (-1: none).
        queue, last_time, init_time, last_alert: the :class:`AlertHysteresis` state
            ((P, n), (P,), (P,), (P,)), updated in place.
        t: the instant, s.
        m, hysteresis_s, persistence_s: of the alerting parameters.
        w, i: (P,) each pair's world and ownship.
        per_ac: (W, N) 0 for active ownships, -1 elsewhere; raised in place to each
            ownship's most severe alert.

    Returns:
        (raw, alert): (P,) the raw level and the alert of every pair.
    """
    n_l, n_p = intervals.shape[0], intervals.shape[2]
    n = queue.shape[1]
    raw = np.zeros(n_p, np.int64)
    alert = np.zeros(n_p, np.int64)
    window = np.empty(n, np.int64)
    for p in range(n_p):
        r = 0
        if act[p]:
            for k in range(n_l, 0, -1):
                t_in, t_out = intervals[k - 1, 0, p], intervals[k - 1, 1, p]
                t_alert = times[k - 1, 1] if last[p] == k else times[k - 1, 0]
                if t_in < t_out and t_in < t_alert:
                    r = k
                    break
        raw[p] = r
        lt = last_time[p]
        if np.isnan(lt) or t <= lt or t - lt > hysteresis_s:
            for q in range(n):
                queue[p, q] = r if q < m else -1
            init_time[p] = np.nan
            last_alert[p] = -1
        for q in range(n - 1):
            queue[p, q] = queue[p, q + 1]
        queue[p, n - 1] = r
        for q in range(n):  # insertion sort (n is a few)
            x = queue[p, q]
            at = q
            while at > 0 and window[at - 1] > x:
                window[at] = window[at - 1]
                at -= 1
            window[at] = x
        mofn = window[n - m]  # the m-th highest
        la, it = last_alert[p], init_time[p]
        hold = not np.isnan(it) and la > 0 and mofn < la and t >= it and t - it < persistence_s
        invalid = mofn < 0
        if not invalid and not hold and mofn > 0 and mofn > la:
            init_time[p] = t
        elif invalid:
            init_time[p] = np.nan
        if invalid:
            a = r
        elif hold:
            a = la
        else:
            a = max(mofn, 0)
        last_alert[p] = a
        last_time[p] = t
        if act[p]:
            alert[p] = a
            if a > per_ac[w[p], i[p]]:
                per_ac[w[p], i[p]] = a
    return raw, alert
