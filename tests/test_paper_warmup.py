"""The background compilation of ``hasim paper`` (hasim.studies.paper.warmup)."""

from __future__ import annotations

from hasim.studies.airspace.run import parse_airspace_run
from hasim.studies.paper.run import PaperPlan
from hasim.studies.paper.warmup import (
    WARMUP_DURATION_S,
    start_warmup,
    stop_warmup,
    warmup_configs,
)


def test_warmup_configs_cover_the_later_stages() -> None:
    """One config per resolver of the plan and one with DO-365 alerting and daa_bands,
    all valid, short, compiled, without recording (the batch path)."""
    plan = PaperPlan()
    cfgs = warmup_configs(plan.airspace, plan.resolvers)
    assert [c["resolver"] for c in cfgs] == [*plan.resolvers, "daa_bands"]
    assert [("daa" in c) for c in cfgs] == [False] * len(plan.resolvers) + [True]
    for data in cfgs:
        cfg = parse_airspace_run(data, "test")
        assert cfg.kernels == "compiled"
        assert cfg.duration_s == WARMUP_DURATION_S
        assert "record_every_s" not in data


def test_warmup_process_ends_cleanly_and_swallows_bad_configs() -> None:
    """The process starts and ends by itself (exit code 0) with nothing to do and with a
    config that does not parse (the stages then compile as before); stopping an ended or
    missing process is a no-op."""
    for configs in ([], [{"mode": "nonsense"}]):
        proc = start_warmup(configs)
        assert proc is not None
        proc.join(timeout=120)
        assert proc.exitcode == 0
        stop_warmup(proc)
    stop_warmup(None)
