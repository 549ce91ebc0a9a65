"""BlueSky ``.scn`` scenarios: import into a hasim scenario and export any scenario (DESIGN 8.3).

A ``.scn`` line is ``[HH:MM:SS.hh>]COMMAND arg, arg ...``; arguments are separated
by commas and/or blanks, ``,,`` is an empty argument (as BlueSky's ``cmdsplit``).
Blank lines and ``#`` comments are skipped.

Import reads ``CRE acid, type, lat, lon, hdg, alt, spd``: lat/lon in decimal degrees,
true heading in degrees, altitude in ft or ``FLxxx``, speed a CAS in knots or a Mach
number (``M0.78``, ``M78``, or a plain number in (0.1, 1), BlueSky's rule), converted
to true airspeed in the ISA at the CRE altitude (:func:`~hasim.scenarios.traffic.cas_to_tas`).
Also used: ``ADDWPT acid, lat, lon[, alt, ...]`` (UAS waypoints; for a manned aircraft
the last one is its destination), ``DEST acid, lat, lon``, ``ALT acid, alt, vspd`` and
``VS acid, vspd`` (initial vertical rate, when given at the aircraft's creation time;
a manned aircraft with an ``ALT`` target levels off there, ``level_off_ft``, and its
destination is at that level unless an ``ADDWPT`` gives one).
Types ``GLHK`` (ICAO designator of the RQ-4 Global Hawk), ``RQ4``, ``RQ4A``, ``RQ4B``
are UAS; every other type is manned. Every other command is ignored and counted.
Clipping and exclusion follow the OpenSky importer (:func:`~hasim.scenarios.opensky.
clip_envelope`); a malformed line is a :class:`~hasim.io.UserError` with its line number.

Export writes, per aircraft, ``CRE`` (lat/lon 1e-8 deg, true heading 1e-6 deg,
altitude ``FLxxx`` when a whole flight level else ft to 0.001, CAS from the TAS to
1e-4 kt), ``ADDWPT`` for every UAS waypoint and the manned destination (alt to
0.001 ft), and ``ALT acid, target, vspd`` (1e-3 ft/min) when the vertical rate is
not 0 (the target: ``level_off_ft``, else the first waypoint's altitude), plus a
``# hasim: frame LAT0 LON0 box WIDTH LENGTH`` comment that the importer reads back.
Lost: the ``[sim]``, ``[separation]``, ``[saa]`` and ``[dynamics]`` tables, the pilots
and the floor/ceiling (BlueSky has none of them), and aircraft types (written as
``A320`` and ``GLHK``).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from hasim.geometry.frames import latlon_to_local, local_to_latlon
from hasim.io import UserError
from hasim.scenarios.importing import (
    MAX_VERTICAL_RATE_FPM,
    ImportReport,
    circular_centre,
    clip_envelope,
    clip_report,
    imported_scenario,
    note_initial_los,
)
from hasim.scenarios.limits import MAX_BOX_KM, ascii_float, check_id
from hasim.scenarios.schema import DynamicsConfig, ScenarioConfig
from hasim.scenarios.traffic import (
    beyond_box_targets,
    cas_to_tas,
    grid_heading_from_true,
    mach_to_tas,
    tas_to_cas,
    true_heading_from_grid,
)
from hasim.units import FPM, FT, KM, KT, NM, m_to_ft, mps_to_fpm, mps_to_kt

__all__ = [
    "BLUESKY_DEFAULT_VS_FPM",
    "UAS_TYPES",
    "ParsedScn",
    "export_scn",
    "import_scn",
    "parse_scn",
]

UAS_TYPES = frozenset({"GLHK", "RQ4", "RQ4A", "RQ4B"})
"""Aircraft types imported as UAS (GLHK: ICAO Doc 8643 designator of the RQ-4)."""
_TIME = re.compile(r"^(?:([0-9]{1,6}):)?(?:([0-9]{1,6}):)?([0-9]{1,9}(?:\.[0-9]{0,9})?)\s*>(.*)$")
_META = re.compile(r"^#\s*hasim:\s*frame\s+(\S+)\s+(\S+)\s+box\s+(\S+)\s+(\S+)\s*$")
BLUESKY_DEFAULT_VS_FPM = 1500.0
"""The rate BlueSky 1.1.1 flies an ``ALT`` without a rate and without a stored ``VS``
towards the target (measured: ``benchmarks/bluesky_scn_semantics.py``)."""
_ALT_FT = (-2000.0, 65000.0)  # sanity (ISA model <= 20 km); box clipping comes later
_CAS_KT = (0.0, 1000.0)
_CRE = ("acid", "type", "lat", "lon", "hdg", "alt", "spd")


@dataclass
class _Ac:
    """One CRE'd aircraft and what later lines said about it (SI, deg)."""

    ident: str
    actype: str
    lat: float
    lon: float
    hdg: float
    alt: float
    tas: float
    line: int
    t: float
    wps: list[tuple[float, float, float | None]] = field(default_factory=list)
    dest: tuple[float, float] | None = None
    vz: float | None = None
    vs_stored: float | None = None  # a VS command: the rate of the next ALT (BlueSky)
    alt_target: float | None = None  # an ALT command's target, m: levels off there


@dataclass
class ParsedScn:
    """The aircraft of a .scn file, the ignored commands and the ``# hasim:`` frame/box."""

    aircraft: dict[str, _Ac]
    ignored: dict[str, int]
    meta: tuple[float, float, float, float] | None


def _split(cmd: str) -> list[str]:
    while ",," in cmd:
        cmd = cmd.replace(",,", ",@,")
    return ["" if a == "@" else a for a in cmd.replace(",", " ").split()]


class _Line:
    """Number parsing with ``<file>: line N: <cmd> <field>: <problem>`` errors."""

    def __init__(self, src: str, n: int, cmd: str) -> None:
        self.src, self.n, self.cmd = src, n, cmd

    def fail(self, what: str, problem: str) -> UserError:
        return UserError(f"{self.src}: line {self.n}: {self.cmd} {what}: {problem}")

    def num(self, tok: str, what: str, lo: float, hi: float) -> float:
        if tok == "":
            raise self.fail(what, "missing")
        try:
            v = ascii_float(tok)
        except ValueError:
            raise self.fail(what, f"{tok[:40]!r} is not a number") from None
        if not lo <= v <= hi:  # also rejects NaN and infinity
            raise self.fail(what, f"{tok[:40]} is outside [{lo:g}, {hi:g}]")
        return v

    def box(self, tok: str, what: str) -> float:
        """A box side of the ``# hasim:`` comment, km: a number, or ``inf`` (unbounded)."""
        return math.inf if tok == "inf" else self.num(tok, what, 1.0, MAX_BOX_KM)

    def alt(self, tok: str) -> float:
        """Altitude in m from ``FLxxx`` or feet."""
        if tok.upper().startswith("FL"):
            digits = tok[2:]
            if not (digits.isascii() and digits.isdigit() and len(digits) <= 4):
                raise self.fail("alt", f"{tok[:40]!r} is not a flight level")
            ft = 100.0 * int(digits)
            if not _ALT_FT[0] <= ft <= _ALT_FT[1]:
                raise self.fail("alt", f"{tok} is outside [{_ALT_FT[0]:g}, {_ALT_FT[1]:g}] ft")
            return ft * FT
        return self.num(tok, "alt", *_ALT_FT) * FT

    def tas(self, tok: str, h_m: float) -> float:
        """True airspeed (m/s) from a CAS in kt or a Mach number, ISA at h_m."""
        t = tok.upper()
        if t.startswith("M"):
            rest = t[1:]
            mach = self.num(rest if rest.startswith(("0.", ".")) else "." + rest, "spd", 0.0, 0.99)
            return float(mach_to_tas(mach, h_m))
        v = self.num(tok, "spd", *_CAS_KT)
        if 0.1 < v < 1.0:
            return float(mach_to_tas(v, h_m))
        return float(cas_to_tas(v * KT, h_m))


def parse_scn(text: str, src: str = "<scn>", until_s: float | None = None) -> ParsedScn:
    """Parse ``.scn`` text (see the module docstring).

    Raises:
        UserError: a malformed line (bad or huge number, missing field, unknown aircraft).
    """
    acs: dict[str, _Ac] = {}
    ignored: dict[str, int] = {}
    meta = None
    for n, raw in enumerate(text.splitlines(), start=1):  # file parsing, once per import
        line = raw.strip()
        if not line:
            continue
        if line.startswith("#"):
            if m := _META.match(line):
                lc = _Line(src, n, "# hasim:")
                meta = (
                    lc.num(m[1], "frame lat", -89.999, 89.999),
                    lc.num(m[2], "frame lon", -180.0, 180.0),
                    lc.box(m[3], "box width"),
                    lc.box(m[4], "box length"),
                )
            continue
        t = 0.0
        if m := _TIME.match(line):
            t = 3600.0 * float(m[1] or 0) + 60.0 * float(m[2] or 0) + float(m[3])
            line = m[4]
        args = _split(line)
        if not args:
            continue
        cmd = args[0].upper()
        lc = _Line(src, n, cmd)
        if cmd in ("CRE", "CREATE"):
            if len(args) != 8:
                raise lc.fail("", f"needs {', '.join(_CRE)} ({len(args) - 1} given)")
            key = args[1].upper()  # BlueSky upper-cases ids (case-insensitive)
            ident = key
            if not ident:
                raise lc.fail("acid", "missing")
            try:
                check_id(ident)
            except ValueError as exc:
                raise lc.fail("acid", str(exc)) from None
            if key in acs:
                raise lc.fail("acid", f"{ident} is created twice (also line {acs[key].line})")
            lat = lc.num(args[3], "lat", -90.0, 90.0)
            lon = lc.num(args[4], "lon", -180.0, 180.0)
            h = args[5]
            hdg = lc.num(h[:-1] if h[-1:] in ("t", "T") else h, "hdg", -360.0, 720.0)
            alt = lc.alt(args[6])
            if until_s is not None and t > until_s:
                ignored["CRE after --until-s"] = ignored.get("CRE after --until-s", 0) + 1
                continue
            acs[key] = _Ac(
                ident, args[2].upper(), lat, lon, hdg % 360.0, alt, lc.tas(args[7], alt), n, t
            )
            continue
        if cmd in ("ADDWPT", "DEST", "ALT", "VS"):
            ac = acs.get(args[1].upper()) if len(args) > 1 else None
            if ac is None:
                raise lc.fail(
                    "acid", f"unknown aircraft {args[1] if len(args) > 1 else '(missing)'}"
                )
            if cmd in ("ALT", "VS") and t != ac.t:
                key = f"{cmd} after creation"
                ignored[key] = ignored.get(key, 0) + 1
                continue
            if cmd == "VS":  # stored for the next ALT; alone it does not move the aircraft
                ac.vs_stored = lc.num(args[2] if len(args) > 2 else "", "vspd", -20000, 20000)
                ac.vs_stored *= FPM
            elif cmd == "ALT":
                target = lc.alt(args[2] if len(args) > 2 else "")
                ac.alt_target = target
                if len(args) > 3 and args[3]:
                    vs = abs(lc.num(args[3], "vspd", -20000, 20000)) * FPM
                elif ac.vs_stored is not None and ac.vs_stored * (target - ac.alt) > 0:
                    vs = abs(ac.vs_stored)  # a stored VS towards the target
                else:
                    vs = BLUESKY_DEFAULT_VS_FPM * FPM
                ac.vz = math.copysign(vs, target - ac.alt) if target != ac.alt else 0.0
            else:
                try:
                    float(args[2] if len(args) > 2 else "")
                except ValueError:
                    key = f"{cmd} to a named point"
                    ignored[key] = ignored.get(key, 0) + 1
                    continue
                lat = lc.num(args[2], "lat", -90.0, 90.0)
                lon = lc.num(args[3] if len(args) > 3 else "", "lon", -180.0, 180.0)
                if cmd == "DEST":
                    ac.dest = (lat, lon)
                else:
                    has_alt = len(args) > 4 and args[4] != ""
                    ac.wps.append((lat, lon, lc.alt(args[4]) if has_alt else None))
            continue
        ignored[cmd] = ignored.get(cmd, 0) + 1
    alone = sum(1 for a in acs.values() if a.vs_stored is not None and a.alt_target is None)
    if alone:
        ignored["VS without ALT (a stored rate, not flown, as in BlueSky)"] = alone
    return ParsedScn(acs, ignored, meta)


def import_scn(
    path: str | Path,
    *,
    centre_deg: tuple[float, float] | None = None,
    box_km: tuple[float, float] | None = None,
    until_s: float | None = None,
    destination_beyond_nm: float = 50.0,
    duration_s: float = 3600.0,
    pilot: str = "level0",
    name: str | None = None,
) -> tuple[ScenarioConfig, ImportReport]:
    """A scenario of the aircraft a BlueSky ``.scn`` file creates (module docstring).

    Frame and box: ``centre_deg``/``box_km``, else the file's ``# hasim:`` comment,
    else the circular mean of the CRE positions and 600 km x 300 km.

    Raises:
        UserError: unreadable or malformed file, or no aircraft to import.
    """
    src = str(path)
    try:
        text = Path(path).read_bytes().decode("utf-8-sig")
    except FileNotFoundError:
        raise UserError(f"{src}: file not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise UserError(f"{src}: cannot read as UTF-8 text ({exc})") from None
    parsed = parse_scn(text, src, until_s)
    acs = list(parsed.aircraft.values())
    if not acs:
        raise UserError(f"{src}: no CRE line (no aircraft to import)")
    rep = ImportReport(source=src, fmt="scn", aircraft_in_source=[a.ident for a in acs])
    for cmd, count in parsed.ignored.items():
        rep.rows[f"ignored command {cmd}"] = count
    if later := [a.ident for a in acs if a.t > 0]:
        rep.notes.append(f"{len(later)} aircraft created after t = 0 start at t = 0 here")
    lat = np.array([a.lat for a in acs])
    lon = np.array([a.lon for a in acs])
    meta = parsed.meta
    c = centre_deg or (meta[:2] if meta else circular_centre(lat, lon))
    width, length = box_km or (meta[2:] if meta else (600.0, 300.0))
    rep.centre_lat_deg, rep.centre_lon_deg = float(c[0]), float(c[1])
    x, y = latlon_to_local(lat, lon, c[0], c[1])
    hx, hy = 0.5 * width * KM, 0.5 * length * KM
    inside = (np.abs(x) <= hx) & (np.abs(y) <= hy)
    for o in np.flatnonzero(~inside):
        rep.exclude("outside the box", acs[o].ident, f"x {x[o] / KM:.1f} km, y {y[o] / KM:.1f} km")
    keep = np.flatnonzero(inside)
    if keep.size == 0:
        raise UserError(f"{src}: every aircraft is outside the {width:g} x {length:g} km box")
    acs, lat, lon, x, y = [acs[k] for k in keep], lat[keep], lon[keep], x[keep], y[keep]
    ids = [a.ident for a in acs]
    uas = np.array([a.actype in UAS_TYPES for a in acs])
    dyn = DynamicsConfig()
    alt = np.array([a.alt for a in acs])
    tas = np.array([a.tas for a in acs])
    vz = np.array([a.vz or 0.0 for a in acs])
    m, u = np.flatnonzero(~uas), np.flatnonzero(uas)
    alt[m], tas[m], vz[m] = clip_envelope(
        [ids[k] for k in m], alt[m], tas[m], vz[m], dyn, MAX_VERTICAL_RATE_FPM, rep
    )
    uid = [ids[k] for k in u]
    alt[u] = clip_report(
        uid, alt[u], 0.0, 45000.0 * FT, rep, "UAS altitude to [0, 45000] ft", m_to_ft
    )
    tas[u] = clip_report(
        uid, tas[u], dyn.uas_min_speed_kt * KT, dyn.uas_max_speed_kt * KT, rep,
        f"UAS speed to [{dyn.uas_min_speed_kt:g}, {dyn.uas_max_speed_kt:g}] kt", mps_to_kt,
    )  # fmt: skip
    vz[u] = clip_report(
        uid, vz[u], -dyn.uas_max_descent_fpm * FPM, dyn.uas_max_climb_fpm * FPM, rep,
        "UAS vertical rate to the UAS climb/descent limits", mps_to_fpm,
    )  # fmt: skip
    psi = grid_heading_from_true(lat, lon, np.array([a.hdg for a in acs]), c[0], c[1])
    ahead = beyond_box_targets(
        np.column_stack([x, y]), alt, psi, vz, tas, (hx, hy),
        destination_beyond_nm * NM, (0.0, 45000.0 * FT),
    )  # fmt: skip
    out: list[dict[str, Any]] = []
    for k, a in enumerate(acs):  # assembling config entries
        entry: dict[str, Any] = {
            "id": a.ident,
            "kind": "uas" if uas[k] else "manned",
            "lat_deg": a.lat,
            "lon_deg": a.lon,
            "alt_ft": float(m_to_ft(alt[k])),
            "heading_deg": float(np.mod(math.degrees(psi[k]), 360.0)),
            "speed_kt": float(mps_to_kt(tas[k])),
            "vertical_rate_fpm": float(mps_to_fpm(vz[k])),
        }
        pts = [_pt(w, alt[k], rep, a.ident) for w in a.wps]
        if uas[k]:
            if not pts:
                rep.filled.setdefault(
                    "UAS without ADDWPT: one waypoint on the box edge ahead", []
                ).append(a.ident)
                past = (
                    0.0 if math.isfinite(hx) and math.isfinite(hy) else destination_beyond_nm * NM
                )
                edge = beyond_box_targets(
                    np.array([[x[k], y[k]]]), alt[k : k + 1], psi[k : k + 1], vz[k : k + 1],
                    tas[k : k + 1], (hx, hy), past, (0.0, 45000.0 * FT),
                )[0]  # fmt: skip
                pts = [{"x_nm": edge[0] / NM, "y_nm": edge[1] / NM, "alt_ft": edge[2] / FT}]
            entry["waypoints"] = pts
        else:
            if len(pts) > 1:
                rep.rows["manned ADDWPT before the last (dropped)"] = (
                    rep.rows.get("manned ADDWPT before the last (dropped)", 0) + len(pts) - 1
                )
            if pts:
                entry["destination"] = pts[-1]
            elif a.dest is not None:
                entry["destination"] = {
                    "lat_deg": a.dest[0],
                    "lon_deg": a.dest[1],
                    "alt_ft": entry["alt_ft"],
                }
            else:
                d = ahead[k]
                entry["destination"] = {"x_nm": d[0] / NM, "y_nm": d[1] / NM, "alt_ft": d[2] / FT}
            entry["pilot"] = pilot
            target = a.alt_target
            if target is not None and (target - alt[k]) * vz[k] > 0:  # ALT: level off there
                entry["level_off_ft"] = float(m_to_ft(target))
                if not pts:  # the plan's destination at the cleared level
                    entry["destination"]["alt_ft"] = entry["level_off_ft"]
        out.append(entry)
    rep.imported = ids
    note_initial_los(ids, np.column_stack([x, y, alt]), rep)
    return imported_scenario(
        name or f"scn_{Path(src).stem}",
        rep,
        out,
        width if math.isfinite(width) else None,
        length if math.isfinite(length) else None,
        duration_s,
    ), rep


def _pt(
    w: tuple[float, float, float | None], alt_m: float, rep: ImportReport, ident: str
) -> dict[str, float]:
    """A waypoint entry; a missing altitude is the aircraft's, one outside the box is clipped."""
    a = alt_m if w[2] is None else w[2]
    ac = float(np.clip(a, 0.0, 45000.0 * FT))
    if abs(ac - a) > 1e-9 * max(abs(a), 1.0):
        rep.clipped.setdefault("waypoint altitude to [0, 45000] ft", {})[ident] = float(m_to_ft(a))
    return {"lat_deg": w[0], "lon_deg": w[1], "alt_ft": float(m_to_ft(ac))}


def _alt_text(alt_ft: float) -> str:
    fl = alt_ft / 100.0
    if abs(fl - round(fl)) < 1e-9 and 0 <= round(fl) <= 999:
        return f"FL{round(fl):03d}"
    return f"{alt_ft:.3f}"


def export_scn(cfg: ScenarioConfig, centre_deg: tuple[float, float] | None = None) -> str:
    """The scenario as BlueSky ``.scn`` text (what is written and lost: module docstring).

    Positions are converted with the scenario's ``[frame]`` (else ``centre_deg``, else
    (0, 0)); the state is the one :func:`~hasim.scenarios.build.build_scenario` builds.
    Ids and the name are written verbatim, so they are checked again here (a config
    made without validation, ``model_construct``, cannot smuggle a command in).

    Raises:
        UserError: an id outside the id grammar, or a name with a control character.
    """
    from hasim.scenarios.build import build_scenario

    for k, ac in enumerate(cfg.aircraft):
        try:
            check_id(ac.id)
        except ValueError as exc:
            raise UserError(f"aircraft[{k}].id: {exc} (refused in .scn)") from None
    if cfg.name is not None and any(ord(c) < 0x20 or ord(c) == 0x7F for c in cfg.name):
        raise UserError(f"name {cfg.name[:40]!r}: a control character (refused in .scn)")

    built = build_scenario(cfg)
    st, plan = built.state, built.plan
    if cfg.frame is not None:
        lat0, lon0 = cfg.frame.lat0_deg, cfg.frame.lon0_deg
    else:
        lat0, lon0 = centre_deg or (0.0, 0.0)
    n = len(cfg.aircraft)
    pos, psi, speed, vz = st.pos[0, :n], st.psi[0, :n], st.speed[0, :n], st.vel[0, :n, 2]
    lat, lon = local_to_latlon(pos[:, 0], pos[:, 1], lat0, lon0)
    hdg = true_heading_from_grid(pos[:, :2], psi, lat0, lon0)
    cas = mps_to_kt(tas_to_cas(speed, pos[:, 2]))
    box = cfg.box
    width = box.width_km if box.width_km is not None else math.inf
    length = box.length_km if box.length_km is not None else math.inf
    lines = [
        f"# hasim export of scenario {cfg.name}: {n} aircraft",
        "# lost in .scn: [sim] [separation] [saa] [dynamics], pilots, floor/ceiling, types",
        f"# hasim: frame {lat0!r} {lon0!r} box {width!r} {length!r}",
    ]
    t0 = "00:00:00.00>"
    for i, ac in enumerate(cfg.aircraft):
        actype = "GLHK" if ac.kind == "uas" else "A320"
        alt_ft = float(m_to_ft(pos[i, 2]))
        lines.append(
            f"{t0}CRE {ac.id},{actype},{lat[i]:.8f},{lon[i]:.8f},{hdg[i]:.6f},"
            f"{_alt_text(alt_ft)},{cas[i]:.4f}"
        )
        wps = plan.waypoints[0, i, : plan.n_waypoints[0, i]]
        wlat, wlon = local_to_latlon(wps[:, 0], wps[:, 1], lat0, lon0)
        for k in range(len(wps)):
            lines.append(f"{t0}ADDWPT {ac.id},{wlat[k]:.8f},{wlon[k]:.8f},{m_to_ft(wps[k, 2]):.3f}")
        if vz[i] != 0.0:
            target = ac.level_off_ft if ac.level_off_ft is not None else float(m_to_ft(wps[0, 2]))
            if (target - alt_ft) * vz[i] <= 0:
                target = box.ceiling_ft if vz[i] > 0 else box.floor_ft
            lines.append(f"{t0}ALT {ac.id},{target:.3f},{mps_to_fpm(vz[i]):.3f}")
    return "\n".join(lines) + "\n"
