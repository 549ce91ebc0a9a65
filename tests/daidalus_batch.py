"""DaidalusBatch-no_sum.out (DAIDALUS v2.0.4's full output for H1) read as plain data.

Per second and band family (``"hdir"``, ``"hs"``, ``"vs"``): the band pieces
``(lo, hi, region)`` in the printed units (deg, knot, fpm), the resolutions (low, up;
NaN / +-inf as printed), the preferred side, the current region and the recovery
information. Used by tests/test_bands.py and benchmarks/daidalus_agreement.py.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

FAMILIES: dict[str, tuple[str, str, str, str]] = {
    # family: (title, unit, resolution up name, resolution low name)
    "hdir": ("Horizontal Direction", "deg", "right", "left"),
    "hs": ("Horizontal Speed", "knot", "up", "down"),
    "vs": ("Vertical Speed", "fpm", "up", "down"),
}
PRINT_TOL = 1e-5
"""DAIDALUS prints 6 decimals; edges within this count as equal."""


@dataclass(frozen=True)
class GoldBands:
    pieces: list[tuple[float, float, str]]
    low: float
    up: float
    up_preferred: bool
    current: str
    recovery_time_s: float
    nfactor: int


_SPECIAL = {"NaN": float("nan"), "infty": float("inf"), "-infty": float("-inf")}


def _num(x: str) -> float:
    return _SPECIAL[x] if x in _SPECIAL else float(x)


def read_batch(path: Path) -> list[dict[str, GoldBands]]:
    """One dict per printed second (in order), family -> :class:`GoldBands`."""
    blocks = re.split(r"^Time: ", path.read_text(), flags=re.M)[1:]
    out = []
    for bl in blocks:
        per: dict[str, GoldBands] = {}
        for fam, (title, unit, up, low) in FAMILIES.items():
            m = re.search(title + r" Bands:\n((?:  \[.*\n)+)", bl)
            assert m is not None, f"no {title} bands in a block"
            pieces = [
                (float(a), float(b), r)
                for a, b, r in re.findall(
                    r"\[([-\d.]+) \[" + unit + r"\], ([-\d.]+) \[" + unit + r"\]\] (\w+)",
                    m.group(1),
                )
            ]

            def field(name: str, block: str = bl) -> str:
                f = re.search(re.escape(name) + r": (\S+)", block)
                assert f is not None, name
                return f.group(1)

            rec = re.search(
                f"Recovery Information for {title} Bands:\n"
                r"  Time to Recovery: (\S+).*\n.*\n.*\n  Recovery N Factor: (\S+)",
                bl,
            )
            assert rec is not None
            per[fam] = GoldBands(
                pieces,
                _num(field(f"{title} Resolution ({low})")),
                _num(field(f"{title} Resolution ({up})")),
                field(f"Preferred {title}") in ("right", "up"),
                field(f"Region of Current {title}"),
                _num(rec.group(1)),
                int(rec.group(2)),
            )
        out.append(per)
    return out


def same_pieces(ours: list[tuple[float, float, str]], gold: list[tuple[float, float, str]]) -> bool:
    """The same pieces: as many, edges within :data:`PRINT_TOL`, the same regions."""
    return len(ours) == len(gold) and all(
        abs(a - c) < PRINT_TOL and abs(b - d) < PRINT_TOL and r == q
        for (a, b, r), (c, d, q) in zip(ours, gold, strict=True)
    )


def same_value(a: float, b: float, circular: bool = False) -> bool:
    """Equal to the printed precision (NaN = NaN, inf of the same sign; 0 = 360 deg)."""
    if a != a or b != b:
        return a != a and b != b
    if abs(a) == float("inf") or abs(b) == float("inf"):
        return a == b
    d = abs(a - b)
    return d < PRINT_TOL or (circular and abs(d - 360.0) < PRINT_TOL)
