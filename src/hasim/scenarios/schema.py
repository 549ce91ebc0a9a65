"""Scenario file schema: pydantic v2 models of a TOML scenario (DESIGN 8, 11).

Field names carry their unit (``alt_ft``, ``speed_kt``, ``dt_s``); everything is
converted to SI only when the scenario is built (:mod:`hasim.scenarios.build`).
Every model forbids unknown fields, is strict about types (a TOML string is not a
number, a boolean is not an integer) and rejects NaN and infinity. Cross-field
checks raise :class:`FieldError`, which names the offending field so that the
loader can report ``aircraft[1].alt_ft: ...`` rather than a whole table.
The reference of every field is ``docs/scenarios.md``.
"""

from __future__ import annotations

import math
from typing import Any, Literal

from pydantic import BaseModel, Field, field_validator, model_validator

from hasim.scenarios import limits as L
from hasim.scenarios.daa_section import DaaConfig
from hasim.scenarios.fields import (
    FieldError,
    PilotHorizonNm,
    known_pilot_names,
)
from hasim.scenarios.sections import (
    BoxConfig,
    DynamicsConfig,
    FrameConfig,
    SaaConfig,
    SeparationConfig,
    SimConfig,
    StrictModel,
)
from hasim.scenarios.tracks import check_track
from hasim.units import NM, deg_to_rad, fpm_to_mps, kt_to_mps, rad_to_deg

__all__ = [
    "UAS_DEFAULT_SPEED_KT",
    "AircraftConfig",
    "BoxConfig",
    "DaaConfig",
    "DynamicsConfig",
    "FrameConfig",
    "PointConfig",
    "SaaConfig",
    "ScenarioConfig",
    "SeparationConfig",
    "SimConfig",
]

UAS_DEFAULT_SPEED_KT: float = 340.0
"""Default UAS speed, kt: the RQ-4 Global Hawk cruise speed of paper II-A."""
DEFAULT_PILOT: str = "level0"
"""Default pilot of a manned aircraft (paper III-A: flies straight to its destination)."""
DEFAULT_PILOT_HORIZON_NM: float = 10.0
"""Default distance horizon of a level1/level2/dynamic pilot, nm (paper IV-B)."""
DEFAULT_PILOT_BASE_LEVEL: int = 1
"""Default base level of a dynamic pilot (paper Fig. 9: starts at level 1)."""
DEFAULT_PILOT_VARIANT: str = "belief"
"""Default dynamic level-k variant (DESIGN 6)."""
_PILOT_FIELDS = ("pilot", "pilot_base_level", "pilot_horizon_nm", "pilot_dynamic_variant")


def _check_pair(model: BaseModel, local: tuple[str, str], geo: tuple[str, str]) -> None:
    """Exactly one of the coordinate pairs ``local`` and ``geo`` must be given, whole."""
    given = {name: getattr(model, name) is not None for name in (*local, *geo)}
    for a, b in (local, geo):
        if given[a] != given[b]:
            missing, present = (b, a) if given[a] else (a, b)
            raise FieldError(missing, f"missing: {present} is given, so {missing} is required")
    if given[local[0]] == given[geo[0]]:
        which = "both" if given[local[0]] else "neither"
        raise FieldError(
            local[0], f"give exactly one position, x_nm/y_nm or lat_deg/lon_deg ({which} given)"
        )


class PointConfig(StrictModel):
    """A destination or waypoint: x_nm/y_nm (or lat_deg/lon_deg with ``[frame]``) and alt_ft."""

    x_nm: float | None = Field(
        None, ge=-L.MAX_POSITION_NM, le=L.MAX_POSITION_NM, description="East of the origin, nm."
    )
    y_nm: float | None = Field(
        None, ge=-L.MAX_POSITION_NM, le=L.MAX_POSITION_NM, description="North of the origin, nm."
    )
    lat_deg: float | None = Field(None, ge=-90, le=90, description="Latitude, deg.")
    lon_deg: float | None = Field(None, ge=-180, le=180, description="Longitude, deg.")
    alt_ft: float = Field(description="Altitude, ft.")

    @model_validator(mode="after")
    def _one_pair(self) -> PointConfig:
        _check_pair(self, ("x_nm", "y_nm"), ("lat_deg", "lon_deg"))
        return self

    @property
    def uses_latlon(self) -> bool:
        """True when given as lat/lon."""
        return self.lat_deg is not None


class AircraftConfig(StrictModel):
    """One ``[[aircraft]]`` entry (paper II-A for UAS, II-B for manned aircraft)."""

    id: str = Field(description=f"Unique name: {L.ID_RULE}.")
    kind: Literal["manned", "uas"] = Field(description="Manned aircraft or UAS.")
    x_nm: float | None = Field(
        None,
        ge=-L.MAX_POSITION_NM,
        le=L.MAX_POSITION_NM,
        description="Start east of the origin, nm.",
    )
    y_nm: float | None = Field(
        None,
        ge=-L.MAX_POSITION_NM,
        le=L.MAX_POSITION_NM,
        description="Start north of the origin, nm.",
    )
    lat_deg: float | None = Field(None, ge=-90, le=90, description="Start latitude, deg.")
    lon_deg: float | None = Field(None, ge=-180, le=180, description="Start longitude, deg.")
    alt_ft: float = Field(description="Start altitude, ft.")
    heading_deg: float | None = Field(
        None, ge=-360, le=360, description="Heading from north to east, deg (absent: to target)."
    )
    speed_kt: float | None = Field(
        None, gt=0, le=L.MAX_SPEED_KT, description="Airspeed, kt (UAS default 340)."
    )
    vertical_rate_fpm: float = Field(0.0, description="Initial climb (+) or descent (-), ft/min.")
    destination: PointConfig | None = Field(None, description="Manned: where it flies to.")
    level_off_ft: float | None = Field(
        None,
        description=(
            "Manned: climb or descend at vertical_rate_fpm and level off at this altitude, ft "
            "(an altitude capture, as BlueSky's ALT target; absent: hold the initial pitch)."
        ),
    )
    waypoints: list[PointConfig] | None = Field(None, description="UAS: mission waypoints.")
    track: list[list[float]] | None = Field(
        None,
        description=(
            "A recorded track flown open loop: rows [t_s, lat_deg, lon_deg, alt_ft, "
            "v_east_kt, v_north_kt, v_up_fpm] from t_s = 0 (hasim.scenarios.tracks)."
        ),
    )
    pilot: str | None = Field(None, description="Manned: pilot policy (default level0).")
    pilot_base_level: int | None = Field(
        None, description="Dynamic pilot: level flown without a conflict, 1 or 2 (default 1)."
    )
    pilot_horizon_nm: PilotHorizonNm | None = Field(
        None,
        description="Pilot distance horizon d_h, nm: 5, 7.5 or 10 (default 10; level0 ignores it).",
    )
    pilot_dynamic_variant: Literal["belief", "capped", "literal"] | None = Field(
        None, description='Dynamic pilot: "belief" (default), "capped" or "literal" (DESIGN 6).'
    )

    @model_validator(mode="before")
    @classmethod
    def _kind_defaults(cls, data: Any) -> Any:
        if isinstance(data, dict):
            data = dict(data)
            if data.get("kind") == "uas":
                data.setdefault("speed_kt", UAS_DEFAULT_SPEED_KT)
            elif data.get("kind") == "manned":
                if data.get("pilot") is None:
                    data["pilot"] = DEFAULT_PILOT
                pilot = data["pilot"]
                defaults: dict[str, Any] = {}
                if pilot in ("level1", "level2", "dynamic"):
                    defaults["pilot_horizon_nm"] = DEFAULT_PILOT_HORIZON_NM
                if pilot == "dynamic":
                    defaults["pilot_base_level"] = DEFAULT_PILOT_BASE_LEVEL
                    defaults["pilot_dynamic_variant"] = DEFAULT_PILOT_VARIANT
                for key, value in defaults.items():
                    if data.get(key) is None:
                        data[key] = value
        return data

    @field_validator("id")
    @classmethod
    def _id_grammar(cls, value: str) -> str:
        return L.check_id(value)

    @field_validator("pilot_base_level")
    @classmethod
    def _base_level(cls, value: int | None) -> int | None:
        if value is not None and value not in (1, 2):
            raise ValueError(
                f"{value} is not a base level: a dynamic pilot starts at level 1 or 2 "
                "(levels are capped at 2)"
            )
        return value

    @model_validator(mode="after")
    def _consistent(self) -> AircraftConfig:
        _check_pair(self, ("x_nm", "y_nm"), ("lat_deg", "lon_deg"))
        if self.track is not None:
            self._check_track()
        tracked = self.track is not None
        if self.kind == "manned":
            if self.waypoints is not None:
                raise FieldError(
                    "waypoints", "manned aircraft fly to one destination, not waypoints"
                )
            if self.destination is None and not tracked:
                raise FieldError(
                    "destination",
                    "missing: a manned aircraft needs destination {x_nm, y_nm, alt_ft}",
                )
            if self.speed_kt is None:
                raise FieldError("speed_kt", "missing: a manned aircraft needs its speed")
            known = known_pilot_names()
            if self.pilot not in known:
                raise FieldError(
                    "pilot", f"unknown pilot {self.pilot!r}; known: {', '.join(known)}"
                )
            if self.pilot != "dynamic":
                for name in ("pilot_base_level", "pilot_dynamic_variant"):
                    if getattr(self, name) is not None:
                        raise FieldError(
                            name, f"only a dynamic pilot has it (pilot is {self.pilot!r})"
                        )
        else:
            if self.destination is not None:
                raise FieldError("destination", "a UAS flies waypoints = [...], not a destination")
            if not self.waypoints and not tracked:
                raise FieldError("waypoints", "missing: a UAS needs at least one waypoint")
            for name in _PILOT_FIELDS:
                if getattr(self, name) is not None:
                    raise FieldError(name, "a UAS has no pilot (it flies its plan and the SAA)")
            if self.level_off_ft is not None:
                raise FieldError("level_off_ft", "a UAS flies to its waypoints' altitudes")
        assert self.speed_kt is not None
        if tracked:
            return self  # open loop: the track is the aircraft's whole motion
        if abs(fpm_to_mps(self.vertical_rate_fpm)) >= kt_to_mps(self.speed_kt):
            raise FieldError(
                "vertical_rate_fpm",
                f"|{self.vertical_rate_fpm}| ft/min is not below the speed {self.speed_kt} kt",
            )
        if self.level_off_ft is not None:
            away = (self.level_off_ft - self.alt_ft) * self.vertical_rate_fpm
            if self.level_off_ft != self.alt_ft and away <= 0:
                raise FieldError(
                    "level_off_ft",
                    f"{self.level_off_ft} ft is not where vertical_rate_fpm "
                    f"({self.vertical_rate_fpm}) goes from {self.alt_ft} ft",
                )
        return self

    def _check_track(self) -> None:
        assert self.track is not None
        problem = check_track(self.track)
        if problem is not None:
            raise FieldError("track", problem)
        _, lat, lon, alt = self.track[0][:4]
        if (
            self.lat_deg is None
            or self.lon_deg is None
            or abs(self.lat_deg - lat) > 1e-9
            or abs(self.lon_deg - lon) > 1e-9
            or abs(self.alt_ft - alt) > 1e-6
        ):
            raise FieldError(
                "track", "row 0 must be the start: lat_deg, lon_deg and alt_ft of the entry"
            )
        if self.level_off_ft is not None:
            raise FieldError("level_off_ft", "a recorded track is flown as recorded")

    @property
    def uses_latlon(self) -> bool:
        """True when the start is given as lat/lon."""
        return self.lat_deg is not None

    def targets(self) -> list[PointConfig]:
        """The plan: ``[destination]`` for manned aircraft, the waypoints for UAS; a
        track's last row when a tracked aircraft gives neither."""
        if self.destination is not None:
            return [self.destination]
        if not self.waypoints and self.track is not None:
            _, lat, lon, alt = self.track[-1][:4]
            return [PointConfig(lat_deg=lat, lon_deg=lon, alt_ft=alt)]
        return list(self.waypoints or [])


class ScenarioConfig(StrictModel):
    """A whole scenario file (DESIGN 8, 11)."""

    name: str | None = Field(
        None,
        min_length=1,
        max_length=200,
        pattern=r"^[^\x00-\x1f\x7f]*$",
        description="Scenario name (default: file stem); no control characters.",
    )
    description: str = Field(
        "",
        max_length=10000,
        pattern=r"^[^\x00-\x08\x0b-\x1f\x7f]*$",
        description="Free text (no control characters but tabs and newlines).",
    )
    sim: SimConfig = Field(description="Time and randomness.")
    separation: SeparationConfig = Field(default_factory=SeparationConfig, description="Minima.")
    saa: SaaConfig = Field(default_factory=SaaConfig, description="UAS sense and avoid.")
    dynamics: DynamicsConfig = Field(default_factory=DynamicsConfig, description="Dynamics.")
    box: BoxConfig = Field(default_factory=BoxConfig, description="Airspace box.")
    frame: FrameConfig | None = Field(None, description="Origin for lat/lon positions.")
    daa: DaaConfig | None = Field(None, description="DO-365 DAA alerting of the UAS.")
    aircraft: list[AircraftConfig] = Field(
        min_length=1, max_length=L.MAX_AIRCRAFT, description="The aircraft."
    )

    @model_validator(mode="after")
    def _cross_checks(self) -> ScenarioConfig:
        seen: dict[str, int] = {}
        for i, ac in enumerate(self.aircraft):
            where = f"aircraft[{i}]"
            if ac.id in seen:
                raise FieldError(
                    f"{where}.id", f"duplicate id {ac.id!r} (also aircraft[{seen[ac.id]}])"
                )
            seen[ac.id] = i
            self._check_aircraft(where, ac)
        return self

    def _check_aircraft(self, where: str, ac: AircraftConfig) -> None:
        box, dyn = self.box, self.dynamics
        points = [(f"{where}.alt_ft", ac.alt_ft)]
        if ac.destination is not None:
            points.append((f"{where}.destination.alt_ft", ac.destination.alt_ft))
        if ac.level_off_ft is not None:
            points.append((f"{where}.level_off_ft", ac.level_off_ft))
        points += [
            (f"{where}.waypoints[{k}].alt_ft", p.alt_ft) for k, p in enumerate(ac.waypoints or [])
        ]
        for path, alt in points:
            if not box.floor_ft <= alt <= box.ceiling_ft:
                raise FieldError(
                    path,
                    f"{alt} ft is outside the altitude box [{box.floor_ft}, {box.ceiling_ft}] ft",
                )
        if self.frame is None and (ac.uses_latlon or any(p.uses_latlon for p in ac.targets())):
            raise FieldError(
                f"{where}.lat_deg", "lat_deg/lon_deg need a [frame] with lat0_deg/lon0_deg"
            )
        hx, hy = box.half_extent_m()
        if ac.x_nm is not None and ac.y_nm is not None:
            if abs(ac.x_nm * NM) > hx or abs(ac.y_nm * NM) > hy:
                raise FieldError(
                    f"{where}.x_nm",
                    f"start ({ac.x_nm}, {ac.y_nm}) nm is outside the box "
                    f"{box.width_km} km x {box.length_km} km centred on the origin",
                )
            target = ac.targets()[0]
            if ac.heading_deg is None and target.x_nm is not None and target.y_nm is not None:
                if math.hypot(target.x_nm - ac.x_nm, target.y_nm - ac.y_nm) * NM < 1e-6:
                    raise FieldError(
                        f"{where}.heading_deg",
                        "missing: the first target is straight above or below the start",
                    )
        assert ac.speed_kt is not None
        if ac.track is not None:
            return  # open loop: no envelope (the track may be any aircraft's)
        lo, hi = (
            (dyn.manned_min_speed_kt, dyn.manned_max_speed_kt)
            if ac.kind == "manned"
            else (dyn.uas_min_speed_kt, dyn.uas_max_speed_kt)
        )
        if not lo <= ac.speed_kt <= hi:
            raise FieldError(
                f"{where}.speed_kt",
                f"{ac.speed_kt} kt is outside the {ac.kind} speed range [{lo}, {hi}] kt",
            )
        vs = ac.vertical_rate_fpm
        if ac.kind == "uas" and not -dyn.uas_max_descent_fpm <= vs <= dyn.uas_max_climb_fpm:
            raise FieldError(
                f"{where}.vertical_rate_fpm",
                f"{vs} ft/min is beyond the UAS limits (-{dyn.uas_max_descent_fpm}, "
                f"+{dyn.uas_max_climb_fpm}) ft/min",
            )
        if ac.kind == "manned":
            pitch = math.asin(fpm_to_mps(vs) / kt_to_mps(ac.speed_kt))
            if abs(pitch) > deg_to_rad(dyn.manned_max_pitch_deg) + 1e-12:
                raise FieldError(
                    f"{where}.vertical_rate_fpm",
                    f"{vs} ft/min at {ac.speed_kt} kt is a pitch of {rad_to_deg(pitch):.2f} deg, "
                    f"beyond +-{dyn.manned_max_pitch_deg} deg",
                )
