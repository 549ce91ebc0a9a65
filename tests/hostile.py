"""Helpers of the bad-input corpus (issue 15, item 6): run the real CLI in-process on a
hostile input and check that it fails as a user mistake should.

A case is the CLI arguments plus the files it needs (written into a fresh directory,
the working directory of the call). :func:`check_user_error` asserts: exit code 2,
stdout empty, stderr exactly one line ``error: ...`` that contains the expected
fragment (the field, flag or line), and no file or directory created or changed
beside the inputs. Any exception other than the CLI's exit is a traceback: the test
fails with it.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pytest

from hasim.cli.main import main

GOOD: dict[str, Any] = {
    "name": "hostile",
    "sim": {"duration_s": 60.0, "seed": 1, "dt_s": 1.0},
    "saa": {"resolver": "fasano"},
    "aircraft": [
        {
            "id": "uas1",
            "kind": "uas",
            "x_nm": -5.0,
            "y_nm": 0.0,
            "alt_ft": 20000.0,
            "speed_kt": 340.0,
            "waypoints": [{"x_nm": 20.0, "y_nm": 0.0, "alt_ft": 20000.0}],
        },
        {
            "id": "manned1",
            "kind": "manned",
            "x_nm": 5.0,
            "y_nm": 0.0,
            "alt_ft": 20000.0,
            "speed_kt": 300.0,
            "destination": {"x_nm": -20.0, "y_nm": 0.0, "alt_ft": 20000.0},
        },
    ],
}
"""A valid two-aircraft scenario (a UAS and a manned aircraft head on, 60 s)."""


@dataclass(frozen=True)
class Case:
    """One hostile input.

    Attributes:
        id: the test id.
        argv: the CLI arguments (paths relative to the case directory).
        expect: a fragment the one-line message must contain (the field, flag or line).
        files: file name -> content (text, or bytes) written before the call.
        setup: called with the case directory after the files are written (to build
            study directories and the like); what it creates counts as input.
    """

    id: str
    argv: tuple[str, ...]
    expect: str
    files: Mapping[str, str | bytes] = field(default_factory=dict)
    setup: Callable[[Path], None] | None = None


def _snapshot(root: Path) -> dict[str, tuple[int, int]]:
    out = {}
    for dirpath, dirnames, filenames in os.walk(root):
        for name in dirnames + filenames:
            p = Path(dirpath) / name
            st = p.lstat()
            out[str(p.relative_to(root))] = (st.st_size, st.st_mtime_ns)
    return out


def write_inputs(case: Case, root: Path) -> None:
    """Write the case's files into ``root`` and run its setup."""
    root.mkdir(parents=True, exist_ok=True)
    for name, content in case.files.items():
        path = root / name
        path.parent.mkdir(parents=True, exist_ok=True)
        if isinstance(content, bytes):
            path.write_bytes(content)
        else:
            path.write_text(content, encoding="utf-8")
    if case.setup is not None:
        case.setup(root)


def call(argv: tuple[str, ...] | list[str], root: Path, monkeypatch: pytest.MonkeyPatch) -> int:
    """Run the CLI in ``root``; returns the exit code."""
    monkeypatch.chdir(root)
    try:
        main(list(argv))
    except SystemExit as exc:
        return exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
    return 0


def run_case(case: Case, root: Path, monkeypatch: pytest.MonkeyPatch) -> tuple[int, Path]:
    """Write the case's inputs into ``root`` and run the CLI there; returns the exit code."""
    write_inputs(case, root)
    return call(case.argv, root, monkeypatch), root


def check_user_error(
    case: Case, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """Run ``case`` and assert the behaviour of a user mistake (module docstring)."""
    root = tmp_path / "case"
    write_inputs(case, root)
    before = _snapshot(root)
    capsys.readouterr()
    code = call(case.argv, root, monkeypatch)
    out, err = capsys.readouterr()
    assert code == 2, f"exit {code}; stderr: {err!r}; stdout: {out[:300]!r}"
    assert out == "", out[:300]
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("error: "), lines[0]
    assert "Traceback" not in err
    assert case.expect in lines[0], f"{case.expect!r} not in {lines[0]!r}"
    assert _snapshot(root) == before, "the failed command wrote or changed a file"
