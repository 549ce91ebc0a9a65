"""JSON-ready summaries of a simulation (the figures of ``summary.json``).

Internal SI values are converted to the aviation units of the column names here,
at the edge (nm, ft, s).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from hasim.dynamics.state import MANNED, UAS
from hasim.sim.metrics import PAIR_TYPES
from hasim.units import m_to_ft, m_to_nm

if TYPE_CHECKING:
    from hasim.sim.result import SimResult

__all__ = ["summarize"]


def _num(x: float) -> float:
    """A finite float rounded to 6 decimals.

    Raises:
        ValueError: NaN or infinity (a bug: validated inputs give finite figures, and a
            ``null`` in summary.json only ever means "no such value", never NaN).
    """
    v = float(x)
    if not math.isfinite(v):
        raise ValueError(f"summary figure {v!r} is not finite")
    return round(v, 6)


def _done_time(x: float) -> float | None:
    """A UAS flight time, or None: not a UAS, or it has not completed its plan (NaN marks
    both in the metrics)."""
    return None if math.isnan(float(x)) else _num(x)


def summarize(result: SimResult, ids: Sequence[str], world: int = 0) -> dict[str, Any]:
    """Summary of one world of a run.

    Keys: ``los_events`` and ``nmac_events`` (totals) with their split by pair type
    (``los_events_manned_manned`` ...), ``time_in_los_s``, ``pairs`` (per pair:
    minimum horizontal separation in nm and vertical in ft, events), per-aircraft
    ``aircraft`` (deviation from plan in nm, extra path in nm, flown distance,
    UAS flight time in s, altitude clips), and means over manned aircraft and UAS.
    Every number is finite; ``null`` means "no such value", never NaN: the
    ``uas_flight_time_s`` of a manned aircraft or of a UAS that has not completed its
    plan, a ``mean_*_manned``/``mean_*_uas`` without aircraft of that kind, and
    ``mean_uas_flight_time_s`` while a UAS has not completed.
    """
    m = result.metrics
    fs = result.final_state
    w = world
    kind = fs.kind[w]
    out: dict[str, Any] = {
        "n_aircraft": len(ids),
        "end_time_s": _num(fs.t),
        "n_steps": int(result.n_steps),
        "los_events": int(m.los_events[w].sum()),
        "nmac_events": int(m.nmac_events[w].sum()),
        "time_in_los_s": _num(m.time_in_los_s[w].sum()),
    }
    for k, name in enumerate(PAIR_TYPES):
        out[f"los_events_{name}"] = int(m.los_events[w, k])
        out[f"nmac_events_{name}"] = int(m.nmac_events[w, k])
        out[f"time_in_los_s_{name}"] = _num(m.time_in_los_s[w, k])
    sel = m.pair_w == w
    pairs = []
    for i, j, h, v, nl, nn in zip(
        m.pair_i[sel],
        m.pair_j[sel],
        m.pair_min_h_m[sel],
        m.pair_min_v_m[sel],
        m.pair_los_events[sel],
        m.pair_nmac_events[sel],
        strict=True,
    ):
        pairs.append(
            {
                "a": ids[int(i)],
                "b": ids[int(j)],
                "min_horizontal_nm": _num(m_to_nm(float(h))),
                "min_vertical_ft": _num(m_to_ft(float(v))),
                "los_events": int(nl),
                "nmac_events": int(nn),
            }
        )
    out["pairs"] = pairs
    aircraft = []
    for n, ident in enumerate(ids):
        aircraft.append(
            {
                "id": ident,
                "kind": "uas" if kind[n] == UAS else "manned",
                "deviation_nm": _num(m_to_nm(float(m.deviation_m[w, n]))),
                "vertical_deviation_ft": _num(m_to_ft(float(m.vertical_deviation_m[w, n]))),
                "extra_path_nm": _num(m_to_nm(float(m.extra_path_m[w, n]))),
                "flown_nm": _num(m_to_nm(float(m.flown_m[w, n]))),
                "uas_flight_time_s": _done_time(m.uas_flight_time_s[w, n]),
                "altitude_clips": int(m.altitude_clips[w, n]),
            }
        )
    out["aircraft"] = aircraft
    nn_ = len(ids)
    for label, code in (("manned", MANNED), ("uas", UAS)):
        mask = kind[:nn_] == code
        dev = m.deviation_m[w, :nn_][mask]
        out[f"mean_deviation_nm_{label}"] = _num(m_to_nm(float(dev.mean()))) if dev.size else None
        vdev = m.vertical_deviation_m[w, :nn_][mask]
        out[f"mean_vertical_deviation_ft_{label}"] = (
            _num(m_to_ft(float(vdev.mean()))) if vdev.size else None
        )
    ft = m.uas_flight_time_s[w, :nn_][kind[:nn_] == UAS]
    out["mean_uas_flight_time_s"] = (
        _num(float(np.mean(ft))) if ft.size and np.all(np.isfinite(ft)) else None
    )
    out["uas_completed"] = int(np.sum(np.isfinite(ft)))
    out["altitude_clips"] = int(m.altitude_clips[w].sum())
    return out
