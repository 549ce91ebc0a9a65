"""Synthetic crowded airspace (DESIGN 8.3) and the traffic helpers the importers share.

:func:`generate_airspace` draws the paper's scenario (paper II: 600 km x 300 km x
45000 ft, 188 manned aircraft, 3 UAS) from :class:`~hasim.scenarios.airspace_config.
AirspaceParams`; the calibration and its sources are in ``docs/traffic.md``. The
output is a :class:`~hasim.scenarios.schema.ScenarioConfig` named and described as
**synthetic**. Everything is vectorised over aircraft; a seed gives an identical
scenario.

Also here, because the generator and both importers use them:

* the ISA standard atmosphere (ICAO Doc 7488) and the compressible CAS <-> TAS
  conversion via the impact pressure (EUROCONTROL BADA user manual, atmosphere
  model; BlueSky ``bluesky/tools/aero.py`` ``vcas2tas``/``vtas2cas``);
* :func:`beyond_box_targets`, the destination rule of DESIGN 8.3 (on the initial
  track, ``beyond`` past the box edge);
* true <-> grid heading conversion for the azimuthal equidistant frame
  (:mod:`hasim.geometry.frames`): a true track is measured from north at the
  aircraft, the engine's heading from the frame's y axis.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from scipy.special import ndtr, ndtri

from hasim.geometry.frames import (
    grid_heading_from_true,
    local_to_latlon,
)
from hasim.geometry.pruning import pairs_within
from hasim.scenarios.airspace_config import AirspaceParams
from hasim.scenarios.loader import parse_scenario
from hasim.scenarios.schema import DynamicsConfig, ScenarioConfig
from hasim.types import BoolArray, FloatArray, IntArray
from hasim.units import FPM, FT, KM, KT, NM, deg_to_rad, m_to_ft, mps_to_fpm, mps_to_kt

__all__ = [
    "ISA_GAMMA",
    "ISA_P0_PA",
    "ISA_R",
    "ISA_T0_K",
    "beyond_box_targets",
    "cas_to_tas",
    "generate_airspace",
    "grid_heading_from_true",
    "isa",
    "mach_to_tas",
    "sample_manned",
    "speed_of_sound",
    "tas_to_cas",
    "true_heading_from_grid",
]

# ISA (ICAO Doc 7488/3): sea-level pressure, temperature, gas constant of dry air,
# ratio of specific heats, standard gravity, tropospheric lapse rate, tropopause.
ISA_P0_PA: float = 101325.0
ISA_T0_K: float = 288.15
ISA_R: float = 287.05287
ISA_GAMMA: float = 1.4
ISA_G0: float = 9.80665
ISA_LAPSE_K_PER_M: float = -0.0065
ISA_TROPOPAUSE_M: float = 11000.0
ISA_TOP_M: float = 20000.0
"""Top of the isothermal layer; the model is not defined above (hasim rejects it)."""
_T11 = ISA_T0_K + ISA_LAPSE_K_PER_M * ISA_TROPOPAUSE_M  # 216.65 K
_EXP = -ISA_G0 / (ISA_LAPSE_K_PER_M * ISA_R)  # 5.25588
_P11 = ISA_P0_PA * (_T11 / ISA_T0_K) ** _EXP
_RHO0 = ISA_P0_PA / (ISA_R * ISA_T0_K)  # 1.225 kg/m^3
_MU = (ISA_GAMMA - 1.0) / ISA_GAMMA  # 2/7


def isa(h_m: FloatArray | float) -> tuple[FloatArray, FloatArray, FloatArray]:
    """ISA pressure (Pa), density (kg/m^3) and temperature (K) at pressure altitude h (m).

    Troposphere ``T = 288.15 - 0.0065 h``, ``p = p0 (T/T0)^(g0/(0.0065 R))`` up to
    11 km; isothermal 216.65 K above, ``p = p11 exp(-g0 (h - 11000) / (R T11))``.

    Raises:
        ValueError: h above 20 km (outside the two layers) or not finite.
    """
    h = np.asarray(h_m, dtype=np.float64)
    if not np.all(np.isfinite(h)) or np.any(h > ISA_TOP_M):
        raise ValueError("altitude outside the ISA model used here (finite, <= 20 km)")
    trop = h <= ISA_TROPOPAUSE_M
    t = np.where(trop, ISA_T0_K + ISA_LAPSE_K_PER_M * h, _T11)
    p_trop = ISA_P0_PA * (np.maximum(t, _T11) / ISA_T0_K) ** _EXP
    p_strat = _P11 * np.exp(-ISA_G0 * (h - ISA_TROPOPAUSE_M) / (ISA_R * _T11))
    p = np.where(trop, p_trop, p_strat)
    return p, p / (ISA_R * t), t


def speed_of_sound(h_m: FloatArray | float) -> FloatArray:
    """ISA speed of sound ``sqrt(gamma R T)``, m/s."""
    return np.sqrt(ISA_GAMMA * ISA_R * isa(h_m)[2])


def mach_to_tas(mach: FloatArray | float, h_m: FloatArray | float) -> FloatArray:
    """True airspeed (m/s) of a Mach number at pressure altitude h (m), ISA."""
    return np.asarray(mach, dtype=np.float64) * speed_of_sound(h_m)


def cas_to_tas(cas_mps: FloatArray | float, h_m: FloatArray | float) -> FloatArray:
    """Calibrated to true airspeed (m/s), ISA, compressible subsonic flow.

    Impact pressure from the CAS at sea level,
    ``qc = p0 ((1 + mu rho0 cas^2 / (2 p0))^(1/mu) - 1)`` with ``mu = (gamma-1)/gamma``,
    then ``tas = sqrt(2 p / (mu rho) ((1 + qc/p)^mu - 1))`` (BADA atmosphere model;
    BlueSky ``aero.vcas2tas``). Equal to the CAS at sea level.
    """
    cas = np.asarray(cas_mps, dtype=np.float64)
    p, rho, _ = isa(h_m)
    qc = ISA_P0_PA * ((1.0 + _MU * _RHO0 * cas * cas / (2.0 * ISA_P0_PA)) ** (1.0 / _MU) - 1.0)
    return np.sqrt(2.0 * p / (_MU * rho) * ((1.0 + qc / p) ** _MU - 1.0))


def tas_to_cas(tas_mps: FloatArray | float, h_m: FloatArray | float) -> FloatArray:
    """True to calibrated airspeed (m/s): the inverse of :func:`cas_to_tas`."""
    tas = np.asarray(tas_mps, dtype=np.float64)
    p, rho, _ = isa(h_m)
    qc = p * ((1.0 + _MU * rho * tas * tas / (2.0 * p)) ** (1.0 / _MU) - 1.0)
    return np.sqrt(2.0 * ISA_P0_PA / (_MU * _RHO0) * ((1.0 + qc / ISA_P0_PA) ** _MU - 1.0))


def beyond_box_targets(
    xy_m: FloatArray,
    alt_m: FloatArray,
    psi: FloatArray,
    vz_mps: FloatArray,
    speed_mps: FloatArray,
    half_extent_m: tuple[float, float],
    beyond_m: float,
    alt_bounds_m: tuple[float, float],
) -> FloatArray:
    """Destinations on the initial track, ``beyond_m`` past the box edge (DESIGN 8.3).

    The horizontal point is where the straight track along heading ``psi`` leaves
    the box ``[-hx, hx] x [-hy, hy]``, plus ``beyond_m``; the altitude follows the
    initial flight-path angle over that distance, clipped to ``alt_bounds_m``. The
    engine deactivates an aircraft when it leaves the box, before it gets there.

    Args:
        xy_m: (N, 2) start, m. alt_m, psi, vz_mps, speed_mps: (N,), m, rad, m/s.
        half_extent_m: half width and half length of the box, m (infinite for an
            unbounded box: then the destination is ``beyond_m`` ahead of the start).
        beyond_m: distance past the edge, m. alt_bounds_m: (floor, ceiling), m.

    Returns:
        (N, 3) destinations, m.
    """
    u = np.stack([np.sin(psi), np.cos(psi)], axis=-1)
    half = np.asarray(half_extent_m, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(u > 0, (half - xy_m) / u, np.where(u < 0, (-half - xy_m) / u, np.inf))
    t_exit = np.min(t, axis=-1)
    d = np.where(np.isfinite(t_exit), np.maximum(t_exit, 0.0), 0.0) + beyond_m
    horiz = np.sqrt(np.maximum(speed_mps**2 - vz_mps**2, 1e-12))
    alt = np.clip(alt_m + d * vz_mps / horiz, *alt_bounds_m)
    out: FloatArray = np.column_stack([xy_m + d[:, None] * u, alt])
    return out


def _unit(lat_deg: FloatArray, lon_deg: FloatArray) -> FloatArray:
    la, lo = np.deg2rad(lat_deg), np.deg2rad(lon_deg)
    return np.stack([np.cos(la) * np.cos(lo), np.cos(la) * np.sin(lo), np.sin(la)], axis=-1)


def true_heading_from_grid(
    xy_m: FloatArray, psi: FloatArray, lat0_deg: float, lon0_deg: float, step_m: float = 50.0
) -> FloatArray:
    """True heading (deg, [0, 360)) at local points of a grid heading ``psi`` (rad).

    Central difference: the 3D chord between the images of ``p -+ step u`` is
    resolved on the east/north unit vectors at ``p`` (error O(step^2 / R^2)).
    """
    u = np.stack([np.sin(psi), np.cos(psi)], axis=-1) * step_m
    la, lo = local_to_latlon(xy_m[:, 0], xy_m[:, 1], lat0_deg, lon0_deg)
    lap, lop = local_to_latlon(xy_m[:, 0] + u[:, 0], xy_m[:, 1] + u[:, 1], lat0_deg, lon0_deg)
    lam, lom = local_to_latlon(xy_m[:, 0] - u[:, 0], xy_m[:, 1] - u[:, 1], lat0_deg, lon0_deg)
    chord = _unit(lap, lop) - _unit(lam, lom)
    phi, lam_ = np.deg2rad(la), np.deg2rad(lo)
    east = np.stack([-np.sin(lam_), np.cos(lam_), np.zeros_like(lam_)], axis=-1)
    north = np.stack(
        [-np.sin(phi) * np.cos(lam_), -np.sin(phi) * np.sin(lam_), np.cos(phi)], axis=-1
    )
    b = np.arctan2(np.sum(chord * east, axis=-1), np.sum(chord * north, axis=-1))
    out: FloatArray = np.mod(np.rad2deg(b), 360.0)
    return out


# ----------------------------------------------------------------------------------------
# The generator
# ----------------------------------------------------------------------------------------


def _truncnorm(
    rng: np.random.Generator, n: int, mean: float, sd: float, lo: float, hi: float
) -> FloatArray:
    """Normal(mean, sd) truncated to [lo, hi] by inverse-CDF sampling (one draw each)."""
    if sd == 0.0:
        return np.full(n, mean)
    a, b = ndtr((lo - mean) / sd), ndtr((hi - mean) / sd)
    out: FloatArray = np.clip(mean + sd * ndtri(a + (b - a) * rng.random(n)), lo, hi)
    return out


def sample_manned(rng: np.random.Generator, p: AirspaceParams) -> dict[str, FloatArray]:
    """Draw the manned traffic mix (docs/traffic.md): everything but the positions.

    Returns:
        (N,) arrays: ``cls`` (0 cruise jet, 1 lower jet, 2 turboprop), ``alt`` (m),
        ``speed`` (true airspeed, m/s, within the manned 150-550 kt), ``vz`` (m/s,
        pitch within +-10 deg) and ``psi`` (heading, rad, uniform).
    """
    n, cr, lj, tp = p.n_manned, p.cruise, p.lower_jets, p.turboprops
    dyn = DynamicsConfig()
    cls = rng.choice(3, size=n, p=[cr.share, lj.share, tp.share])
    w = np.asarray(cr.level_weights, dtype=np.float64)
    levels = rng.choice(np.asarray(cr.levels_fl, dtype=np.float64), size=n, p=w / w.sum())
    alt_cr = 100.0 * levels + rng.uniform(-cr.alt_jitter_ft, cr.alt_jitter_ft, n)
    alt_lj = rng.uniform(lj.alt_min_ft, lj.alt_max_ft, n)
    alt_tp = rng.uniform(tp.alt_min_ft, tp.alt_max_ft, n)
    alt_ft = np.clip(np.choose(cls, [alt_cr, alt_lj, alt_tp]), p.floor_ft, p.ceiling_ft)
    h = alt_ft * FT
    mach = _truncnorm(rng, n, cr.mach_mean, cr.mach_sd, cr.mach_min, cr.mach_max)
    cas_lj = rng.uniform(lj.cas_min_kt, lj.cas_max_kt, n) * KT
    cas_tp = rng.uniform(tp.cas_min_kt, tp.cas_max_kt, n) * KT
    a = speed_of_sound(h)
    tas = np.choose(
        cls,
        [
            mach * a,
            np.minimum(cas_to_tas(cas_lj, h), lj.mach_max * a),
            np.minimum(cas_to_tas(cas_tp, h), tp.mach_max * a),
        ],
    )
    speed = np.clip(tas, dyn.manned_min_speed_kt * KT, dyn.manned_max_speed_kt * KT)
    vert = [cr.vertical, lj.vertical, tp.vertical]
    level = rng.random(n) < np.choose(cls, [v.level_share for v in vert])
    mag = rng.uniform(
        np.choose(cls, [v.min_rate_fpm for v in vert]),
        np.choose(cls, [v.max_rate_fpm for v in vert]),
    )
    sign = np.where(rng.random(n) < 0.5, -1.0, 1.0)
    vz_max = speed * math.sin(deg_to_rad(dyn.manned_max_pitch_deg)) * (1.0 - 1e-9)
    vz = np.where(level, 0.0, np.clip(sign * mag * FPM, -vz_max, vz_max))
    psi = rng.uniform(-math.pi, math.pi, n)
    return {"cls": cls.astype(np.float64), "alt": h, "speed": speed, "vz": vz, "psi": psi}


def _uas(rng: np.random.Generator, p: AirspaceParams) -> tuple[FloatArray, FloatArray, IntArray]:
    """UAS starts (U, 3) m, waypoints (U, K, 3) m (padded with the last) and counts (U,)."""
    q = p.uas
    u, k_max = q.count, q.waypoints_max
    hx = 0.5 * p.box_width_km * KM - q.margin_km * KM
    hy = 0.5 * p.box_length_km * KM - q.margin_km * KM
    lo_m, hi_m = q.alt_min_ft * FT, q.alt_max_ft * FT
    start = np.column_stack(
        [rng.uniform(-hx, hx, u), rng.uniform(-hy, hy, u), rng.uniform(lo_m, hi_m, u)]
    )
    n_wp = rng.integers(q.waypoints_min, q.waypoints_max + 1, size=u)
    wps = np.zeros((u, k_max, 3))
    prev = start.copy()
    slope = 0.8 * (q.max_climb_fpm * FPM) / (q.speed_kt * KT)
    for k in range(k_max):  # over waypoint slots (<= waypoints_max), vectorised over UAS
        cand = np.zeros((u, 2))
        length = np.zeros(u)
        todo = np.ones(u, dtype=bool)
        for _ in range(p.max_rounds):
            m = int(todo.sum())
            if m == 0:
                break
            ang = rng.uniform(-math.pi, math.pi, m)
            leg = rng.uniform(q.leg_min_km, q.leg_max_km, m) * KM
            c = prev[todo, :2] + leg[:, None] * np.column_stack([np.sin(ang), np.cos(ang)])
            cand[todo], length[todo] = c, leg
            ok = (np.abs(cand[:, 0]) <= hx) & (np.abs(cand[:, 1]) <= hy)
            todo &= ~ok
        if todo.any():
            raise RuntimeError("could not place UAS waypoints inside the box")
        dz = slope * length
        alt = np.clip(rng.uniform(lo_m, hi_m, u), prev[:, 2] - dz, prev[:, 2] + dz)
        wps[:, k] = np.column_stack([cand, alt])
        prev = wps[:, k].copy()
    idx = np.minimum(np.arange(k_max)[None, :], (n_wp - 1)[:, None])
    wps = np.take_along_axis(wps, idx[..., None], axis=1)  # slots past n_wp repeat the last
    return start, wps, n_wp


def _violators(pos: FloatArray, d_m: float, h_m: float) -> BoolArray:
    """(N,) mask: the later aircraft of every pair closer than d_m (horizontal), h_m (vertical)."""
    n = pos.shape[0]
    bad = np.zeros(n, dtype=bool)
    if n >= 2:
        _, _, j = pairs_within(pos[None], np.ones((1, n), dtype=bool), d_m, h_m)
        bad[j] = True
    return bad


def generate_airspace(
    rng: np.random.Generator | int, params: AirspaceParams | None = None
) -> ScenarioConfig:
    """The synthetic crowded airspace as a scenario (DESIGN 8.3, paper II).

    Manned aircraft: class (cruise jet / lower jet / turboprop), altitude, true
    airspeed, vertical rate and a uniform heading per ``params`` (docs/traffic.md);
    uniform positions in the box; destinations :func:`beyond_box_targets`. UAS:
    uniform starts and multi-waypoint plans inside the box (``params.uas``). No
    pair is in loss of separation at t = 0 (``separation_h_nm``/``_v_ft``, strict,
    as the engine counts it): the later aircraft of each violating pair is redrawn
    (a manned aircraft's horizontal position; for two UAS, the whole UAS plan set)
    until none is left.

    Args:
        rng: a generator, or an integer seed (then recorded in the description).
        params: generator parameters (default: the paper's scenario).

    Returns:
        A validated config named ``params.name`` whose description says it is synthetic,
        with ``[box]``, ``[frame]`` (``centre_lat_deg``/``centre_lon_deg``) and manned
        aircraft ``M001...`` then UAS ``UAS1...``.

    Raises:
        RuntimeError: separation or waypoints could not be satisfied in ``max_rounds``.
    """
    p = params or AirspaceParams()
    seed_note = f" (seed {rng})" if isinstance(rng, int) else ""
    gen = np.random.default_rng(rng) if isinstance(rng, int) else rng
    hx, hy = 0.5 * p.box_width_km * KM, 0.5 * p.box_length_km * KM
    d_m = p.separation_h_nm * NM * (1.0 + 1e-6)
    h_m = p.separation_v_ft * FT * (1.0 + 1e-6)
    u = p.uas.count
    for _ in range(p.max_rounds):
        start, wps, n_wp = _uas(gen, p)
        if not _violators(start, d_m, h_m).any():
            break
    else:
        raise RuntimeError("could not separate the UAS")
    m = sample_manned(gen, p)
    n = p.n_manned
    xy = np.column_stack([gen.uniform(-hx, hx, n), gen.uniform(-hy, hy, n)])
    for _ in range(p.max_rounds):
        pos = np.concatenate([start, np.column_stack([xy, m["alt"]])])
        bad = _violators(pos, d_m, h_m)[u:]
        k = int(bad.sum())
        if k == 0:
            break
        xy[bad] = np.column_stack([gen.uniform(-hx, hx, k), gen.uniform(-hy, hy, k)])
    else:
        raise RuntimeError("could not separate the manned aircraft")
    dest = beyond_box_targets(
        xy, m["alt"], m["psi"], m["vz"], m["speed"], (hx, hy),
        p.destination_beyond_nm * NM, (p.floor_ft * FT, p.ceiling_ft * FT),
    )  # fmt: skip
    width = max(3, len(str(n)))
    aircraft: list[dict[str, Any]] = []
    for i in range(n):  # building the config entries (not a simulation hot path)
        aircraft.append(
            {
                "id": f"M{i + 1:0{width}d}",
                "kind": "manned",
                "x_nm": float(xy[i, 0] / NM),
                "y_nm": float(xy[i, 1] / NM),
                "alt_ft": float(m_to_ft(m["alt"][i])),
                "heading_deg": float(np.mod(math.degrees(m["psi"][i]), 360.0)),
                "speed_kt": float(mps_to_kt(m["speed"][i])),
                "vertical_rate_fpm": float(mps_to_fpm(m["vz"][i])),
                "destination": _point(dest[i]),
                "pilot": p.pilot,
            }
        )
    for j in range(u):
        aircraft.append(
            {
                "id": f"UAS{j + 1}",
                "kind": "uas",
                "x_nm": float(start[j, 0] / NM),
                "y_nm": float(start[j, 1] / NM),
                "alt_ft": float(m_to_ft(start[j, 2])),
                "speed_kt": p.uas.speed_kt,
                "waypoints": [_point(w) for w in wps[j, : n_wp[j]]],
            }
        )
    data: dict[str, Any] = {
        "name": p.name,
        "description": (
            f"SYNTHETIC traffic, not real data: {n} manned aircraft and {u} UAS drawn by "
            f"hasim.scenarios.traffic.generate_airspace{seed_note}; calibration in docs/traffic.md"
        ),
        "sim": {
            "duration_s": p.duration_s,
            "dt_s": p.dt_s,
            "decision_period_s": p.decision_period_s,
        },
        "separation": {"horizontal_nm": p.separation_h_nm, "vertical_ft": p.separation_v_ft},
        "box": {
            "width_km": p.box_width_km,
            "length_km": p.box_length_km,
            "floor_ft": p.floor_ft,
            "ceiling_ft": p.ceiling_ft,
        },
        "frame": {"lat0_deg": p.centre_lat_deg, "lon0_deg": p.centre_lon_deg},
        "aircraft": aircraft,
    }
    return parse_scenario(data, p.name)


def _point(xyz: FloatArray) -> dict[str, float]:
    return {"x_nm": float(xyz[0] / NM), "y_nm": float(xyz[1] / NM), "alt_ft": float(xyz[2] / FT)}
