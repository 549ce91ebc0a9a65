"""DAA bands resolutions: the nearest clear value each side and the preferred side.

When the ownship's current value lies in a band at least as severe as the corrective
region, the *resolution* on each side is the nearest edge of a piece outside the
contiguous such bands (direction: within half a circle); the preferred side is the
nearer one. DAIDALUS v2 (``BandsHysteresis.bandsHysteresis``, read as reference, not
copied) holds both over time: a resolution is kept while it is still reachable through
resolution pieces and either the persistence time since the preferred side was chosen
has not passed, the recovery factor grew, or the new one is within ``delta`` (the
configuration's ``persistence_preferred_*``: 15 deg, 100 kt, 250 fpm) of it; the
preferred side is kept likewise and changes only when the other side is more than
``delta`` nearer.
"""

from __future__ import annotations

import numpy as np

from hasim.saa.bands import ALMOST, TWO_PI
from hasim.saa.bands_regions import ORDER, Coloring

__all__ = ["ResolutionHysteresis", "nearer_is_up", "piece_at", "resolutions"]


def _conflict_order(order: int) -> float:
    if order < 0:
        return np.inf
    return 0.0 if order in (ORDER["NONE"], ORDER["RECOVERY"]) else float(order)


def piece_at(col: Coloring, x: float, circular: bool) -> int:
    """Index of the piece holding value ``x``; on an edge between two pieces, the less
    severe one (DAIDALUS ``BandsRange.index_of``)."""
    if circular:
        x = x % TWO_PI
    near = [i for i, (a, b, _) in enumerate(col) if a - ALMOST <= x <= b + ALMOST]
    if circular and (x < ALMOST or x > TWO_PI - ALMOST):
        near = sorted({0, len(col) - 1})
    if not near:
        return 0 if x < col[0][0] else len(col) - 1
    return min(near, key=lambda i: (_conflict_order(col[i][2]), i))


def _red(col: Coloring, corrective: int) -> list[bool]:
    return [ORDER["FAR"] <= o <= ORDER["NEAR"] and o >= corrective for _, _, o in col]


def _mod(x: float, circular: bool) -> float:
    return x % TWO_PI if circular else x


def _left_of(a: float, b: float, circular: bool) -> bool:
    """``a`` is to the left of (below) ``b``: within half a circle for directions."""
    if abs(a - b) < ALMOST:
        return True
    return (b - a) % TWO_PI < np.pi - ALMOST if circular else a < b - ALMOST


def resolutions(
    col: Coloring, val: float, circular: bool, corrective: int
) -> tuple[float, float, int, int]:
    """Raw (low, up) resolutions about ``val`` and the indices of their pieces: NaN, NaN
    when ``val`` is not in a band at least ``corrective`` severe; -inf / +inf (index -1)
    when there is none on that side; direction values modulo 2 pi."""
    i = piece_at(col, val, circular)
    red = _red(col, corrective)
    if not red[i]:
        return float("nan"), float("nan"), i, i
    found = []
    for step in (-1, 1):
        j, edge, at = i, float(step * np.inf), -1
        for _ in range(len(col)):
            a, b, _o = col[j]
            if circular and not (_left_of(a, val, True) if step < 0 else _left_of(val, b, True)):
                break
            j += step
            if not 0 <= j < len(col):
                if not circular:
                    break
                j %= len(col)
            if j == i:
                break
            if not red[j]:
                edge, at = _mod(col[j][1] if step < 0 else col[j][0], circular), j
                break
        found.append((edge, at))
    (low, il), (up, iu) = found
    return low, up, il, iu


def nearer_is_up(low: float, up: float, val: float, circular: bool) -> bool | None:
    """Whether the up resolution is the nearer one (ties: up); None when neither exists."""
    if not np.isfinite(low) and not np.isfinite(up):
        return None
    if not np.isfinite(low) or not np.isfinite(up):
        return bool(np.isfinite(up))
    return bool(_mod(up - val, circular) <= _mod(val - low, circular) + ALMOST)


class ResolutionHysteresis:
    """The resolutions and preferred side of one family over time (module doc)."""

    def __init__(self, hysteresis_s: float, persistence_s: float, delta: float) -> None:
        self.hyst, self.pers, self.delta = hysteresis_s, persistence_s, delta
        self.reset()

    def reset(self) -> None:
        self.up_pref = False
        self.time_of_dir = float("nan")
        self.low = self.up = self.raw_low = self.raw_up = float("nan")
        self.nf_low = self.nf_up = 0

    def _reachable(
        self, col: Coloring, corrective: int, circular: bool, start: int, target: int
    ) -> bool:
        red = _red(col, corrective)
        j = start
        for _ in range(len(col)):
            if j == target or not 0 <= j < len(col) or red[j]:
                break
            j += 1 if self.up_pref else -1
            if circular:
                j %= len(col)
        return 0 <= j < len(col) and not red[j] and col[j][2] >= 0

    def update(
        self, col: Coloring, val: float, t_s: float, nfactor: int, circular: bool, corrective: int
    ) -> tuple[float, float, bool]:
        """(low, up, preferred is up) at time ``t_s`` for the filtered colours ``col``."""
        low, up, il, iu = resolutions(col, val, circular, corrective)
        self.raw_low, self.raw_up = low, up
        d = self.delta
        fresh = self.hyst <= 0 or np.isnan(self.time_of_dir) or t_s <= self.time_of_dir or d <= 0
        if fresh:
            self.low, self.up, self.nf_low, self.nf_up = low, up, nfactor, nfactor
            self.time_of_dir = float("nan")
        else:
            young = t_s - self.time_of_dir < self.pers
            keep_up = (
                np.isfinite(up)
                and np.isfinite(self.up)
                and _left_of(val, self.up, circular)
                and (young or self.nf_up < nfactor or _mod(self.up - up, circular) < d - ALMOST)
                and self._reachable(col, corrective, circular, iu, piece_at(col, self.up, circular))
            )
            if not keep_up:
                self.up, self.nf_up = up, nfactor
            keep_low = (
                np.isfinite(low)
                and np.isfinite(self.low)
                and _left_of(self.low, val, circular)
                and (young or self.nf_low < nfactor or _mod(low - self.low, circular) < d - ALMOST)
                and self._reachable(
                    col, corrective, circular, il, piece_at(col, self.low, circular)
                )
            )
            if not keep_low:
                self.low, self.nf_low = low, nfactor
        self._prefer(val, t_s, nfactor, circular)
        return self.low, self.up, self.up_pref

    def _switch(self, up: bool, t_s: float, nfactor: int) -> None:
        self.up_pref, self.time_of_dir = up, t_s
        if nfactor <= self.nf_low:
            self.low = self.raw_low
        if nfactor <= self.nf_up:
            self.up = self.raw_up

    def _prefer(self, val: float, t_s: float, nfactor: int, circular: bool) -> None:
        lo_ok, up_ok = np.isfinite(self.raw_low), np.isfinite(self.raw_up)
        if not lo_ok and not up_ok:
            self.time_of_dir, self.up_pref = float("nan"), False
        elif not up_ok:
            if self.up_pref:
                self._switch(False, t_s, nfactor)
        elif not lo_ok:
            if not self.up_pref:
                self._switch(True, t_s, nfactor)
        else:
            d_up = _mod(self.raw_up - val, circular)
            d_low = _mod(val - self.raw_low, circular)
            actual = bool(nearer_is_up(self.raw_low, self.raw_up, val, circular))
            if self.hyst <= 0 or np.isnan(self.time_of_dir) or t_s < self.time_of_dir:
                self.up_pref, self.time_of_dir = actual, t_s
            elif t_s - self.time_of_dir < self.pers or abs(d_up - d_low) < self.delta:
                pass
            elif (self.up_pref and self.nf_low > self.nf_up) or (
                not self.up_pref and self.nf_up > self.nf_low
            ):
                pass
            elif self.up_pref != actual:
                self._switch(actual, t_s, nfactor)
