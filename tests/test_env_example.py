"""examples/train_nfq_env.py (docs/env.md) runs: NFQ through the Gymnasium environment."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("gymnasium")

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "train_nfq_env.py"


def test_the_training_example_runs_and_scores_on_held_out_encounters() -> None:
    args = ["--rounds", "2", "--episodes", "4", "--nfq-per-round", "1", "--eval", "6"]
    out = subprocess.run(
        [sys.executable, str(EXAMPLE), *args], capture_output=True, text=True, check=True
    ).stdout
    rounds = re.findall(r"^round (\d+): (\d+) transitions, (\d+) patterns$", out, re.M)
    assert [r[0] for r in rounds] == ["1", "2"]
    assert int(rounds[1][1]) > int(rounds[0][1]) > 0  # every episode's transitions kept
    rates = dict(re.findall(r"held-out encounters, (.+): ([\d.]+)%$", out, re.M))
    assert set(rates) == {"straight (level 0)", "trained here (NFQ)", "shipped level 1"}
    # every random encounter is a conflict: flying straight always loses separation
    assert rates["straight (level 0)"] == "100.0"
    assert all(0.0 <= float(v) <= 100.0 for v in rates.values())
