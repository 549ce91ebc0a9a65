"""A sweep killed with SIGKILL part-way resumes to the results of an uninterrupted one.

The sweep runs as a real ``hasim sweep`` process (loky, two workers). It is killed
twice: first one worker process (the parent must stop with exit code 1 and keep
what is done), then, on the rerun, the whole process group at once (parent and
workers, as a machine losing power would). A last rerun (in this process) completes
the study. Then:
every planned run appears exactly once, no temporary or partial file is left, every
file reads back, and the rows, result files and trajectories equal those of an
uninterrupted sweep, bit for bit.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from hasim.runner import plan_sweep, run_sweep
from hasim.runner.results import aggregate
from hasim.scenarios.loader import load_scenario

pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals")

SCENARIO = """\
name = "kill"
[sim]
duration_s = 60.0
record_every_s = 10.0
[[aircraft]]
id = "uas1"
kind = "uas"
x_nm = -8.0
y_nm = 0.0
alt_ft = 20000.0
waypoints = [{ x_nm = 40.0, y_nm = 0.0, alt_ft = 20000.0 }]
[[aircraft]]
id = "m1"
kind = "manned"
x_nm = 8.0
y_nm = 0.3
alt_ft = 20000.0
speed_kt = 300.0
destination = { x_nm = -40.0, y_nm = 0.3, alt_ft = 20000.0 }
"""

APP = """\
import typer
from hasim.cli import results, sweep

app = typer.Typer()


@app.callback()
def _root() -> None:
    pass


sweep.register(app)
results.register(app)
app()
"""

SETS = {"saa.resolver": ["fasano", "mujumdar"]}
SEEDS = "0-11"


def _rows(out: Path) -> int:
    d = out / "runs"
    return len(list(d.glob("*.parquet"))) if d.is_dir() else 0


def _start(tmp: Path, out: Path) -> subprocess.Popen[bytes]:
    args = [sys.executable, str(tmp / "app.py"), "sweep", str(tmp / "kill.toml")]
    args += ["--set", "saa.resolver=fasano,mujumdar", "--seeds", SEEDS, "--out", str(out)]
    args += ["--trajectories", "--n-jobs", "2"]
    log = open(tmp / "sweep.log", "ab")  # closed with the process
    return subprocess.Popen(args, stdout=log, stderr=log, start_new_session=True)


def _wait_rows(proc: subprocess.Popen[bytes], out: Path, n: int, timeout: float = 60) -> None:
    t_end = time.monotonic() + timeout
    while _rows(out) < n:
        assert proc.poll() is None, "the sweep ended before it could be killed"
        assert time.monotonic() < t_end, "the sweep made no progress"
        time.sleep(0.005)


def _children(pid: int) -> list[int]:
    kids: list[int] = []
    for task in Path(f"/proc/{pid}/task").iterdir():
        try:
            kids += [int(c) for c in (task / "children").read_text().split()]
        except OSError:  # a thread that just ended
            continue
    return kids


def _cmdline(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode()
    except OSError:  # a process that just ended
        return ""


def _kill_group(proc: subprocess.Popen[bytes]) -> None:
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    proc.wait(timeout=30)


def _all_files(root: Path) -> list[Path]:
    return sorted(p for p in root.rglob("*") if p.is_file())


@pytest.mark.skipif(not Path("/proc/self/task").is_dir(), reason="needs Linux /proc")
def test_sigkill_then_rerun_equals_uninterrupted(tmp_path: Path) -> None:
    (tmp_path / "kill.toml").write_text(SCENARIO, encoding="utf-8")
    (tmp_path / "app.py").write_text(APP, encoding="utf-8")
    cfg = load_scenario(tmp_path / "kill.toml")
    seeds = list(range(12))
    plan = plan_sweep(cfg, SETS, seeds, trajectories=True)
    ids = {r.run_id for r in plan.runs}
    total = len(ids)
    out = tmp_path / "study"

    # 1. SIGKILL one loky worker: the parent stops by itself (exit 1), keeping what is done.
    proc = _start(tmp_path, out)
    try:
        _wait_rows(proc, out, 3)
        workers = [c for c in _children(proc.pid) if "popen_loky" in _cmdline(c)]
        assert workers, "no loky worker found"
        os.kill(workers[0], signal.SIGKILL)
        code = proc.wait(timeout=60)
    finally:
        _kill_group(proc)
    log = (tmp_path / "sweep.log").read_text()
    assert code == 1, log
    assert "rerun the same command to resume" in log
    after_first = _rows(out)
    assert 3 <= after_first < total

    # 2. Rerun, then SIGKILL the whole process group (parent and workers) part-way.
    proc = _start(tmp_path, out)
    try:
        _wait_rows(proc, out, after_first + 3)
    finally:
        _kill_group(proc)
    after_second = _rows(out)
    assert after_first + 3 <= after_second < total, "killed too late to test anything"
    # The interrupted study can be inspected: complete and pending runs per combination.
    groups = aggregate(out, ["los_events"])
    assert sum(g.n_runs for g in groups) == after_second
    assert sum(g.n_pending for g in groups) == total - after_second
    assert all(g.n_failed == 0 for g in groups)
    # A write cut short leaves only a temporary file; plant one as such a kill would.
    stale = out / "runs" / f".{plan.runs[-1].run_id}.parquet.deadbeef.tmp"
    stale.write_bytes(b"PAR1 truncated")

    # 3. Rerun to the end (the Python API in this process: same spec as the command line).
    done = run_sweep(cfg, SETS, seeds, out, n_jobs=1, trajectories=True)
    assert done.n_skipped == after_second
    assert done.n_skipped + done.n_done == total and done.n_failed == 0

    # Every run exactly once; no temporary or partial file; everything reads back.
    files = _all_files(out)
    assert not [p for p in files if p.name.endswith(".tmp")]
    assert {p.stem for p in (out / "runs").iterdir()} == ids
    assert {p.stem for p in (out / "trajectories").iterdir()} == ids
    assert {p.stem for p in (out / "details").iterdir()} == ids
    assert not any((out / "failed").iterdir())
    for rid in ids:
        assert pq.read_table(out / "runs" / f"{rid}.parquet").num_rows == 1
        json.loads((out / "details" / f"{rid}.json").read_text())
    results = pq.read_table(out / "results.parquet")
    assert results.column("run_id").to_pylist() == sorted(ids)

    # The same as an uninterrupted sweep, bit for bit.
    ref_dir = tmp_path / "reference"
    ref = run_sweep(cfg, SETS, seeds, ref_dir, n_jobs=1, trajectories=True)
    assert ref.n_done == total
    assert pq.read_table(ref_dir / "results.parquet").equals(results)
    for sub in ("runs", "trajectories"):
        for rid in ids:
            name = f"{rid}.parquet"
            a = pq.read_table(out / sub / name)
            b = pq.read_table(ref_dir / sub / name)
            assert a.equals(b), (sub, rid)
    for rid in ids:
        assert (out / "runs" / f"{rid}.parquet").read_bytes() == (
            ref_dir / "runs" / f"{rid}.parquet"
        ).read_bytes()
