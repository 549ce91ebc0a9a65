"""The shipped policies can be rebuilt: clean provenance, and bit-identical retraining.

Every sidecar names the commit the policy was trained from, and that commit was clean
(``git describe`` without ``-dirty``), so anyone can check it out. The @slow test
retrains one shipped policy with the shipped configuration and compares the weights
bit for bit (``pytest -m slow tests/test_policy_rebuild.py``).
"""

from __future__ import annotations

import json
import re
import subprocess
from pathlib import Path

import numpy as np
import pytest

from hasim.pilots.policy_store import (
    SHIPPED_HORIZONS_NM,
    SHIPPED_LEVELS,
    load_policy,
    policies_dir,
    policy_filename,
)

ROOT = Path(__file__).resolve().parents[1]


def _meta(level: int, horizon_nm: float) -> dict:  # type: ignore[type-arg]
    d = policies_dir()
    name = policy_filename(level, horizon_nm)[:-4] + ".json"
    return json.loads(d.joinpath(name).read_text(encoding="utf-8"))["meta"]


def _has_full_history() -> bool:
    """A git checkout (not an sdist, not a shallow clone) is at ROOT."""
    git = subprocess.run(
        ["git", "rev-parse", "--is-shallow-repository"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=False,
    )
    return git.returncode == 0 and git.stdout.strip() == "false"


@pytest.mark.parametrize("level", SHIPPED_LEVELS)
@pytest.mark.parametrize("horizon_nm", SHIPPED_HORIZONS_NM)
def test_sidecar_names_a_clean_commit(level: int, horizon_nm: float) -> None:
    ver = _meta(level, horizon_nm)["code_version"]
    describe = ver["git_describe"]
    assert describe is not None and not describe.endswith("-dirty"), describe
    sha = describe.rsplit("-g", 1)[-1]
    assert re.fullmatch(r"[0-9a-f]{7,40}", sha), describe
    if _has_full_history():  # a checkout with history: the commit must be in it
        git = subprocess.run(
            ["git", "cat-file", "-t", sha], cwd=ROOT, capture_output=True, text=True, check=False
        )
        assert git.returncode == 0 and git.stdout.strip() == "commit", describe


@pytest.mark.slow
def test_retraining_reproduces_a_shipped_policy_bit_for_bit(tmp_path: Path) -> None:
    from hasim.pilots.training.blas import limit_blas_threads
    from hasim.pilots.training.jobs import shipped_config, train_and_save

    limit_blas_threads(1)
    level, h = 2, 10.0  # level 2: trained against the shipped level-1 policy
    meta = _meta(level, h)
    cfg = shipped_config(level, h, int(meta["seed"]))
    assert cfg.to_json() == meta["training_config"]
    path = train_and_save(cfg, tmp_path, opponent=load_policy(1, h))
    got = np.load(path, allow_pickle=False)
    want = np.load(Path(str(policies_dir())) / policy_filename(level, h), allow_pickle=False)
    np.testing.assert_array_equal(got["sizes"], want["sizes"])
    assert got["params"].tobytes() == want["params"].tobytes()
