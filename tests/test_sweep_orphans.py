"""Sweeps own their workers (issue 15, item 5).

* Killing **only the parent** of a running ``hasim sweep`` (SIGKILL to its pid, not its
  process group) takes its loky workers with it: they are gone within a second and no
  file of the study directory changes after that; a resume then completes the study.
* A sweep into a directory where a worker of an earlier sweep still holds
  ``.workers.lock`` is refused (exit 2, one line, nothing written).
"""

from __future__ import annotations

import fcntl
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from hasim.runner import run_sweep
from hasim.runner.ownership import WATCH_PERIOD_S, WORKERS_LOCK
from hasim.scenarios.loader import load_scenario
from test_sweep_kill import APP, SCENARIO, _children, _cmdline, _kill_group, _rows, _wait_rows

pytestmark = pytest.mark.skipif(
    sys.platform == "win32" or not Path("/proc/self/task").is_dir(), reason="needs Linux /proc"
)

SEEDS = "0-31"


def _start(tmp: Path, out: Path) -> subprocess.Popen[bytes]:
    args = [sys.executable, str(tmp / "app.py"), "sweep", str(tmp / "kill.toml")]
    args += ["--seeds", SEEDS, "--out", str(out), "--n-jobs", "2", "--batch", "1"]
    log = open(tmp / "sweep.log", "ab")  # closed with the process
    return subprocess.Popen(args, stdout=log, stderr=log, start_new_session=True)


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().split()[2]
    except OSError:
        return False
    return state != "Z"


def _snapshot(root: Path) -> dict[str, tuple[int, int]]:
    out = {}
    for p in sorted(root.rglob("*")):
        if p.is_file() and p.name != WORKERS_LOCK:
            st = p.stat()
            out[str(p.relative_to(root))] = (st.st_size, st.st_mtime_ns)
    return out


def test_killing_only_the_parent_stops_its_workers(tmp_path: Path) -> None:
    (tmp_path / "kill.toml").write_text(
        SCENARIO.replace("duration_s = 60.0", "duration_s = 900.0"), encoding="utf-8"
    )
    (tmp_path / "app.py").write_text(APP, encoding="utf-8")
    out = tmp_path / "study"
    proc = _start(tmp_path, out)
    try:
        _wait_rows(proc, out, 2)
        workers = [c for c in _children(proc.pid) if "popen_loky" in _cmdline(c)]
        assert len(workers) == 2, "two loky workers expected"
        os.kill(proc.pid, signal.SIGKILL)  # the parent only: the workers are not signalled
        t_kill = time.monotonic()
        while any(_alive(w) for w in workers):
            assert time.monotonic() - t_kill < 10 * WATCH_PERIOD_S + 5, "a worker outlived it"
            time.sleep(0.02)
        gone_after = time.monotonic() - t_kill
        before = _snapshot(out)
        time.sleep(3.0)  # anything still writing would show now
        assert _snapshot(out) == before, "a file changed after the workers were gone"
    finally:
        _kill_group(proc)
    assert gone_after < 2.0, f"workers took {gone_after:.2f} s to stop"
    done_rows = _rows(out)
    assert 2 <= done_rows < 32, "killed too late to test anything"
    # the resume is not refused (nobody holds the directory) and completes the study
    cfg = load_scenario(tmp_path / "kill.toml")
    res = run_sweep(cfg, {}, list(range(32)), out, n_jobs=1)
    assert res.n_skipped == done_rows and res.n_skipped + res.n_done == 32 and res.n_failed == 0
    assert not [p for p in out.rglob("*.tmp")]


def test_a_resume_refuses_while_a_worker_holds_the_directory(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    from hostile import call

    (tmp_path / "kill.toml").write_text(SCENARIO, encoding="utf-8")
    out = tmp_path / "study"
    cfg = load_scenario(tmp_path / "kill.toml")
    run_sweep(cfg, {}, [0, 1, 2, 3], out, n_jobs=1)
    for p in sorted((out / "runs").glob("*.parquet"))[:2]:
        p.unlink()  # two runs to resume
    capsys.readouterr()
    with open(out / WORKERS_LOCK, "ab") as fh:
        fcntl.flock(fh.fileno(), fcntl.LOCK_SH)  # as a worker of an earlier sweep does
        before = _snapshot(out)
        argv = ["sweep", str(tmp_path / "kill.toml"), "--seeds", "0-3", "--out", str(out)]
        assert call(argv, tmp_path, monkeypatch) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "workers of an earlier sweep are still running" in err[0]
        assert _snapshot(out) == before
    # released: the same command now runs
    assert call(argv, tmp_path, monkeypatch) == 0
    assert _rows(out) == 4
