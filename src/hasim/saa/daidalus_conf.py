"""Read a DAIDALUS configuration file (``key = value [unit]``) into alerting parameters.

DAIDALUS (NASA's DO-365 reference implementation) keeps its parameters in text files
such as ``DO_365B_no_SUM.conf``: one ``key = value [unit]`` per line, ``#`` comments.
:func:`parse_daidalus_conf` reads the alerting part into
:class:`~hasim.saa.alerting.AlertingParams`: ``lookahead_time``, ``alerting_m``,
``alerting_n``, ``hysteresis_time``, ``persistence_time``, ``alerters`` and, for the
chosen alerter ``A``, ``A_alert_<k>_region``, ``A_alert_<k>_alerting_time``,
``A_alert_<k>_early_alerting_time``, ``A_alert_<k>_detector`` (``det``) with
``A_load_core_detection_<det>`` (only ``WCV_TAUMOD``) and ``A_<det>_WCV_DTHR``,
``_ZTHR``, ``_TTHR``, ``_TCOA``. :func:`parse_bands_conf` reads the bands part into
:class:`~hasim.saa.bands.BandsParams` (steps, turn rate and accelerations, limits,
recovery, collision-avoidance bands, NMAC, persistence; :data:`BANDS_KEYS`). Sensor
uncertainty keys are not read. The file is parsed as text (no code runs); a malformed
line or a missing key is a one-line :class:`~hasim.io.UserError` that names it.
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import cast

from hasim.geometry.wellclear import WellClearVolume
from hasim.io import UserError
from hasim.saa.alerting import Alerter, AlertingParams, AlertLevel, Region
from hasim.saa.bands import BandsParams
from hasim.units import FPM, FT, G0, KT, NM

__all__ = [
    "BANDS_KEYS",
    "load_bands_conf",
    "load_daidalus_conf",
    "parse_bands_conf",
    "parse_daidalus_conf",
]

_LINE = re.compile(r"^\s*([A-Za-z0-9_]+)\s*=\s*([^\[\]#]*?)\s*(?:\[([^\]]*)\])?\s*$")
_UNITS: dict[str, float] = {
    "": 1.0, "unitless": 1.0, "s": 1.0, "m": 1.0, "nmi": NM, "NM": NM, "ft": FT,
    "knot": KT, "kn": KT, "fpm": FPM, "m/s": 1.0, "deg": math.pi / 180.0, "rad": 1.0,
    "km": 1000.0, "min": 60.0, "G": G0, "m/s^2": 1.0, "deg/s": math.pi / 180.0,
}  # fmt: skip
_REGIONS = ("NONE", "FAR", "MID", "NEAR")


def _entries(text: str, source: str) -> dict[str, tuple[str, str, int]]:
    out: dict[str, tuple[str, str, int]] = {}
    for no, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        m = _LINE.match(line)
        if m is None:
            raise UserError(f"{source}:{no}: not a 'key = value [unit]' line: {line[:60]!r}")
        out[m.group(1)] = (m.group(2).strip(), (m.group(3) or "").strip(), no)
    return out


class _Conf:
    def __init__(self, text: str, source: str) -> None:
        self.source = source
        self.e = _entries(text, source)

    def text(self, key: str) -> str:
        if key not in self.e:
            raise UserError(f"{self.source}: missing key {key}")
        return self.e[key][0]

    def flag(self, key: str) -> bool:
        value = self.text(key).lower()
        if value not in ("true", "false"):
            raise UserError(f"{self.source}:{self.e[key][2]}: {key}: not true or false: {value!r}")
        return value == "true"

    def number(self, key: str, integer: bool = False) -> float:
        value, unit, no = self.e.get(key, ("", "", 0))
        if key not in self.e:
            raise UserError(f"{self.source}: missing key {key}")
        if unit not in _UNITS:
            raise UserError(f"{self.source}:{no}: {key}: unknown unit [{unit}]")
        try:
            x = int(value) if integer else float(value)
        except ValueError:
            raise UserError(f"{self.source}:{no}: {key}: not a number: {value!r}") from None
        if not math.isfinite(x):
            raise UserError(f"{self.source}:{no}: {key}: not a finite number: {value!r}")
        return x * _UNITS[unit]


def _level(c: _Conf, alerter: str, k: int) -> AlertLevel:
    pre = f"{alerter}_alert_{k}"
    region = c.text(f"{pre}_region").upper()
    if region not in _REGIONS:
        raise UserError(f"{c.source}: {pre}_region: {region!r} is not one of {_REGIONS}")
    det = c.text(f"{pre}_detector")
    core = c.text(f"{alerter}_load_core_detection_{det}")
    if not core.endswith("WCV_TAUMOD"):
        raise UserError(
            f"{c.source}: {alerter}_load_core_detection_{det}: only WCV_TAUMOD is supported, "
            f"got {core}"
        )
    d = f"{alerter}_{det}_WCV"
    try:
        volume = WellClearVolume(
            c.number(f"{d}_DTHR"), c.number(f"{d}_ZTHR"), c.number(f"{d}_TTHR"),
            c.number(f"{d}_TCOA"),
        )  # fmt: skip
        return AlertLevel(
            volume,
            c.number(f"{pre}_alerting_time"),
            c.number(f"{pre}_early_alerting_time"),
            cast(Region, region),
        )
    except ValueError as exc:
        raise UserError(f"{c.source}: {pre}: {exc}") from None


def parse_daidalus_conf(
    text: str, alerter: str | int = 1, source: str = "<conf>"
) -> AlertingParams:
    """The alerting parameters of ``alerter`` (a name of ``alerters``, or its 1-based index).

    Raises:
        UserError: malformed line, missing key, unknown unit or alerter, a detector other
            than WCV_TAUMOD, or values out of range (one line, naming the key).
    """
    c = _Conf(text, source)
    names = [a.strip() for a in c.text("alerters").split(",") if a.strip()]
    if isinstance(alerter, int):
        if not 1 <= alerter <= len(names):
            raise UserError(f"{source}: alerter {alerter}: the file has {len(names)} alerters")
        name = names[alerter - 1]
    elif alerter in names:
        name = alerter
    else:
        raise UserError(f"{source}: unknown alerter {alerter!r}; alerters: {', '.join(names)}")
    levels = []
    k = 1
    while f"{name}_alert_{k}_region" in c.e:
        levels.append(_level(c, name, k))
        k += 1
    if not levels:
        raise UserError(f"{source}: alerter {name} has no alert levels ({name}_alert_1_...)")
    try:
        return AlertingParams(
            Alerter(name, tuple(levels)),
            lookahead_s=c.number("lookahead_time"),
            m=int(c.number("alerting_m", integer=True)),
            n=int(c.number("alerting_n", integer=True)),
            hysteresis_time_s=c.number("hysteresis_time"),
            persistence_time_s=c.number("persistence_time"),
        )
    except ValueError as exc:
        raise UserError(f"{source}: {exc}") from None


BANDS_KEYS: dict[str, str] = {
    "step_hdir": "step_hdir_rad", "step_hs": "step_hs_mps", "step_vs": "step_vs_mps",
    "turn_rate": "turn_rate_rps", "horizontal_accel": "horizontal_accel_mps2",
    "vertical_accel": "vertical_accel_mps2", "left_hdir": "left_hdir_rad",
    "right_hdir": "right_hdir_rad", "min_hs": "min_hs_mps", "max_hs": "max_hs_mps",
    "min_vs": "min_vs_mps", "max_vs": "max_vs_mps",
    "min_horizontal_recovery": "min_horizontal_recovery_m",
    "min_vertical_recovery": "min_vertical_recovery_m", "ca_factor": "ca_factor",
    "horizontal_nmac": "horizontal_nmac_m", "vertical_nmac": "vertical_nmac_m",
    "recovery_stability_time": "recovery_stability_time_s",
    "persistence_preferred_hdir": "persistence_preferred_hdir_rad",
    "persistence_preferred_hs": "persistence_preferred_hs_mps",
    "persistence_preferred_vs": "persistence_preferred_vs_mps",
}  # fmt: skip
"""The configuration's numeric bands keys and the :class:`BandsParams` field of each;
besides them ``ca_bands``, ``bands_persistence``, ``corrective_region`` and the
``recovery_hdir``/``_hs``/``_vs`` flags (one value for the three families)."""


def parse_bands_conf(text: str, source: str = "<conf>") -> BandsParams:
    """The bands parameters of a DAIDALUS configuration (module doc).

    Raises:
        UserError: a malformed line, a missing key, an unknown unit, recovery flags that
            differ between the families, or values out of range (one line).
    """
    c = _Conf(text, source)
    values: dict[str, float | bool | str] = {f: c.number(k) for k, f in BANDS_KEYS.items()}
    rec = {c.flag(f"recovery_{f}") for f in ("hdir", "hs", "vs")}
    if len(rec) > 1:
        raise UserError(f"{source}: recovery_hdir, _hs, _vs: hasim takes one value for all three")
    values["recovery"] = rec.pop()
    values["ca_bands"] = c.flag("ca_bands")
    values["bands_persistence"] = c.flag("bands_persistence")
    region = c.text("corrective_region").upper()
    if region not in ("FAR", "MID", "NEAR"):
        raise UserError(f"{source}: corrective_region: {region!r} is not FAR, MID or NEAR")
    values["corrective_region"] = region
    try:
        return BandsParams(**values)  # type: ignore[arg-type]
    except ValueError as exc:
        raise UserError(f"{source}: {exc}") from None


def _read(path: str | Path) -> tuple[str, str]:
    p = Path(path)
    try:
        if p.stat().st_size > 1 << 20:
            raise UserError(f"{p}: larger than 1 MiB: not a DAIDALUS configuration")
        return p.read_text(encoding="utf-8"), str(p)
    except FileNotFoundError:
        raise UserError(f"{p}: file not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise UserError(f"{p}: cannot read as UTF-8 text ({exc})") from None


def load_daidalus_conf(path: str | Path, alerter: str | int = 1) -> AlertingParams:
    """:func:`parse_daidalus_conf` of a file (at most 1 MiB of UTF-8 text)."""
    text, src = _read(path)
    return parse_daidalus_conf(text, alerter, src)


def load_bands_conf(path: str | Path) -> BandsParams:
    """:func:`parse_bands_conf` of a file (at most 1 MiB of UTF-8 text)."""
    text, src = _read(path)
    return parse_bands_conf(text, src)
