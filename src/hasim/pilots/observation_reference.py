"""The reference path of :func:`hasim.pilots.observation.observe` (paper III-B; tests only).

One pilot in plain Python, loops and the :mod:`math` module, written independently of
the vectorised code (rotations instead of basis vectors, quadratic roots instead of
the CPA form, angle comparisons instead of cosines); ``tests/test_observation.py``
asserts that both give the same observation for every pilot of random traffic.
"""

from __future__ import annotations

import itertools
import math

from hasim.dynamics.state import AircraftState, FlightPlan
from hasim.geometry.cpa import V_EPS
from hasim.geometry.cylinder import T_BIG
from hasim.pilots.actions import PITCH_STEP_RAD, STRAIGHT, TURN_RAD
from hasim.pilots.observation import OBSERVATION_FIELDS, ObservationParams
from hasim.types import Int8Array

__all__ = ["observe_scalar"]


def _cyl_interval(r: list[float], v: list[float], d: float, h: float) -> tuple[float, float]:
    """Open time interval (t_in, t_out) inside the cylinder; t_in >= t_out if never."""
    a = v[0] * v[0] + v[1] * v[1]
    c = r[0] * r[0] + r[1] * r[1] - d * d
    if a > V_EPS * V_EPS:
        b = r[0] * v[0] + r[1] * v[1]
        disc = b * b - a * c
        if disc <= 0.0:
            return 0.0, 0.0
        root = math.sqrt(disc)
        h_in, h_out = (-b - root) / a, (-b + root) / a
    elif c < 0.0:
        h_in, h_out = -math.inf, math.inf
    else:
        return 0.0, 0.0
    if abs(v[2]) > V_EPS:
        ta, tb = (-h - r[2]) / v[2], (h - r[2]) / v[2]
        v_in, v_out = min(ta, tb), max(ta, tb)
    elif abs(r[2]) < h:
        v_in, v_out = -math.inf, math.inf
    else:
        return 0.0, 0.0
    return max(h_in, v_in), min(h_out, v_out)


def _wrap(a: float) -> float:
    """Angle in (-pi, pi]."""
    r = math.remainder(a, 2 * math.pi)
    return math.pi if r == -math.pi else r


def _track(p: list[float], plan: FlightPlan, w: int, i: int) -> dict[str, float]:
    """Offsets from the plan polyline, segment by segment (the nearest one wins)."""
    verts = [[float(x) for x in plan.start[w, i]]]
    verts += [[float(x) for x in v] for v in plan.waypoints[w, i]]
    best: tuple[float, dict[str, float]] | None = None
    for a, b in itertools.pairwise(verts):
        dx, dy = b[0] - a[0], b[1] - a[1]
        length = math.hypot(dx, dy)
        if length == 0.0:
            d = math.hypot(p[0] - a[0], p[1] - a[1])
            cand = {"cross_track_m": d, "alt_offset_m": p[2] - a[2], "course": 0.0}
            cand["plan_slope"] = 0.0
        else:
            # rotate p - a into the segment's frame: along (x) and to the right (y)
            course = math.atan2(dx, dy)
            rx, ry = p[0] - a[0], p[1] - a[1]
            along = rx * math.sin(course) + ry * math.cos(course)
            right = rx * math.cos(course) - ry * math.sin(course)
            u = min(max(along / length, 0.0), 1.0)
            d = math.hypot(rx - u * dx, ry - u * dy)
            z = a[2] + u * (b[2] - a[2])
            cand = {"cross_track_m": right, "alt_offset_m": p[2] - z, "course": course}
            cand["plan_slope"] = math.atan2(b[2] - a[2], length)
        if best is None or d < best[0]:
            best = (d, cand)
    assert best is not None
    return best[1]


def _back(state: AircraftState, plan: FlightPlan, w: int, i: int) -> dict[str, list[float]]:
    """Aircraft i's way back: its foot, the track velocity, the rejoin point, the leg."""
    p = [float(x) for x in state.pos[w, i]]
    s = math.sqrt(sum(float(x) ** 2 for x in state.vel[w, i]))
    tr = _track(p, plan, w, i)
    c, g, xt, ht = tr["course"], tr["plan_slope"], tr["cross_track_m"], tr["alt_offset_m"]
    foot = [p[0] - xt * math.cos(c), p[1] + xt * math.sin(c), p[2] - ht]
    vp = [s * math.sin(c) * math.cos(g), s * math.cos(c) * math.cos(g), s * math.sin(g)]
    ahead = max(abs(xt) / math.tan(TURN_RAD), abs(ht) / math.tan(PITCH_STEP_RAD))
    rejoin = [foot[0] + ahead * math.sin(c), foot[1] + ahead * math.cos(c)]
    rejoin.append(foot[2] + ahead * math.tan(g))
    leg = [rejoin[k] - p[k] for k in range(3)]
    t1 = math.sqrt(sum(x * x for x in leg)) / max(s, 1e-9)
    u = [x / max(t1, 1e-9) for x in leg]
    return {"p": p, "foot": foot, "vp": vp, "rejoin": rejoin, "t1": [t1], "u": u}


def _conflict(r: list[float], v: list[float], d: float, h: float, horizon: float) -> bool:
    t_in, t_out = _cyl_interval(r, v, d, h)
    return t_in < t_out and t_in < horizon and t_out > 0.0


def _return_blocked(
    state: AircraftState, plan: FlightPlan, p: ObservationParams, w: int, i: int, j: int
) -> bool:
    """Aircraft i's return probe against j (the rule of ``Observation.return_conflict``)."""
    a, b = _back(state, plan, w, i), _back(state, plan, w, j)
    va, vb = [float(x) for x in state.vel[w, i]], [float(x) for x in state.vel[w, j]]
    d, h, probe = p.return_margin * p.los_h_m, p.return_margin * p.los_v_m, p.return_probe_s

    def sub(x: list[float], y: list[float]) -> list[float]:
        return [x[k] - y[k] for k in range(3)]

    band_a = sorted((a["p"][2], a["foot"][2]))
    band_b = sorted((b["p"][2], b["foot"][2]))
    gap = max(band_b[0] - band_a[1], band_a[0] - band_b[1])
    r = sub(b["p"], a["p"])
    if math.hypot(r[0], r[1]) < p.los_h_m and gap < p.los_v_m:
        return True  # the two returns would cross each other's level
    if _conflict(r, sub(vb, va), d, h, probe):
        return True  # as they fly now
    if _conflict(sub(b["foot"], a["foot"]), sub(b["vp"], a["vp"]), d, h, probe):
        return True  # both back on their tracks
    t1 = a["t1"][0]
    if _conflict(r, sub(vb, a["u"]), d, h, min(t1, probe)):
        return True  # i on its way back, j as it flies
    later = [b["p"][k] + vb[k] * t1 - a["rejoin"][k] for k in range(3)]
    return t1 < probe and _conflict(later, sub(vb, a["vp"]), d, h, max(probe - t1, 0.0))


def observe_scalar(
    state: AircraftState,
    plan: FlightPlan,
    params: ObservationParams,
    prev_action: Int8Array,
    w: int,
    i: int,
) -> dict[str, float]:
    """Reference observation of aircraft ``i`` of world ``w`` (plain Python; for tests).

    Returns the :class:`Observation` fields (but ``observer``) as Python numbers.
    """
    p = params
    pi_ = [float(x) for x in state.pos[w, i]]
    vi = [float(x) for x in state.vel[w, i]]
    psi = math.atan2(vi[0], vi[1])
    th = math.atan2(vi[2], math.hypot(vi[0], vi[1]))
    out: dict[str, float] = dict.fromkeys(OBSERVATION_FIELDS, 0.0)
    out.update(intruder=-1, t_los=T_BIG, prev_action=STRAIGHT)
    if not bool(state.active[w, i]):
        return out
    found: list[tuple[float, float, int, float, float, float, float, float, float]] = []
    traffic = ret = 0
    track = _track(pi_, plan, w, i)
    speed = math.sqrt(sum(x * x for x in vi))
    for j in range(state.n_aircraft):
        if j == i or not bool(state.active[w, j]):
            continue
        r = [float(state.pos[w, j, k]) - pi_[k] for k in range(3)]
        v = [float(state.vel[w, j, k]) - vi[k] for k in range(3)]
        # Rotate r by -psi about z (x right, y forward), then by -theta about the right axis.
        right = r[0] * math.cos(psi) - r[1] * math.sin(psi)
        fwd_h = r[0] * math.sin(psi) + r[1] * math.cos(psi)
        fwd = fwd_h * math.cos(th) + r[2] * math.sin(th)
        up = -fwd_h * math.sin(th) + r[2] * math.cos(th)
        phi_h = math.atan2(right, fwd)
        phi_v = math.atan2(up, math.hypot(right, fwd))
        dist = math.sqrt(r[0] ** 2 + r[1] ** 2 + r[2] ** 2)
        rv = r[0] * v[0] + r[1] * v[1] + r[2] * v[2]
        los_now = math.hypot(r[0], r[1]) < p.los_h_m and abs(r[2]) < p.los_v_m
        t_in, t_out = _cyl_interval(r, v, p.los_h_m, p.los_v_m)
        predicted = t_in < t_out and t_in < p.window_s and t_out > 0.0
        in_sector = dist < p.horizon_m and abs(phi_h) <= p.half_angle_h_rad
        in_sector = in_sector and abs(phi_v) <= p.half_angle_v_rad
        near = los_now or dist < p.horizon_m
        traffic = 1 if near else traffic
        if near and not ret and _return_blocked(state, plan, p, w, i, j):
            ret = 1
        if los_now or (in_sector and rv < 0.0 and predicted):
            t_los = 0.0 if los_now else max(t_in, 0.0)
            psi_j = math.atan2(float(state.vel[w, j, 0]), float(state.vel[w, j, 1]))
            rate = rv / dist if dist > 0 else 0.0
            found.append((t_los, dist, j, phi_h, phi_v, rate, psi_j, r[2], v[2]))
    d = [float(plan.final_target()[w, i, k]) - pi_[k] for k in range(3)]
    beta_h = math.remainder(psi - math.atan2(d[0], d[1]), 2 * math.pi)
    beta_h = math.pi if beta_h == -math.pi else beta_h
    beta_v = th - math.atan2(d[2], math.hypot(d[0], d[1]))
    cx, cy = vi[1] * d[2] - vi[2] * d[1], vi[2] * d[0] - vi[0] * d[2]
    cz = vi[0] * d[1] - vi[1] * d[0]
    dot = vi[0] * d[0] + vi[1] * d[1] + vi[2] * d[2]

    def sgn(x: float) -> int:
        return 0 if abs(x) <= p.beta_deadband_rad else (1 if x > 0 else -1)

    out.update(beta_h=beta_h, beta_v=beta_v, sgn_beta_h=sgn(beta_h), sgn_beta_v=sgn(beta_v))
    out.update(dev_angle=math.atan2(math.sqrt(cx * cx + cy * cy + cz * cz), dot))
    out.update(prev_action=int(prev_action[w, i]), traffic=traffic, return_conflict=ret)
    out.update(track, speed=speed, pitch=th)
    out.update(
        course_err=_wrap(psi - out["course"]),
        course_err_cmd=_wrap(float(state.psi_cmd[w, i]) - out["course"]),
    )
    del out["course"]
    psi_c, th_c = float(state.psi_cmd[w, i]), float(state.theta_cmd[w, i])
    bh_c = math.remainder(psi_c - math.atan2(d[0], d[1]), 2 * math.pi)
    out.update(beta_h_cmd=math.pi if bh_c == -math.pi else bh_c, pitch_cmd=th_c)
    out.update(beta_v_cmd=th_c - math.atan2(d[2], math.hypot(d[0], d[1])))
    if not found:
        return out
    t_los, dist, j, phi_h, phi_v, rate, psi_j, dz, vz = min(found)
    dpsi_deg = math.degrees(math.remainder(psi_j - psi, 2 * math.pi))
    if abs(dpsi_deg) >= math.degrees(p.enc_head_on_rad):
        enc_h = -1.0  # C#1 head-on
    elif abs(dpsi_deg) <= math.degrees(p.enc_same_dir_rad):
        enc_h = 1.0  # C#4 same direction / overtaking
    else:
        enc_h = -0.5 if dpsi_deg > 0 else 0.5  # C#2 from the left / C#3 from the right
    closure = -vz if dz > 0 else (vz if dz < 0 else 0.0)  # rate at which |dz| shrinks
    converging = closure > p.enc_v_rate_mps
    if dz > 0 or (dz == 0 and vz >= 0):  # above
        enc_v = -1.0 if converging else -0.5  # C#5 / C#6
    else:
        enc_v = 0.5 if converging else 1.0  # C#7 / C#8
    out.update(intruder=j, status=1, n_detected=len(found), phi_h=phi_h, phi_v=phi_v)
    out.update(enc_h=enc_h, enc_v=enc_v, range_m=dist, range_rate=rate, t_los=t_los)
    return out
