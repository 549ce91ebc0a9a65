"""Backends: a real Dask ``distributed`` cluster, a local Dask cluster and Ray give the
same Parquet rows as the local process backend, bit for bit (DESIGN 10).

The cluster is started by the test on loopback: a scheduler and two workers, each
its own process (``python -m distributed.cli.dask_scheduler`` / ``dask_worker``,
no nanny, so the worker process is the one that runs the tasks); the address is
read from the scheduler file; all three are killed in teardown.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pyarrow.parquet as pq
import pytest

from hasim.runner import BackendError, RunOutcome, run_sweep
from hasim.runner.backends import THREAD_VARS, check_backend
from hasim.scenarios.loader import load_scenario
from hasim.scenarios.schema import ScenarioConfig

TINY = """\
name = "tiny"
[sim]
duration_s = 60.0
record_every_s = 10.0
[[aircraft]]
id = "uas1"
kind = "uas"
x_nm = -6.0
y_nm = 0.0
alt_ft = 20000.0
waypoints = [{ x_nm = 40.0, y_nm = 0.0, alt_ft = 20000.0 }]
[[aircraft]]
id = "m1"
kind = "manned"
x_nm = 6.0
y_nm = 0.5
alt_ft = 20000.0
speed_kt = 300.0
destination = { x_nm = -40.0, y_nm = 0.5, alt_ft = 20000.0 }
"""

SETS: dict[str, list[Any]] = {"saa.resolver": ["fasano", "mujumdar"], "saa.lookahead_s": [60, 120]}
SEEDS = [0, 1]


class Workers:
    """Observer collecting which process ran each run."""

    def __init__(self) -> None:
        self.seen: list[RunOutcome] = []

    def start(self, total: int, skipped: int) -> None:
        self.total = total

    def advance(self, outcome: RunOutcome) -> None:
        self.seen.append(outcome)


@pytest.fixture(scope="module")
def cfg(tmp_path_factory: pytest.TempPathFactory) -> ScenarioConfig:
    path = tmp_path_factory.mktemp("scen") / "tiny.toml"
    path.write_text(TINY, encoding="utf-8")
    return load_scenario(path)


@pytest.fixture(scope="module")
def local_dir(cfg: ScenarioConfig, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The reference: the same sweep in this process (n_jobs = 1)."""
    out = tmp_path_factory.mktemp("local") / "study"
    s = run_sweep(cfg, SETS, SEEDS, out, n_jobs=1, trajectories=True)
    assert s.n_done == 8 and s.n_failed == 0
    return out


def assert_same_study(a: Path, b: Path) -> None:
    ta, tb = pq.read_table(a / "results.parquet"), pq.read_table(b / "results.parquet")
    assert ta.num_rows == 8 and ta.equals(tb)
    for rid in ta.column("run_id").to_pylist():
        name = f"{rid}.parquet"
        assert (a / "runs" / name).read_bytes() == (b / "runs" / name).read_bytes()
        assert pq.read_table(a / "trajectories" / name).equals(
            pq.read_table(b / "trajectories" / name)
        )
        da = json.loads((a / "details" / f"{rid}.json").read_text())
        assert da == json.loads((b / "details" / f"{rid}.json").read_text())


@pytest.fixture(scope="module")
def dask_cluster(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[str, list[int]]]:
    """(scheduler address, worker pids) of a loopback cluster in separate processes."""
    distributed = pytest.importorskip("distributed")
    d = tmp_path_factory.mktemp("dask")
    sched_file = d / "scheduler.json"
    env = {**os.environ, **{v: "1" for v in THREAD_VARS}}
    common = ["--no-dashboard", "--host", "127.0.0.1"]
    scheduler_cmd = [sys.executable, "-m", "distributed.cli.dask_scheduler"]
    worker_cmd = [sys.executable, "-m", "distributed.cli.dask_worker"]
    procs: list[subprocess.Popen[bytes]] = []
    log = open(d / "cluster.log", "wb")  # closed in teardown
    try:
        procs.append(
            subprocess.Popen(
                [*scheduler_cmd, "--port", "0", "--scheduler-file", str(sched_file), *common],
                stdout=log,
                stderr=log,
                env=env,
            )
        )
        t_end = time.monotonic() + 60
        while not sched_file.exists() or not sched_file.read_text().strip():
            assert procs[0].poll() is None, (d / "cluster.log").read_text()
            assert time.monotonic() < t_end, "scheduler did not start"
            time.sleep(0.05)
        address = json.loads(sched_file.read_text())["address"]
        for _ in range(2):
            procs.append(
                subprocess.Popen(
                    [*worker_cmd, address, "--nthreads", "1", "--no-nanny", *common],
                    stdout=log,
                    stderr=log,
                    env=env,
                )
            )
        with distributed.Client(address, timeout="30s") as client:
            client.wait_for_workers(2, timeout=60)
        yield address, [p.pid for p in procs[1:]]
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in reversed(procs):
            try:
                p.wait(timeout=3)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
        log.close()


def test_dask_cluster_gives_the_same_rows_bit_for_bit(
    cfg: ScenarioConfig,
    local_dir: Path,
    dask_cluster: tuple[str, list[int]],
    tmp_path: Path,
) -> None:
    address, worker_pids = dask_cluster
    seen = Workers()
    out = tmp_path / "study"
    s = run_sweep(
        cfg, SETS, SEEDS, out, "dask", scheduler=address, trajectories=True, observer=seen
    )
    assert (s.n_done, s.n_failed) == (8, 0)
    # The runs were executed by the cluster's worker processes, not by this one.
    pids = {int(o.worker.rsplit(":", 1)[1]) for o in seen.seen}
    assert pids <= set(worker_pids) and os.getpid() not in pids
    assert_same_study(local_dir, out)
    # Rerunning on the cluster recomputes nothing.
    again = run_sweep(cfg, SETS, SEEDS, out, "dask", scheduler=address, trajectories=True)
    assert (again.n_skipped, again.n_done) == (8, 0)


def test_dask_local_cluster(cfg: ScenarioConfig, local_dir: Path, tmp_path: Path) -> None:
    pytest.importorskip("distributed")
    seen = Workers()
    out = tmp_path / "study"
    s = run_sweep(cfg, SETS, SEEDS, out, "dask", n_jobs=2, trajectories=True, observer=seen)
    assert (s.n_done, s.n_failed) == (8, 0)
    assert os.getpid() not in {int(o.worker.rsplit(":", 1)[1]) for o in seen.seen}
    assert_same_study(local_dir, out)


@pytest.mark.slow
def test_ray_gives_the_same_rows(cfg: ScenarioConfig, local_dir: Path, tmp_path: Path) -> None:
    pytest.importorskip("ray")
    out = tmp_path / "study"
    s = run_sweep(cfg, SETS, SEEDS, out, "ray", trajectories=True)
    assert (s.n_done, s.n_failed) == (8, 0)
    assert_same_study(local_dir, out)


def test_unreachable_scheduler_is_a_clear_error(cfg: ScenarioConfig, tmp_path: Path) -> None:
    pytest.importorskip("distributed")
    out = tmp_path / "study"
    with pytest.raises(BackendError, match="cannot connect"):
        run_sweep(cfg, SETS, SEEDS, out, "dask", scheduler="tcp://127.0.0.1:9")
    assert not out.exists()  # connected before anything is written


@pytest.mark.parametrize(("backend", "package"), [("dask", "distributed"), ("ray", "ray")])
def test_missing_backend_package_is_a_clear_error(
    backend: str, package: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    for mod in [m for m in sys.modules if m == package or m.startswith(package + ".")]:
        monkeypatch.delitem(sys.modules, mod)
    monkeypatch.setitem(sys.modules, package, None)  # "import package" raises ImportError
    with pytest.raises(BackendError, match=f"--backend {backend} needs .*pip install"):
        check_backend(backend)
