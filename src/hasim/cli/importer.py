"""``hasim import ...`` and ``hasim export-scn``: traffic in and out of scenarios (DESIGN 8.3).

* ``hasim import opensky FILE.csv|FILE.parquet --out S.toml [--time T] [--centre-lat LAT
  --centre-lon LON] [--box-width-km 600 --box-length-km 300] [--max-age-s 60]``; with
  ``--history [--until T]`` every report of the window as recorded tracks
* ``hasim import scn FILE.scn --out S.toml [--centre-lat --centre-lon] [--box-width-km
  --box-length-km] [--until-s T]``
* ``hasim import daa FILE.daa --out S.toml [--name N]`` (DAIDALUS encounters; docs/daa.md)
* ``hasim import synthetic --out S.toml [--seed N] [--n-manned N [--scale-box]]
  [--params AIRSPACE.toml]``
* ``hasim export-scn S.toml --out FILE.scn [--centre-lat --centre-lon]``

Every import prints its report (every count with the affected ids), writes it into
the scenario's header comment and, with ``--report R.json``, as JSON. The output is
written atomically and only when everything succeeded; an existing output needs
``--force``. Malformed input: one ``error:`` line on stderr, exit code 2, nothing
written (:func:`hasim.cli.main.main`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from hasim.cli.common import check_range
from hasim.io import UserError, json_text
from hasim.io.atomic import atomic_write_text
from hasim.scenarios.limits import MAX_AIRCRAFT, MAX_BOX_KM, MAX_DURATION_S, MAX_SEED
from hasim.scenarios.schema import ScenarioConfig
from hasim.scenarios.tomlw import dumps

__all__ = ["export_scn_command", "import_app", "register"]

_MAX_UNIX_S = 4102444800.0  # 2100-01-01

import_app = typer.Typer(
    name="import",
    help=(
        "Import traffic into a scenario TOML: OpenSky state vectors, BlueSky .scn, "
        "DAIDALUS .daa, synthetic."
    ),
    no_args_is_help=True,
)

_Out = Annotated[Path, typer.Option("--out", "-o", help="Output file.", show_default=False)]
_Force = Annotated[bool, typer.Option("--force", help="Overwrite an existing output file.")]
_Lat = Annotated[
    float | None,
    typer.Option("--centre-lat", help="Frame centre latitude, deg (with --centre-lon)."),
]
_Lon = Annotated[float | None, typer.Option("--centre-lon", help="Frame centre longitude, deg.")]
_Report = Annotated[
    Path | None, typer.Option("--report", help="Also write the import report as JSON here.")
]
_Duration = Annotated[float, typer.Option("--duration-s", help="[sim] duration_s of the scenario.")]
_Pilot = Annotated[str, typer.Option("--pilot", help="Pilot of every manned aircraft.")]
_Name = Annotated[
    str | None, typer.Option("--name", help="Scenario name (default: from the file).")
]


def _check_out(out: Path, force: bool) -> None:
    if out.is_dir():
        raise UserError(f"--out {out}: is a directory")
    if out.exists() and not force:
        raise UserError(f"--out {out}: exists (use --force to overwrite)")


def _centre(lat: float | None, lon: float | None) -> tuple[float, float] | None:
    if (lat is None) != (lon is None):
        raise UserError("--centre-lat and --centre-lon go together")
    if lat is None or lon is None:
        return None
    check_range("--centre-lat", lat, -89.999, 89.999, " deg")
    check_range("--centre-lon", lon, -180.0, 180.0, " deg")
    return lat, lon


def _write(out: Path, text: str) -> None:
    try:
        out.absolute().parent.mkdir(parents=True, exist_ok=True)
        atomic_write_text(out, text)
    except OSError as exc:
        raise UserError(f"--out {out}: cannot write ({exc.strerror or exc})") from None


def _finish(
    cfg: ScenarioConfig, out: Path, header: list[str], report_path: Path | None, report: object
) -> None:
    """Write the scenario (and the JSON report), then print the summary."""
    text = dumps(cfg.model_dump(mode="python", exclude_none=True), header="\n".join(header))
    if report_path is not None:
        _check_out(report_path, force=True)
        _write(report_path, json_text(report))
    _write(out, text)
    for line in header:
        typer.echo(line)
    typer.echo(f"-> {out} ({len(cfg.aircraft)} aircraft)")


@import_app.command("opensky")
def opensky_command(
    file: Annotated[Path, typer.Argument(help="OpenSky state vectors (.csv or .parquet).")],
    out: _Out,
    time_s: Annotated[
        float | None, typer.Option("--time", help="Import time, unix s (default: latest report).")
    ] = None,
    centre_lat: _Lat = None,
    centre_lon: _Lon = None,
    box_width_km: Annotated[float, typer.Option(help="Box width (east-west), km.")] = 600.0,
    box_length_km: Annotated[float, typer.Option(help="Box length (north-south), km.")] = 300.0,
    max_age_s: Annotated[float, typer.Option(help="Older last reports are stale.")] = 60.0,
    duration_s: _Duration = 3600.0,
    pilot: _Pilot = "level0",
    name: _Name = None,
    report: _Report = None,
    force: _Force = False,
    history: Annotated[
        bool,
        typer.Option(
            "--history",
            help="Every aircraft's reports from --time (default: first) to --until (default: "
            "last) as recorded tracks, flown open loop (real traffic replayed).",
        ),
    ] = False,
    until: Annotated[
        float | None, typer.Option("--until", help="--history: end of the window, unix s.")
    ] = None,
) -> None:
    """Import the airborne aircraft of an OpenSky file at one instant (or, with --history,
    every report of a window as recorded tracks)."""
    from hasim.scenarios.opensky import import_opensky

    _check_out(out, force)
    if history:
        from hasim.scenarios.opensky_history import import_opensky_history

        check_range("--time", time_s, 0.0, _MAX_UNIX_S, " unix s")
        check_range("--until", until, 0.0, _MAX_UNIX_S, " unix s")
        check_range("--box-width-km", box_width_km, 1.0, MAX_BOX_KM, " km")
        check_range("--box-length-km", box_length_km, 1.0, MAX_BOX_KM, " km")
        cfg, rep = import_opensky_history(
            file, start_s=time_s, end_s=until, centre_deg=_centre(centre_lat, centre_lon),
            box_width_km=box_width_km, box_length_km=box_length_km, name=name,
        )  # fmt: skip
        _finish(cfg, out, rep.summary_lines(), report, rep.as_dict())
        return
    if until is not None:
        raise UserError("--until goes with --history")
    check_range("--time", time_s, 0.0, _MAX_UNIX_S, " unix s")
    check_range("--box-width-km", box_width_km, 1.0, MAX_BOX_KM, " km")
    check_range("--box-length-km", box_length_km, 1.0, MAX_BOX_KM, " km")
    check_range("--max-age-s", max_age_s, 0.0, 86400.0, " s")
    check_range("--duration-s", duration_s, 0.0, MAX_DURATION_S, " s", lo_open=True)
    cfg, rep = import_opensky(
        file,
        time_s=time_s,
        centre_deg=_centre(centre_lat, centre_lon),
        box_width_km=box_width_km,
        box_length_km=box_length_km,
        max_age_s=max_age_s,
        duration_s=duration_s,
        pilot=pilot,
        name=name,
    )
    _finish(cfg, out, rep.summary_lines(), report, rep.as_dict())


@import_app.command("scn")
def scn_command(
    file: Annotated[Path, typer.Argument(help="BlueSky scenario (.scn).")],
    out: _Out,
    centre_lat: _Lat = None,
    centre_lon: _Lon = None,
    box_width_km: Annotated[
        float | None, typer.Option(help="Box width, km (default: the file's or 600).")
    ] = None,
    box_length_km: Annotated[
        float | None, typer.Option(help="Box length, km (default: the file's or 300).")
    ] = None,
    until_s: Annotated[
        float | None, typer.Option("--until-s", help="Only CRE lines at or before this time.")
    ] = None,
    duration_s: _Duration = 3600.0,
    pilot: _Pilot = "level0",
    name: _Name = None,
    report: _Report = None,
    force: _Force = False,
) -> None:
    """Import the aircraft a BlueSky .scn file creates (CRE, ADDWPT, DEST, ALT, VS)."""
    from hasim.scenarios.bluesky_scn import import_scn

    _check_out(out, force)
    if (box_width_km is None) != (box_length_km is None):
        raise UserError("--box-width-km and --box-length-km go together")
    box = None if box_width_km is None or box_length_km is None else (box_width_km, box_length_km)
    check_range("--box-width-km", box_width_km, 1.0, MAX_BOX_KM, " km")
    check_range("--box-length-km", box_length_km, 1.0, MAX_BOX_KM, " km")
    check_range("--until-s", until_s, 0.0, MAX_DURATION_S, " s")
    check_range("--duration-s", duration_s, 0.0, MAX_DURATION_S, " s", lo_open=True)
    cfg, rep = import_scn(
        file,
        centre_deg=_centre(centre_lat, centre_lon),
        box_km=box,
        until_s=until_s,
        duration_s=duration_s,
        pilot=pilot,
        name=name,
    )
    _finish(cfg, out, rep.summary_lines(), report, rep.as_dict())


@import_app.command("daa")
def daa_command(
    file: Annotated[Path, typer.Argument(help="DAIDALUS encounter file (.daa, lat/lon).")],
    out: _Out,
    name: _Name = None,
    report: _Report = None,
    force: _Force = False,
) -> None:
    """Import a DAIDALUS .daa encounter: the first aircraft is the UAS ownship (DO-365B
    alerting), every aircraft flies its recorded track (docs/daa.md)."""
    from hasim.scenarios.daa_file import import_daa

    _check_out(out, force)
    cfg, rep = import_daa(file, name=name)
    _finish(cfg, out, rep.summary_lines(), report, rep.as_dict())


@import_app.command("synthetic")
def synthetic_command(
    out: _Out,
    seed: Annotated[int, typer.Option(help="Seed of the generator.")] = 0,
    n_manned: Annotated[
        int | None, typer.Option("--n-manned", help="Manned aircraft (default 188).")
    ] = None,
    scale_box: Annotated[
        bool, typer.Option("--scale-box", help="Scale the box with --n-manned (same density).")
    ] = False,
    params: Annotated[
        Path | None, typer.Option("--params", help="TOML of generator parameters (AirspaceParams).")
    ] = None,
    force: _Force = False,
) -> None:
    """Generate the synthetic crowded airspace (188 manned + 3 UAS by default)."""
    from hasim.scenarios.airspace_config import AirspaceParams, parse_airspace_params
    from hasim.scenarios.traffic import generate_airspace

    _check_out(out, force)
    check_range("--seed", seed, 0, MAX_SEED)
    check_range("--n-manned", n_manned, 0, MAX_AIRCRAFT)
    p = AirspaceParams()
    if params is not None:
        from hasim.scenarios.loader import read_toml

        p = parse_airspace_params(read_toml(params, "a TOML file"), str(params))
    if n_manned is not None:
        p = p.scaled(n_manned) if scale_box else p.model_copy(update={"n_manned": n_manned})
    try:
        cfg = generate_airspace(seed, p)
    except RuntimeError as exc:
        raise UserError(f"synthetic airspace: {exc}") from None
    header = [f"hasim import synthetic --seed {seed}: {cfg.description}"]
    _finish(cfg, out, header, None, None)


def export_scn_command(
    scenario: Annotated[Path, typer.Argument(help="Scenario TOML file.")],
    out: _Out,
    centre_lat: _Lat = None,
    centre_lon: _Lon = None,
    force: _Force = False,
) -> None:
    """Write SCENARIO as a BlueSky .scn file (CRE, ADDWPT, ALT lines; see docs/traffic.md)."""
    from hasim.scenarios.bluesky_scn import export_scn
    from hasim.scenarios.loader import load_scenario

    _check_out(out, force)
    cfg = load_scenario(scenario)
    text = export_scn(cfg, _centre(centre_lat, centre_lon))
    _write(out, text)
    typer.echo(f"{scenario}: {len(cfg.aircraft)} aircraft -> {out}")


def register(app: typer.Typer) -> None:
    """Add ``import`` (opensky, scn, synthetic) and ``export-scn`` to ``app``."""
    app.add_typer(import_app, name="import")
    app.command("export-scn")(export_scn_command)
