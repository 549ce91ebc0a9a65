"""Where a result came from: the hasim version and the git commit of the source.

Recorded in the sidecar of every trained policy and in ``paper.json``, so that a
figure can be traced back to the code that made it.
"""

from __future__ import annotations

import functools
import subprocess
from pathlib import Path

from hasim import __version__

__all__ = ["code_version"]


@functools.lru_cache(maxsize=1)
def code_version() -> dict[str, str | None]:
    """hasim's version and, when run from a git checkout, ``git describe --always --dirty``."""
    here = Path(__file__).resolve().parent
    describe: str | None = None
    try:
        out = subprocess.run(
            ["git", "describe", "--always", "--dirty", "--tags"],
            cwd=here,
            capture_output=True,
            text=True,
            timeout=10,
            check=False,
        )
        if out.returncode == 0 and out.stdout.strip():
            describe = out.stdout.strip()
    except (OSError, subprocess.SubprocessError):
        describe = None
    return {"hasim": __version__, "git_describe": describe}
