"""Memory of a run does not grow with its duration (issue 15, item 4; @slow).

A 24 h simulated run of the 191-aircraft airspace (trajectories recorded every 10 s,
compiled kernels) is sampled through the engine's progress callback: the resident set
after hour 24 may exceed the one after hour 1 by less than 50 MB. The figure is
printed (``pytest -m slow -s``) and quoted in docs/benchmarks.md.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from hasim.studies.airspace.run import parse_airspace_run
from hasim.studies.airspace.rundir import run_airspace

pytestmark = pytest.mark.slow


def _rss_mb() -> float:
    pages = int(Path("/proc/self/statm").read_text().split()[1])
    import os

    return pages * os.sysconf("SC_PAGE_SIZE") / 2**20


@pytest.mark.skipif(not Path("/proc/self/statm").is_file(), reason="needs Linux /proc")
def test_a_24_hour_airspace_run_keeps_its_memory(tmp_path: Path) -> None:
    cfg = parse_airspace_run(
        {"mode": "shared", "resolver": "fasano", "duration_s": 86400.0, "record_every_s": 10.0,
         "pilots": "level0"},
        "test",
    )  # fmt: skip
    samples: dict[int, float] = {}

    def progress(done: int, total: int) -> None:  # every 1% of the steps (dt = 1 s)
        if 1 not in samples and done >= 3600:
            samples[1] = _rss_mb()
        if done == total:
            samples[24] = _rss_mb()

    summary = run_airspace(cfg, 0, tmp_path / "run", progress=progress)
    assert summary["duration_s"] == 86400.0
    assert 1 in samples and 24 in samples, sorted(samples)
    growth = samples[24] - samples[1]
    print(f"RSS after hour 1 {samples[1]:.1f} MB, at hour 24 {samples[24]:.1f} MB, "
          f"growth {growth:.1f} MB")  # fmt: skip
    assert growth < 50.0
    assert (tmp_path / "run" / "trajectories.parquet").stat().st_size > 0
