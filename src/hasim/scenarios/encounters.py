"""Random single encounters, constructed at the closest point of approach (DESIGN 8.1).

As in MIT Lincoln Laboratory's encounter models, each encounter is drawn at its
closest point of approach (CPA) and propagated back in straight lines to the
start. Every draw is independent per encounter and per intruder:

* speeds U[150, 550] kt (airspeed |v|), own heading U[0, 360) deg, intruder
  heading = own heading + relative heading U[0, 360) deg;
* vertical rates: level with probability 0.6, else U[-2000, 2000] ft/min
  (independently for each aircraft; pitch ``asin(vz / |v|)`` is at most 7.6 deg,
  inside the +-10 deg pitch range of paper II-B);
* horizontal miss distance (HMD) U[0, 5] nm, on a random side (either side of the
  relative track with probability 1/2), vertical miss distance (VMD, intruder
  minus own altitude) U[-1000, 1000] ft, own CPA altitude U[10000, 35000] ft;
* time to CPA ``t_cpa = max(U[90, 150] s, t_range)``, where ``t_range`` is the
  least time that puts every intruder at a horizontal range of at least 12 nm at
  the start (beyond the 20 s look-ahead and the largest distance horizon, 10 nm);
  draws needing ``t_cpa > 240 s`` (slow closure, e.g. overtaking at similar speed)
  are rejected and redrawn, so the generated set is conditioned on encounters that
  reach CPA within 4 minutes (the rejected share is reported in the result);
* the CPA is *horizontal*: at ``t_cpa`` the horizontal distance is minimal and
  equals the HMD, and the altitude difference is the VMD;
* destination: on each aircraft's initial (3D, straight) track, 30 nm of
  horizontal flight past its own CPA position, cut short where the track would
  leave the altitude box (kept ``dest_margin_m`` inside it), so a level-0 pilot
  flies straight at it and the plan never leaves the box.

Multi-intruder encounters: intruder k (k >= 2) has its own draws and reaches its
CPA with the ownship at ``t_cpa + dt_k``, ``dt_k`` U[-20, 20] s, near the same
point (the ownship's position at that time); the common ``t_cpa`` is raised until
every intruder starts at least 12 nm away. Intruders are not kept apart from each
other. Geometry: the first CPA is at the horizontal origin; x east, y north, z up.

Everything is vectorised over encounters (a rejection round redraws only the
rejected ones) and comes from the caller's generator: the same seed gives
bit-identical arrays.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hasim.dynamics.state import MANNED, AircraftState, FlightPlan, heading_pitch_to_velocity
from hasim.geometry.angles import wrap_pi
from hasim.types import FloatArray
from hasim.units import FPM, FT, KT, NM

__all__ = ["EncounterParams", "EncounterSet", "generate_encounters"]

_TWO_PI = 2.0 * np.pi


@dataclass(frozen=True, slots=True)
class EncounterParams:
    """Distributions of the random encounters (SI units; defaults per DESIGN 8.1).

    Attributes:
        speed_min_mps: lowest airspeed, m/s (150 kt, paper II-B).
        speed_max_mps: highest airspeed, m/s (550 kt).
        p_level: probability that an aircraft flies level (0.6, our choice).
        vrate_max_mps: non-level vertical rates are U[-max, max], m/s (2000 ft/min).
        hmd_max_m: horizontal miss distance U[0, max], m (5 nm: every encounter
            would lose separation without action).
        vmd_max_m: vertical miss distance U[-max, max], m (1000 ft).
        t_cpa_min_s: lower bound of the drawn time to CPA, s (90 s).
        t_cpa_max_s: upper bound of the drawn time to CPA, s (150 s).
        t_cpa_cap_s: encounters needing a longer time to CPA are redrawn, s (240 s).
        min_range_m: least initial horizontal range of every intruder, m (12 nm).
        cpa_alt_min_m: lowest own CPA altitude, m (10000 ft).
        cpa_alt_max_m: highest own CPA altitude, m (35000 ft).
        dest_past_cpa_m: horizontal distance of the destination past the CPA, m (30 nm).
        floor_m: altitude box floor, m (0).
        ceiling_m: altitude box ceiling, m (45000 ft).
        dest_margin_m: destinations stay this far inside the altitude box, m (1000 ft).
        cpa_offset_max_s: CPA time offsets of further intruders U[-max, max], s (20 s).
        max_rounds: rejection rounds before giving up (ValueError).
    """

    speed_min_mps: float = 150.0 * KT
    speed_max_mps: float = 550.0 * KT
    p_level: float = 0.6
    vrate_max_mps: float = 2000.0 * FPM
    hmd_max_m: float = 5.0 * NM
    vmd_max_m: float = 1000.0 * FT
    t_cpa_min_s: float = 90.0
    t_cpa_max_s: float = 150.0
    t_cpa_cap_s: float = 240.0
    min_range_m: float = 12.0 * NM
    cpa_alt_min_m: float = 10000.0 * FT
    cpa_alt_max_m: float = 35000.0 * FT
    dest_past_cpa_m: float = 30.0 * NM
    floor_m: float = 0.0
    ceiling_m: float = 45000.0 * FT
    dest_margin_m: float = 1000.0 * FT
    cpa_offset_max_s: float = 20.0
    max_rounds: int = 100

    def __post_init__(self) -> None:
        if not 0.0 < self.speed_min_mps <= self.speed_max_mps:
            raise ValueError("encounters: need 0 < speed_min <= speed_max")
        if not self.vrate_max_mps < self.speed_min_mps:
            raise ValueError("encounters: vertical rate must stay below the speed")
        if not 0.0 <= self.t_cpa_min_s <= self.t_cpa_max_s <= self.t_cpa_cap_s:
            raise ValueError("encounters: need 0 <= t_cpa_min <= t_cpa_max <= t_cpa_cap")
        if not 0.0 <= self.p_level <= 1.0:
            raise ValueError("encounters: p_level must be in [0, 1]")
        lo, hi = self.floor_m + self.dest_margin_m, self.ceiling_m - self.dest_margin_m
        if not lo <= self.cpa_alt_min_m <= self.cpa_alt_max_m <= hi:
            raise ValueError("encounters: CPA altitudes must lie inside the altitude box")


@dataclass(frozen=True)
class EncounterSet:
    """W = n encounters of N = 1 + K aircraft (slot 0 the ownship), SI units.

    Attributes:
        state: initial state (all manned, level 0, active).
        plan: flight plans (one waypoint each: the destination).
        speed_mps: (W, N) airspeeds.
        vz_mps: (W, N) vertical rates.
        heading_rad: (W, N) headings, (-pi, pi].
        rel_heading_rad: (W, K) intruder heading minus own heading, [0, 2 pi).
        hmd_m: (W, K) horizontal miss distances (>= 0).
        miss_side: (W, K) +1 where the horizontal miss vector (intruder minus own at CPA)
            points 90 deg counter-clockwise (seen from above) from the horizontal
            relative velocity (intruder minus own), -1 clockwise.
        vmd_m: (W, K) vertical miss distances (intruder minus own altitude at CPA).
        t_cpa_s: (W, K) time from the start to each intruder's CPA with the ownship.
        cpa_alt_m: (W,) own altitude at the first CPA.
        initial_range_m: (W, K) horizontal range of each intruder at the start.
        acceptance: share of drawn encounters that were kept (rejection sampling).
    """

    state: AircraftState
    plan: FlightPlan
    speed_mps: FloatArray
    vz_mps: FloatArray
    heading_rad: FloatArray
    rel_heading_rad: FloatArray
    hmd_m: FloatArray
    miss_side: FloatArray
    vmd_m: FloatArray
    t_cpa_s: FloatArray
    cpa_alt_m: FloatArray
    initial_range_m: FloatArray
    acceptance: float


def _draw(m: int, k: int, rng: np.random.Generator, p: EncounterParams) -> dict[str, FloatArray]:
    """Raw draws for m encounters of 1 + k aircraft (fixed order of generator calls)."""
    n = k + 1
    speed = rng.uniform(p.speed_min_mps, p.speed_max_mps, (m, n))
    level = rng.random((m, n)) < p.p_level
    vz = np.where(level, 0.0, rng.uniform(-p.vrate_max_mps, p.vrate_max_mps, (m, n)))
    offset = rng.uniform(-p.cpa_offset_max_s, p.cpa_offset_max_s, (m, k))
    offset[:, 0] = 0.0
    return {
        "speed": speed,
        "vz": vz,
        "psi0": rng.uniform(0.0, _TWO_PI, m),
        "rel": rng.uniform(0.0, _TWO_PI, (m, k)),
        "hmd": rng.uniform(0.0, p.hmd_max_m, (m, k)),
        "side": np.where(rng.random((m, k)) < 0.5, -1.0, 1.0),
        "vmd": rng.uniform(-p.vmd_max_m, p.vmd_max_m, (m, k)),
        "t_draw": rng.uniform(p.t_cpa_min_s, p.t_cpa_max_s, m),
        "offset": offset,
        "alt": rng.uniform(p.cpa_alt_min_m, p.cpa_alt_max_m, m),
    }


def _geometry(d: dict[str, FloatArray], p: EncounterParams) -> dict[str, FloatArray]:
    """Velocities, CPA times and positions of the draws ``d`` (see the module docstring)."""
    psi = np.concatenate([d["psi0"][:, None], d["psi0"][:, None] + d["rel"]], axis=1)
    psi = wrap_pi(psi)
    theta = np.arcsin(d["vz"] / d["speed"])
    vel = heading_pitch_to_velocity(d["speed"], psi, theta)  # (m, n, 3)
    vrel = vel[:, 1:, :2] - vel[:, :1, :2]  # (m, k, 2) intruder minus own, horizontal
    vrel_n = np.hypot(vrel[..., 0], vrel[..., 1])
    ok = np.all(vrel_n > 1e-6, axis=1)
    vrel_safe = np.where(vrel_n > 1e-6, vrel_n, 1.0)
    t_range = np.sqrt(np.maximum(p.min_range_m**2 - d["hmd"] ** 2, 0.0)) / vrel_safe
    t_c = np.maximum(d["t_draw"], np.max(t_range - d["offset"], axis=1))  # (m,)
    t_k = t_c[:, None] + d["offset"]  # (m, k)
    # ownship CPA point at the horizontal origin; own position at each intruder's CPA
    p0c = np.stack([np.zeros_like(t_c), np.zeros_like(t_c), d["alt"]], axis=-1)  # (m, 3)
    own_at_k = p0c[:, None, :] + vel[:, :1, :] * d["offset"][..., None]  # (m, k, 3)
    perp = np.stack([-vrel[..., 1], vrel[..., 0]], axis=-1) / vrel_safe[..., None]
    miss = np.concatenate([(d["side"] * d["hmd"])[..., None] * perp, d["vmd"][..., None]], -1)
    cpa_pos = np.concatenate([p0c[:, None, :], own_at_k + miss], axis=1)  # (m, n, 3)
    t_all = np.concatenate([t_c[:, None], t_k], axis=1)  # (m, n)
    pos0 = cpa_pos - vel * t_all[..., None]
    # destination: dest_past_cpa_m of horizontal flight past the CPA, inside the box
    vh = d["speed"] * np.cos(theta)
    vz = vel[..., 2]
    lo, hi = p.floor_m + p.dest_margin_m, p.ceiling_m - p.dest_margin_m
    up = np.where(vz > 0, (hi - cpa_pos[..., 2]) / np.where(vz > 0, vz, 1.0), np.inf)
    down = np.where(vz < 0, (cpa_pos[..., 2] - lo) / np.where(vz < 0, -vz, 1.0), np.inf)
    tau = np.minimum(p.dest_past_cpa_m / vh, np.minimum(up, down))
    dest = cpa_pos + vel * tau[..., None]
    r0 = pos0[:, 1:, :2] - pos0[:, :1, :2]
    rng0 = np.hypot(r0[..., 0], r0[..., 1])
    z0 = pos0[..., 2]
    ok &= (t_c <= p.t_cpa_cap_s) & np.all((z0 >= p.floor_m) & (z0 <= p.ceiling_m), axis=1)
    ok &= np.all(tau > 0.0, axis=1)
    out = {"psi": psi, "theta": theta, "vel": vel, "pos0": pos0, "dest": dest, "t_k": t_k}
    return out | {"range0": rng0, "ok": ok}


def generate_encounters(
    n: int,
    rng: np.random.Generator,
    params: EncounterParams | None = None,
    n_intruders: int = 1,
) -> EncounterSet:
    """Draw ``n`` random encounters of one ownship and ``n_intruders`` intruders.

    Args:
        n: number of encounters (worlds W).
        rng: the only source of randomness.
        params: distributions (default :class:`EncounterParams`).
        n_intruders: intruders per encounter K (N = 1 + K aircraft per world).

    Returns:
        The batched initial state, plans and per-encounter draws.

    Raises:
        ValueError: bad sizes, or too many rejections (parameters that can rarely
            satisfy the range and time constraints).
    """
    p = EncounterParams() if params is None else params
    if n < 0 or n_intruders < 1:
        raise ValueError("encounters: need n >= 0 and n_intruders >= 1")
    kept: list[dict[str, FloatArray]] = []
    have, drawn, rounds = 0, 0, 0
    while True:  # one round at least, so that n = 0 gives empty arrays of the right shape
        need = n - have
        d = _draw(need, n_intruders, rng, p)
        g = _geometry(d, p)
        sel = g.pop("ok").astype(bool, copy=False)  # the one boolean entry
        kept.append({key: v[sel] for key, v in (d | g).items()})
        have, drawn, rounds = have + int(sel.sum()), drawn + need, rounds + 1
        if have >= n:
            break
        if rounds >= p.max_rounds:
            raise ValueError(f"encounters: only {have} of {n} accepted in {rounds} rounds")
    a = {key: np.concatenate([b[key] for b in kept]) for key in kept[0]}
    return _build(a, n, n_intruders, drawn)


def _build(a: dict[str, FloatArray], n: int, k: int, drawn: int) -> EncounterSet:
    """Engine inputs (engine API, "Initial state construction") from accepted draws."""
    shape = (n, k + 1)
    vel = a["vel"]
    state = AircraftState(
        t=0.0,
        pos=a["pos0"],
        vel=vel,
        speed=a["speed"],
        psi=a["psi"],
        theta=a["theta"],
        psi_cmd=a["psi"].copy(),
        theta_cmd=a["theta"].copy(),
        vel_cmd=vel.copy(),
        kind=np.full(shape, MANNED, np.int8),
        active=np.ones(shape, bool),
        wp_index=np.zeros(shape, np.int64),
        level=np.zeros(shape, np.int8),
    )
    wp = a["dest"][:, :, None, :].copy()
    plan = FlightPlan(start=a["pos0"].copy(), waypoints=wp, n_waypoints=np.ones(shape, np.int64))
    return EncounterSet(
        state=state,
        plan=plan,
        speed_mps=a["speed"],
        vz_mps=vel[..., 2],
        heading_rad=a["psi"],
        rel_heading_rad=a["rel"],
        hmd_m=a["hmd"],
        miss_side=a["side"],
        vmd_m=a["vmd"],
        t_cpa_s=a["t_k"],
        cpa_alt_m=a["alt"],
        initial_range_m=a["range0"],
        acceptance=n / drawn if drawn else 1.0,
    )
