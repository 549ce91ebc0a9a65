"""Bad-input corpus, part 2: hostile flags and files through every other command (issue 15,
items 2, 3, 5 and 6).

Each case: exit 2, one line naming the flag, file, line or field, no traceback, nothing
written (:func:`hostile.check_user_error`). File kinds: OpenSky CSV and Parquet,
BlueSky .scn, airspace and study run configs, generator parameters, study
directories (``results``), run directories (``replay``), policy directories
(``train --evaluate``), paper directories.
"""

from __future__ import annotations

import functools
import io
import json
import shutil
import tempfile
from pathlib import Path

import pytest

from hasim.scenarios.tomlw import dumps
from hostile import GOOD, Case, call, check_user_error

SCN = dumps(GOOD)
CSV_HEAD = "time,icao24,callsign,lat,lon,baroaltitude,velocity,heading,vertrate,onground\n"
CSV_ROW = "1533123640,342398,VLG62VE,46.83,8.33,10363.2,246.7,323.9,0.0,False\n"
CSV_ROW2 = "1533123640,34324f,IBE31TT,46.77,7.71,11277.6,246.2,70.1,0.0,False\n"


def _parquet(columns: dict[str, list[object]]) -> bytes:
    import pyarrow as pa
    import pyarrow.parquet as pq

    buf = io.BytesIO()
    pq.write_table(pa.table(columns), buf)
    return buf.getvalue()


def _good_parquet() -> bytes:
    return _parquet(
        {
            "time": [1533123640, 1533123640],
            "icao24": ["342398", "34324f"],
            "callsign": ["VLG62VE", "IBE31TT"],
            "lat": [46.83, 46.77],
            "lon": [8.33, 7.71],
            "baroaltitude": [10363.2, 11277.6],
            "velocity": [246.7, 246.2],
            "heading": [323.9, 70.1],
            "vertrate": [0.0, 0.0],
            "onground": [False, False],
        }
    )


@functools.cache
def _made(kind: str) -> Path:
    """A real study (``sweep``) or run (``run``) directory, made once per process."""
    import contextlib
    import os

    from hasim.cli.main import main

    root = Path(tempfile.mkdtemp(prefix=f"hostile_{kind}_"))
    (root / "s.toml").write_text(SCN, encoding="utf-8")
    argv = (
        ["sweep", "s.toml", "--out", "d", "--seeds", "0-1", "--n-jobs", "1"]
        if kind == "study"
        else ["run", "s.toml", "--out", "d"]
    )
    cwd = os.getcwd()
    os.chdir(root)
    try:
        with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
            with contextlib.suppress(SystemExit):
                main(argv)
    finally:
        os.chdir(cwd)
    assert (root / "d").is_dir()
    return root / "d"


def _copy(kind: str, corrupt: dict[str, bytes | None] | None = None):  # type: ignore[no-untyped-def]
    """A setup that copies a made directory to ``root/d`` and corrupts files in it
    (relative path -> new bytes; ``None`` deletes; a path ending in ``*`` globs)."""

    def setup(root: Path) -> None:
        dst = root / "d"
        shutil.copytree(_made(kind), dst)
        for rel, data in (corrupt or {}).items():
            paths = sorted(dst.glob(rel)) if "*" in rel else [dst / rel]
            assert paths, rel
            for p in paths[:1]:
                if data is None:
                    if p.is_dir():
                        shutil.rmtree(p)
                    else:
                        p.unlink()
                elif data == b"<dir>":
                    p.unlink()
                    p.mkdir()
                else:
                    p.write_bytes(data)

    return setup


def _policies(corrupt: str) -> object:
    """A setup: the shipped policies copied to ``root/pol``, one of them corrupted; where
    the parameters change, the sidecar's checksum is recomputed (a forger would)."""
    import hashlib

    import numpy as np

    from hasim.pilots.policy_store import policies_dir

    def setup(root: Path) -> None:
        dst = root / "pol"
        shutil.copytree(str(policies_dir()), dst)
        npz, side = dst / "level1_h10nm.npz", dst / "level1_h10nm.json"
        if corrupt == "garbage":
            npz.write_bytes(b"not a zip file")
            return
        if corrupt == "truncated":
            npz.write_bytes(npz.read_bytes()[:200])
            return
        if corrupt == "sidecar":
            side.write_text("{not json", encoding="utf-8")
            return
        with np.load(npz) as z:
            sizes, params = z["sizes"], z["params"]
        doc = json.loads(side.read_text(encoding="utf-8"))
        q = doc["meta"]["q_scaling"]
        text = None
        if corrupt in ("nan", "inf"):
            params = np.full_like(params, np.nan if corrupt == "nan" else np.inf)
        elif corrupt == "shape":
            params = params[:-1]
        elif corrupt == "x_scale":
            q["x_scale"] = [0.0] * len(q["x_scale"])
        elif corrupt == "sizes":
            sizes = np.array([15, 20, 20, 2])
            doc["sizes"] = [15, 20, 20, 2]
        np.savez(npz, sizes=sizes, params=params)
        doc["params_sha256"] = hashlib.sha256(params.tobytes()).hexdigest()
        text = json.dumps(doc)
        if corrupt in ("q_scale", "q_scale_huge"):
            bad = "NaN" if corrupt == "q_scale" else "1" + "0" * 400
            text = text.replace(f'"q_scale": {json.dumps(q["q_scale"])}', f'"q_scale": {bad}')
        side.write_text(text, encoding="utf-8")

    return setup


_BIN = b"\x00\x01garbage\xff\xfe"
_SCN_OK = "00:00:00.00>CRE KLM1,A320,46.5,8.0,90,FL200,250\n"

CASES: list[Case] = [
    # --- sweep flags
    Case("sweep-seeds-huge-range", ("sweep", "s.toml", "-o", "o", "--seeds", "0-99999999999"),
         "--seeds", {"s.toml": SCN}),
    Case("sweep-seeds-2^64", ("sweep", "s.toml", "-o", "o", "--seeds", "18446744073709551616"),
         "--seeds", {"s.toml": SCN}),
    Case("sweep-seeds-negative", ("sweep", "s.toml", "-o", "o", "--seeds", "-1"), "--seeds",
         {"s.toml": SCN}),
    Case("sweep-seeds-letters", ("sweep", "s.toml", "-o", "o", "--seeds", "a-b"), "--seeds",
         {"s.toml": SCN}),
    Case("sweep-seeds-unicode", ("sweep", "s.toml", "-o", "o", "--seeds", "\u0663"), "--seeds",
         {"s.toml": SCN}),
    Case("sweep-seeds-empty-range", ("sweep", "s.toml", "-o", "o", "--seeds", "5-3"), "--seeds",
         {"s.toml": SCN}),
    Case("sweep-seeds-many-digits", ("sweep", "s.toml", "-o", "o", "--seeds", "9" * 5000),
         "--seeds", {"s.toml": SCN}),
    Case("sweep-n-jobs-0", ("sweep", "s.toml", "-o", "o", "--seeds", "0", "--n-jobs", "0"),
         "--n-jobs", {"s.toml": SCN}),
    Case("sweep-n-jobs-neg", ("sweep", "s.toml", "-o", "o", "--seeds", "0", "--n-jobs", "-5"),
         "--n-jobs", {"s.toml": SCN}),
    Case("sweep-n-jobs-huge", ("sweep", "s.toml", "-o", "o", "--seeds", "0", "-j", "100000"),
         "--n-jobs", {"s.toml": SCN}),
    Case("sweep-n-jobs-text", ("sweep", "s.toml", "-o", "o", "--n-jobs", "many"), "--n-jobs",
         {"s.toml": SCN}),
    Case("sweep-batch-0", ("sweep", "s.toml", "-o", "o", "--batch", "0"), "--batch",
         {"s.toml": SCN}),
    Case("sweep-backend", ("sweep", "s.toml", "-o", "o", "--seeds", "0", "--backend", "mpi"),
         "--backend", {"s.toml": SCN}),
    Case("sweep-set-unknown-field",
         ("sweep", "s.toml", "-o", "o", "--seeds", "0", "--set", "sim.dtt_s=1"), "sim.dtt_s",
         {"s.toml": SCN}),
    Case("sweep-set-no-equals", ("sweep", "s.toml", "-o", "o", "--set", "sim.dt_s"), "--set",
         {"s.toml": SCN}),
    Case("sweep-set-bad-value",
         ("sweep", "s.toml", "-o", "o", "--seeds", "0", "--set", "sim.dt_s=abc"), "sim.dt_s",
         {"s.toml": SCN}),
    Case("sweep-set-huge-zone",
         ("sweep", "s.toml", "-o", "o", "--seeds", "0", "--set", "saa.zone_horizontal_nm=1e308"),
         "saa.zone_horizontal_nm", {"s.toml": SCN}),
    Case("sweep-set-deep",
         ("sweep", "s.toml", "-o", "o", "--seeds", "0", "--set", "sim.dt_s=" + "[" * 3000),
         "sim.dt_s", {"s.toml": SCN}),
    Case("sweep-duration-huge",
         ("sweep", "s.toml", "-o", "o", "--seeds", "0", "--duration-s", "1e12"), "duration_s",
         {"s.toml": SCN}),
    Case("sweep-out-is-file", ("sweep", "s.toml", "-o", "f", "--seeds", "0"), "f",
         {"s.toml": SCN, "f": "x"}),
    Case("sweep-missing-scenario", ("sweep", "nope.toml", "-o", "o"), "nope.toml"),
    Case("sweep-scheduler-loky",
         ("sweep", "s.toml", "-o", "o", "--seeds", "0", "--scheduler", "tcp://x:1"),
         "--scheduler", {"s.toml": SCN}),
    # --- run flags
    Case("run-seed-negative", ("run", "s.toml", "-o", "o", "--seed", "-3"), "sim.seed",
         {"s.toml": SCN}),
    Case("run-seed-2^64", ("run", "s.toml", "-o", "o", "--seed", str(2**64)), "seed",
         {"s.toml": SCN}),
    Case("run-record-every", ("run", "s.toml", "-o", "o", "--record-every-s", "0.5"),
         "sim.record_every_s", {"s.toml": SCN}),
    Case("run-record-every-nan", ("run", "s.toml", "-o", "o", "--record-every-s", "nan"),
         "record_every_s", {"s.toml": SCN}),
    Case("run-out-proc", ("run", "s.toml", "-o", "/proc/hasim_out"), "/proc/hasim_out",
         {"s.toml": SCN}),
    Case("run-out-is-file", ("run", "s.toml", "-o", "f"), "f", {"s.toml": SCN, "f": "x"}),
    Case("sweep-out-proc", ("sweep", "s.toml", "-o", "/proc/hasim_s", "--seeds", "0"),
         "/proc/hasim_s", {"s.toml": SCN}),
    Case("export-out-proc", ("export-scn", "s.toml", "-o", "/proc/hasim.scn"), "/proc/hasim.scn",
         {"s.toml": SCN}),
    Case("import-out-proc", ("import", "synthetic", "-o", "/proc/hasim.toml"),
         "/proc/hasim.toml"),
    Case("airspace-out-proc", ("airspace", "--pilots", "level0", "--duration-s", "10",
                               "-o", "/proc/hasim_a"), "/proc/hasim_a"),
    Case("encounters-out-proc", ("encounters", "--n", "2", "--horizons", "10",
                                 "--pairings", "L1vL0", "-o", "/proc/hasim_e"), "/proc/hasim_e"),
    Case("scripted-out-proc", ("scripted", "-o", "/proc/hasim_sc"), "/proc/hasim_sc"),
    Case("paper-out-proc", ("paper", "--quick", "-o", "/proc/hasim_p"), "/proc/hasim_p"),
    Case("study-out-proc", ("study", "responsibility", "--quick", "-o", "/proc/hasim_r"),
         "/proc/hasim_r"),
    Case("replay-out-proc", ("replay", "d", "-o", "/proc/hasim.html"), "/proc/hasim.html",
         setup=_copy("run")),
    Case("run-scenario-is-dir", ("run", "sub", "-o", "o"), "sub",
         setup=lambda r: (r / "sub").mkdir()),
    Case("run-unknown-option", ("run", "s.toml", "-o", "o", "--sped", "3"), "--sped",
         {"s.toml": SCN}),
    Case("run-missing-out", ("run", "s.toml"), "--out", {"s.toml": SCN}),
    Case("unknown-command", ("simulate", "s.toml"), "simulate", {"s.toml": SCN}),
    # --- export-scn
    Case("export-out-is-dir", ("export-scn", "s.toml", "-o", "sub"), "sub", {"s.toml": SCN},
         setup=lambda r: (r / "sub").mkdir()),
    Case("export-centre-lat", ("export-scn", "s.toml", "-o", "o.scn", "--centre-lat", "95",
                               "--centre-lon", "8"), "--centre-lat", {"s.toml": SCN}),
    Case("export-centre-nan", ("export-scn", "s.toml", "-o", "o.scn", "--centre-lat", "nan",
                               "--centre-lon", "8"), "--centre-lat", {"s.toml": SCN}),
    # --- encounters
    Case("enc-horizons-6", ("encounters", "--horizons", "6", "-o", "o"), "--horizons"),
    Case("enc-horizons-text", ("encounters", "--horizons", "far", "-o", "o"), "--horizons"),
    Case("enc-horizons-empty", ("encounters", "--horizons", "", "-o", "o"), "--horizons"),
    Case("enc-n-0", ("encounters", "--n", "0", "-o", "o"), "--n"),
    Case("enc-n-huge", ("encounters", "--n", "1000000000000", "-o", "o"), "--n"),
    Case("enc-seed-neg", ("encounters", "--seed", "-1", "-o", "o"), "--seed"),
    Case("enc-seed-2^64", ("encounters", "--seed", str(2**64), "-o", "o"), "--seed"),
    Case("enc-pairing", ("encounters", "--pairings", "L9vL0", "-o", "o"), "L9vL0"),
    Case("enc-pairing-empty", ("encounters", "--pairings", ",", "-o", "o"), "--pairings"),
    Case("enc-tcpa-text", ("encounters", "--t-cpa-s", "a-b", "-o", "o"), "--t-cpa-s"),
    Case("enc-tcpa-reversed", ("encounters", "--t-cpa-s", "150-90", "-o", "o"), "--t-cpa-s"),
    Case("enc-tcpa-nan", ("encounters", "--t-cpa-s", "nan-90", "-o", "o"), "--t-cpa-s"),
    Case("enc-min-range-neg", ("encounters", "--min-range-nm", "-1", "-o", "o"),
         "--min-range-nm"),
    Case("enc-min-range-inf", ("encounters", "--min-range-nm", "inf", "-o", "o"),
         "--min-range-nm"),
    Case("enc-workers-0", ("encounters", "--workers", "0", "-o", "o"), "--workers"),
    Case("enc-out-file", ("encounters", "--n", "2", "-o", "f"), "f", {"f": "x"}),
    # --- import opensky
    Case("os-garbage", ("import", "opensky", "a.csv", "-o", "s.toml"), "a.csv", {"a.csv": _BIN}),
    Case("os-empty", ("import", "opensky", "a.csv", "-o", "s.toml"), "a.csv", {"a.csv": ""}),
    Case("os-header-only", ("import", "opensky", "a.csv", "-o", "s.toml"), "a.csv",
         {"a.csv": CSV_HEAD}),
    Case("os-missing-column", ("import", "opensky", "a.csv", "-o", "s.toml"), "missing column",
         {"a.csv": "time,icao24\n1,abc\n"}),
    Case("os-short-row", ("import", "opensky", "a.csv", "-o", "s.toml"), "line 2",
         {"a.csv": CSV_HEAD + "1533123640,342398\n"}),
    Case("os-text-number", ("import", "opensky", "a.csv", "-o", "s.toml"), "line 2",
         {"a.csv": CSV_HEAD + CSV_ROW.replace("10363.2", "high")}),
    Case("os-unicode-digits", ("import", "opensky", "a.csv", "-o", "s.toml"), "line 2",
         {"a.csv": CSV_HEAD + CSV_ROW.replace("10363.2", "\u0661\u0662")}),
    Case("os-underscore-number", ("import", "opensky", "a.csv", "-o", "s.toml"), "line 2",
         {"a.csv": CSV_HEAD + CSV_ROW.replace("10363.2", "10_363")}),
    Case("os-inf-alt", ("import", "opensky", "a.csv", "-o", "s.toml"), "line 2",
         {"a.csv": CSV_HEAD + CSV_ROW.replace("10363.2", "inf")}),
    Case("os-huge-speed", ("import", "opensky", "a.csv", "-o", "s.toml"), "line 2",
         {"a.csv": CSV_HEAD + CSV_ROW.replace("246.7", "1e300")}),
    Case("os-lat-100", ("import", "opensky", "a.csv", "-o", "s.toml"), "line 2",
         {"a.csv": CSV_HEAD + CSV_ROW.replace("46.83", "100")}),
    Case("os-onground-text", ("import", "opensky", "a.csv", "-o", "s.toml"), "onground",
         {"a.csv": CSV_HEAD + CSV_ROW.replace("False", "maybe")}),
    Case("os-callsign-newline", ("import", "opensky", "a.csv", "-o", "s.toml"), "callsign",
         {"a.csv": CSV_HEAD + CSV_ROW.replace("VLG62VE", '"VLG\n00:00:00.00>DEL X"')}),
    Case("os-callsign-comma", ("import", "opensky", "a.csv", "-o", "s.toml"), "callsign",
         {"a.csv": CSV_HEAD + CSV_ROW.replace("VLG62VE", '"VL,G"')}),
    Case("os-icao-space", ("import", "opensky", "a.csv", "-o", "s.toml"), "icao24",
         {"a.csv": CSV_HEAD + CSV_ROW.replace("342398", "34 23")}),
    Case("os-icao-long", ("import", "opensky", "a.csv", "-o", "s.toml"), "icao24",
         {"a.csv": CSV_HEAD + CSV_ROW.replace("342398", "a" * 40)}),
    Case("os-duplicate-header", ("import", "opensky", "a.csv", "-o", "s.toml"), "twice",
         {"a.csv": CSV_HEAD.replace("callsign", "lat") + CSV_ROW}),
    Case("os-time-nan", ("import", "opensky", "a.csv", "-o", "s.toml", "--time", "nan"),
         "--time", {"a.csv": CSV_HEAD + CSV_ROW + CSV_ROW2}),
    Case("os-time-inf", ("import", "opensky", "a.csv", "-o", "s.toml", "--time", "inf"),
         "--time", {"a.csv": CSV_HEAD + CSV_ROW + CSV_ROW2}),
    Case("os-time-1e20", ("import", "opensky", "a.csv", "-o", "s.toml", "--time", "1e20"),
         "--time", {"a.csv": CSV_HEAD + CSV_ROW + CSV_ROW2}),
    Case("os-time-negative", ("import", "opensky", "a.csv", "-o", "s.toml", "--time", "-5"),
         "--time", {"a.csv": CSV_HEAD + CSV_ROW + CSV_ROW2}),
    Case("os-box-zero", ("import", "opensky", "a.csv", "-o", "s.toml", "--box-width-km", "0"),
         "--box-width-km", {"a.csv": CSV_HEAD + CSV_ROW + CSV_ROW2}),
    Case("os-box-nan", ("import", "opensky", "a.csv", "-o", "s.toml", "--box-length-km", "nan"),
         "--box-length-km", {"a.csv": CSV_HEAD + CSV_ROW + CSV_ROW2}),
    Case("os-max-age-neg", ("import", "opensky", "a.csv", "-o", "s.toml", "--max-age-s", "-1"),
         "--max-age-s", {"a.csv": CSV_HEAD + CSV_ROW + CSV_ROW2}),
    Case("os-duration-zero", ("import", "opensky", "a.csv", "-o", "s.toml", "--duration-s", "0"),
         "--duration-s", {"a.csv": CSV_HEAD + CSV_ROW + CSV_ROW2}),
    Case("os-centre-lat", ("import", "opensky", "a.csv", "-o", "s.toml", "--centre-lat", "91",
                           "--centre-lon", "8"), "--centre-lat",
         {"a.csv": CSV_HEAD + CSV_ROW + CSV_ROW2}),
    Case("os-pilot", ("import", "opensky", "a.csv", "-o", "s.toml", "--pilot", "level9"),
         "pilot", {"a.csv": CSV_HEAD + CSV_ROW + CSV_ROW2}),
    Case("os-name-newline", ("import", "opensky", "a.csv", "-o", "s.toml", "--name", "a\nb"),
         "name", {"a.csv": CSV_HEAD + CSV_ROW + CSV_ROW2}),
    Case("os-out-exists", ("import", "opensky", "a.csv", "-o", "s.toml"), "exists",
         {"a.csv": CSV_HEAD + CSV_ROW + CSV_ROW2, "s.toml": "x"}),
    Case("os-parquet-garbage", ("import", "opensky", "a.parquet", "-o", "s.toml"), "a.parquet",
         {"a.parquet": _BIN}),
    Case("os-parquet-empty", ("import", "opensky", "a.parquet", "-o", "s.toml"), "a.parquet",
         {"a.parquet": b""}),
    Case("os-parquet-truncated", ("import", "opensky", "a.parquet", "-o", "s.toml"), "a.parquet",
         setup=lambda r: (r / "a.parquet").write_bytes(_good_parquet()[:-40])),
    Case("os-parquet-dir", ("import", "opensky", "a.parquet", "-o", "s.toml"), "a.parquet",
         setup=lambda r: (r / "a.parquet").mkdir()),
    Case("os-parquet-bool-lat", ("import", "opensky", "a.parquet", "-o", "s.toml"), "lat",
         setup=lambda r: (r / "a.parquet").write_bytes(_parquet({
             "time": [1.0], "icao24": ["abc"], "lat": [True], "lon": [8.0],
             "baroaltitude": [1e4], "velocity": [200.0], "heading": [0.0], "vertrate": [0.0],
             "onground": [False]}))),
    Case("os-parquet-missing", ("import", "opensky", "a.parquet", "-o", "s.toml"),
         "missing column", setup=lambda r: (r / "a.parquet").write_bytes(
             _parquet({"time": [1.0], "icao24": ["abc"]}))),
    # --- import scn
    Case("scn-fl-superscript", ("import", "scn", "a.scn", "-o", "s.toml"), "line 1",
         {"a.scn": _SCN_OK.replace("FL200", "FL\u00b2\u00b2\u00b2")}),
    Case("scn-fl-arabic", ("import", "scn", "a.scn", "-o", "s.toml"), "line 1",
         {"a.scn": _SCN_OK.replace("FL200", "FL\u0662\u0660\u0660")}),
    Case("scn-lat-unicode", ("import", "scn", "a.scn", "-o", "s.toml"), "line 1",
         {"a.scn": _SCN_OK.replace("46.5", "\u0664\u0666")}),
    Case("scn-lat-nan", ("import", "scn", "a.scn", "-o", "s.toml"), "line 1",
         {"a.scn": _SCN_OK.replace("46.5", "nan")}),
    Case("scn-lat-underscore", ("import", "scn", "a.scn", "-o", "s.toml"), "line 1",
         {"a.scn": _SCN_OK.replace("46.5", "4_6")}),
    Case("scn-acid-symbol", ("import", "scn", "a.scn", "-o", "s.toml"), "line 1",
         {"a.scn": _SCN_OK.replace("KLM1", "KLM<1>")}),
    Case("scn-acid-long", ("import", "scn", "a.scn", "-o", "s.toml"), "line 1",
         {"a.scn": _SCN_OK.replace("KLM1", "K" * 40)}),
    Case("scn-cre-short", ("import", "scn", "a.scn", "-o", "s.toml"), "line 1",
         {"a.scn": "00:00:00.00>CRE KLM1,A320,46.5\n"}),
    Case("scn-cre-twice", ("import", "scn", "a.scn", "-o", "s.toml"), "line 2",
         {"a.scn": _SCN_OK + _SCN_OK}),
    Case("scn-garbage", ("import", "scn", "a.scn", "-o", "s.toml"), "a.scn", {"a.scn": _BIN}),
    Case("scn-empty", ("import", "scn", "a.scn", "-o", "s.toml"), "a.scn", {"a.scn": ""}),
    Case("scn-time-unicode", ("import", "scn", "a.scn", "-o", "s.toml"), "a.scn",
         {"a.scn": _SCN_OK.replace("00:00:00.00", "\u0660\u0660:00:00")}),
    Case("scn-alt-huge", ("import", "scn", "a.scn", "-o", "s.toml"), "line 1",
         {"a.scn": _SCN_OK.replace("FL200", "1e308")}),
    Case("scn-spd-huge", ("import", "scn", "a.scn", "-o", "s.toml"), "line 1",
         {"a.scn": _SCN_OK.replace(",250", ",1e308")}),
    Case("scn-until-nan", ("import", "scn", "a.scn", "-o", "s.toml", "--until-s", "nan"),
         "--until-s", {"a.scn": _SCN_OK}),
    Case("scn-box-neg", ("import", "scn", "a.scn", "-o", "s.toml", "--box-width-km", "-3"),
         "--box-width-km", {"a.scn": _SCN_OK}),
    # --- import synthetic
    Case("syn-n-manned-3e9", ("import", "synthetic", "-o", "s.toml", "--n-manned", "3000000000"),
         "--n-manned"),
    Case("syn-n-manned-neg", ("import", "synthetic", "-o", "s.toml", "--n-manned", "-1"),
         "--n-manned"),
    Case("syn-seed-neg", ("import", "synthetic", "-o", "s.toml", "--seed", "-1"), "--seed"),
    Case("syn-seed-2^64", ("import", "synthetic", "-o", "s.toml", "--seed", str(2**64)),
         "--seed"),
    Case("syn-params-garbage", ("import", "synthetic", "-o", "s.toml", "--params", "p.toml"),
         "p.toml", {"p.toml": _BIN}),
    Case("syn-params-deep", ("import", "synthetic", "-o", "s.toml", "--params", "p.toml"),
         "p.toml", {"p.toml": "a = " + "[" * 2000 + "]" * 2000 + "\n"}),
    Case("syn-params-unknown", ("import", "synthetic", "-o", "s.toml", "--params", "p.toml"),
         "n_mannd", {"p.toml": "n_mannd = 3\n"}),
    Case("syn-params-huge-box", ("import", "synthetic", "-o", "s.toml", "--params", "p.toml"),
         "box_width_km", {"p.toml": "box_width_km = 1e308\n"}),
    Case("syn-params-n-manned", ("import", "synthetic", "-o", "s.toml", "--params", "p.toml"),
         "n_manned", {"p.toml": "n_manned = 3000000000\n"}),
    Case("syn-params-uas-count", ("import", "synthetic", "-o", "s.toml", "--params", "p.toml"),
         "uas.count", {"p.toml": "[uas]\ncount = 100000000\n"}),
    Case("syn-params-nan", ("import", "synthetic", "-o", "s.toml", "--params", "p.toml"),
         "ceiling_ft", {"p.toml": "ceiling_ft = nan\n"}),
    # --- airspace and study run configs
    Case("air-config-garbage", ("airspace", "--config", "c.toml", "-o", "o"), "c.toml",
         {"c.toml": _BIN}),
    Case("air-config-n-manned", ("airspace", "--config", "c.toml", "-o", "o"), "n_manned",
         {"c.toml": "[traffic]\nn_manned = 3000000000\n"}),
    Case("air-config-zone", ("airspace", "--config", "c.toml", "-o", "o"), "zone_horizontal_nm",
         {"c.toml": "[saa]\nzone_horizontal_nm = 1e308\n"}),
    Case("air-config-zone-tiny", ("airspace", "--config", "c.toml", "-o", "o"),
         "zone_vertical_ft", {"c.toml": "[saa]\nzone_vertical_ft = 1e-300\n"}),
    Case("air-config-duration", ("airspace", "--config", "c.toml", "-o", "o"), "duration_s",
         {"c.toml": "duration_s = 1e12\n"}),
    Case("air-config-shares", ("airspace", "--config", "c.toml", "-o", "o"), "shares",
         {"c.toml": "[levels]\nshares = [0.5, 0.5, 0.5]\n"}),
    Case("air-seed-neg", ("airspace", "--seed", "-1", "-o", "o"), "seed"),
    Case("air-duration-huge", ("airspace", "--duration-s", "1e12", "-o", "o"), "duration"),
    Case("air-duration-nan", ("airspace", "--duration-s", "nan", "-o", "o"), "duration"),
    Case("air-mode", ("airspace", "--responsibility", "nobody", "-o", "o"), "nobody"),
    Case("air-resolver", ("airspace", "--resolver", "tcas", "-o", "o"), "tcas"),
    Case("air-record-every", ("airspace", "--record-every-s", "0", "-o", "o"), "record_every"),
    Case("study-seeds-huge", ("study", "responsibility", "--seeds", "0-99999999999", "-o", "o"),
         "--seeds"),
    Case("study-n-jobs-0", ("study", "responsibility", "--quick", "--n-jobs", "0", "-o", "o"),
         "--n-jobs"),
    Case("study-preset", ("study", "responsibility", "--preset", "fast", "-o", "o"), "--preset"),
    Case("study-modes", ("study", "responsibility", "--modes", "manned,robot", "-o", "o"),
         "robot"),
    Case("study-resolvers", ("study", "responsibility", "--resolvers", ",", "-o", "o"),
         "--resolvers"),
    Case("study-set-mode", ("study", "responsibility", "--set", "mode=manned", "-o", "o"),
         "mode"),
    Case("study-set-lookahead",
         ("study", "responsibility", "--quick", "--set", "saa.lookahead_s=-1", "-o", "o"),
         "lookahead_s"),
    Case("study-one-at-a-time-missing",
         ("study", "responsibility", "--quick", "--set", "traffic.floor_ft=100",
          "--one-at-a-time", "--set", "saa.zone_vertical_ft=900", "-o", "o"),
         "saa.zone_vertical_ft"),
    Case("study-set-lookahead-tiny",  # refused when planned, not run by run
         ("study", "responsibility", "--quick", "--set", "saa.lookahead_s=0.5", "-o", "o"),
         "saa.lookahead_s"),
    Case("study-set-zone-huge",
         ("study", "responsibility", "--quick", "--set", "saa.zone_horizontal_nm=80", "-o", "o"),
         "saa.zone_horizontal_nm"),
    Case("study-duration", ("study", "responsibility", "--duration-s", "0", "-o", "o"),
         "duration_s"),
    Case("study-config-deep", ("study", "responsibility", "--config", "c.toml", "-o", "o"),
         "c.toml", {"c.toml": "a = " + "{b = " * 2000 + "1" + "}" * 2000 + "\n"}),
    Case("study-config-missing", ("study", "responsibility", "--config", "no.toml", "-o", "o"),
         "no.toml"),
    Case("study-pilots", ("study", "responsibility", "--pilots", "human", "-o", "o"), "human"),
    # --- paper and results-doc
    Case("paper-out-file", ("paper", "--quick", "-o", "f"), "--out", {"f": "x"}),
    Case("paper-n-jobs-0", ("paper", "--quick", "-o", "p", "--n-jobs", "0"), "--n-jobs"),
    Case("results-doc-nothing", ("results-doc",), "results-doc"),
    Case("results-doc-empty-dir", ("results-doc", "--paper", "e", "--docs-dir", "docs"), "e",
         setup=lambda r: (r / "e").mkdir()),
    Case("results-doc-encounters-garbage",
         ("results-doc", "--encounters", "e", "--docs-dir", "docs"), "summary.json",
         setup=lambda r: ((r / "e").mkdir(), (r / "e" / "summary.json").write_bytes(_BIN))),
    # --- results on study directories
    Case("results-not-a-study", ("results", "e"), "e", setup=lambda r: (r / "e").mkdir()),
    Case("results-missing", ("results", "nope"), "nope"),
    Case("results-garbage-run", ("results", "d"), "runs/",
         setup=_copy("study", {"results.parquet": None, "runs/*.parquet": _BIN})),
    Case("results-garbage-spec", ("results", "d"), "study.json",
         setup=_copy("study", {"study.json": b"{not json"})),
    Case("results-spec-list", ("results", "d"), "study.json",
         setup=_copy("study", {"study.json": b"[1, 2]"})),
    Case("results-figures", ("results", "d", "--figures", "nope"), "--figures",
         setup=_copy("study")),
    Case("results-format", ("results", "d", "--format", "xml"), "--format",
         setup=_copy("study")),
    # --- replay on run directories
    Case("replay-not-a-run", ("replay", "e", "-o", "r.html"), "e",
         setup=lambda r: (r / "e").mkdir()),
    Case("replay-garbage-traj", ("replay", "d", "-o", "r.html"), "trajectories.parquet",
         setup=_copy("run", {"trajectories.parquet": _BIN})),
    Case("replay-empty-traj", ("replay", "d", "-o", "r.html"), "trajectories.parquet",
         setup=_copy("run", {"trajectories.parquet": b""})),
    Case("replay-garbage-config", ("replay", "d", "-o", "r.html"), "config.toml",
         setup=_copy("run", {"config.toml": _BIN})),
    Case("replay-garbage-summary", ("replay", "d", "-o", "r.html"), "summary.json",
         setup=_copy("run", {"summary.json": b"{"})),
    Case("replay-frames", ("replay", "d", "-o", "r.html", "--max-frames", "1"), "--max-frames",
         setup=_copy("run")),
    Case("replay-world", ("replay", "d", "-o", "r.html", "--world", "7"), "--world",
         setup=_copy("run")),
    Case("replay-out-dir", ("replay", "d", "-o", "sub"), "sub",
         setup=lambda r: (_copy("run")(r), (r / "sub").mkdir())),
    # --- export
    Case("export-not-a-run", ("export", "e", "-o", "t.parquet"), "trajectories.parquet",
         setup=lambda r: (r / "e").mkdir()),
    Case("export-no-frame", ("export", "d", "-o", "t.parquet"), "no [frame]",
         setup=_copy("run")),
    Case("export-suffix", ("export", "d", "-o", "t.json"), "--out", setup=_copy("run")),
    Case("export-start", ("export", "d", "-o", "t.csv", "--start-utc", "yesterday"),
         "--start-utc", setup=_copy("run")),
    Case("export-garbage", ("export", "d", "-o", "t.csv"), "trajectories.parquet",
         setup=_copy("run", {"trajectories.parquet": _BIN})),
    # --- policy files
    Case("train-eval-n-0", ("train", "--evaluate", "--eval-n", "0"), "--eval-n"),
    Case("train-eval-n-neg", ("train", "--evaluate", "--eval-n", "-4"), "--eval-n"),
    Case("train-level-9", ("train", "--level", "9", "--horizon-nm", "10", "-o", "p"), "--level"),
    Case("train-horizon", ("train", "--level", "1", "--horizon-nm", "nan", "-o", "p"),
         "--horizon-nm"),
    Case("train-episodes", ("train", "--level", "1", "--horizon-nm", "10", "--episodes", "0",
                            "-o", "p"), "--episodes"),
    Case("train-rounds", ("train", "--level", "1", "--horizon-nm", "10", "--rounds", "-1",
                          "-o", "p"), "--rounds"),
    Case("train-seed", ("train", "--level", "1", "--horizon-nm", "10", "--seed", "-1",
                        "-o", "p"), "--seed"),
    *[
        Case(f"policy-{kind}", ("train", "--evaluate", "--eval-n", "10", "-o", "pol"),
             "level1_h10nm", setup=_policies(kind))  # type: ignore[arg-type]
        for kind in ("garbage", "truncated", "sidecar", "nan", "inf", "shape", "sizes",
                     "x_scale", "q_scale", "q_scale_huge")
    ],
]  # fmt: skip


@pytest.mark.parametrize("case", CASES, ids=lambda c: c.id)
def test_hostile_cli_input_is_a_one_line_user_error(
    case: Case, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    check_user_error(case, tmp_path, monkeypatch, capsys)


@pytest.mark.parametrize(
    "bad", [_BIN, b"", b"<dir>", None], ids=["garbage", "empty", "dir", "gone"]
)
def test_a_corrupt_results_cache_is_rebuilt_from_the_runs(
    bad: bytes | None,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    """``results.parquet`` only caches the runs' rows: a corrupt one is not trusted, the
    rows are read from ``runs/`` and the answer is the intact study's."""
    capsys.readouterr()
    assert call(["results", str(_made("study")), "-f", "csv"], tmp_path, monkeypatch) == 0
    want = capsys.readouterr().out
    _copy("study", {"results.parquet": bad})(tmp_path)
    assert call(["results", "d", "-f", "csv"], tmp_path, monkeypatch) == 0
    assert capsys.readouterr().out == want and want.count("\n") >= 2


def test_the_inputs_the_cases_break_are_accepted(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The templates are valid: each case fails because of its one change."""
    (tmp_path / "a.csv").write_text(CSV_HEAD + CSV_ROW + CSV_ROW2, encoding="utf-8")
    (tmp_path / "a.parquet").write_bytes(_good_parquet())
    (tmp_path / "a.scn").write_text(_SCN_OK, encoding="utf-8")
    for argv in (
        ["import", "opensky", "a.csv", "-o", "s1.toml"],
        ["import", "opensky", "a.parquet", "-o", "s2.toml"],
        ["import", "scn", "a.scn", "-o", "s3.toml"],
    ):
        assert call(argv, tmp_path, monkeypatch) == 0, argv
    assert call(["results", str(_made("study"))], tmp_path, monkeypatch) == 0
    assert call(["replay", str(_made("run")), "-o", "r.html"], tmp_path, monkeypatch) == 0


def test_a_run_that_cannot_fit_is_refused_before_it_runs(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """Aircraft x worlds beyond the available memory: one line with both figures."""
    monkeypatch.setattr("hasim.runner.batching._available_bytes", lambda: 100_000)
    case = Case("too-big", ("run", "s.toml", "-o", "o"), "need about", {"s.toml": SCN})
    check_user_error(case, tmp_path, monkeypatch, capsys)
    err_case = Case("too-big-2", ("run", "s.toml", "-o", "o"), "2 aircraft x 1 world(s)",
                    {"s.toml": SCN})  # fmt: skip
    check_user_error(err_case, tmp_path / "again", monkeypatch, capsys)
