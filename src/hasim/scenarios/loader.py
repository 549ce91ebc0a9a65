"""Load and validate scenario files; apply dotted-path overrides (DESIGN 9, 11).

Every failure becomes a :class:`ScenarioError` whose message is one line naming
the file, the field (``aircraft[1].speed_kt``) and the problem, so the CLI can
print it as ``error: ...`` with exit code 2 and no traceback.
"""

from __future__ import annotations

import copy
import difflib
import re
import tomllib
import types
import typing
from collections.abc import Mapping
from pathlib import Path
from typing import Any, TypeVar

from pydantic import BaseModel, ValidationError

from hasim.io import UserError
from hasim.scenarios.fields import FieldError
from hasim.scenarios.schema import ScenarioConfig

__all__ = [
    "MAX_TOML_BYTES",
    "MAX_TOML_DEPTH",
    "ScenarioError",
    "apply_overrides",
    "format_loc",
    "load_scenario",
    "loads_toml",
    "parse_scenario",
    "read_toml",
    "split_path",
    "validate_model",
]

_MAX_INPUT_REPR = 60
M = TypeVar("M", bound=BaseModel)


class ScenarioError(UserError, ValueError):
    """A scenario that cannot be used: ``<source>: <field>: <problem>`` on one line.

    Attributes:
        source: the file (or ``override``) the problem comes from.
        field: dotted field path such as ``aircraft[1].speed_kt`` ("" for the whole file).
        problem: what is wrong.
    """

    def __init__(self, source: str, field: str, problem: str) -> None:
        self.source = source
        self.field = field
        self.problem = " ".join(problem.split())  # one line, whatever the cause said
        head = f"{source}: {field}" if field else source
        super().__init__(f"{head}: {self.problem}")


def format_loc(loc: tuple[int | str, ...]) -> str:
    """A pydantic ``loc`` as a path: ``('aircraft', 1, 'speed_kt')`` -> ``aircraft[1].speed_kt``."""
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += f".{part}" if out else str(part)
    return out


def _join(base: str, rel: str) -> str:
    if not base:
        return rel
    return base + rel if rel.startswith("[") else f"{base}.{rel}"


def _model_at(root: type[BaseModel], loc: tuple[int | str, ...]) -> type[BaseModel] | None:
    """The model class under ``root`` that owns the fields at ``loc`` (list indices skipped)."""
    model: type[BaseModel] = root
    for part in loc:
        if isinstance(part, int):
            continue
        field = model.model_fields.get(part)
        if field is None:
            return None
        inner = _inner_model(field.annotation)
        if inner is None:
            return None
        model = inner
    return model


def _inner_model(annotation: Any) -> type[BaseModel] | None:
    """The model inside ``M``, ``M | None`` or ``list[M] | None``, else None."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    origin = typing.get_origin(annotation)
    if origin in (typing.Union, types.UnionType, list):
        for arg in typing.get_args(annotation):
            found = _inner_model(arg)
            if found is not None:
                return found
    return None


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= _MAX_INPUT_REPR else text[: _MAX_INPUT_REPR - 3] + "..."


def _first_error(exc: ValidationError, root: type[BaseModel]) -> tuple[str, str]:
    """(field path, problem) of the first error of validating a ``root`` model."""
    err = exc.errors(include_url=False)[0]
    loc = tuple(err["loc"])
    field = format_loc(loc)
    kind = err["type"]
    cause = (err.get("ctx") or {}).get("error")
    if isinstance(cause, FieldError):
        return _join(field, cause.field), str(cause)
    if kind == "extra_forbidden":
        owner = _model_at(root, loc[:-1])
        problem = "unknown field"
        if owner is not None:
            close = difflib.get_close_matches(str(loc[-1]), list(owner.model_fields), n=1)
            problem += f" (did you mean {close[0]!r}?)" if close else ""
            problem += f"; allowed: {', '.join(owner.model_fields)}"
        return field, problem
    if kind == "missing":
        return field, "missing (required)"
    msg = str(err["msg"])
    if kind == "value_error":
        msg = msg.removeprefix("Value error, ")
    elif "input" in err:
        msg += f" (got {_short(err['input'])})"
    return field, msg


def validate_model(model: type[M], data: Mapping[str, Any], source: str) -> M:
    """``model`` validated from a dict (a TOML file's tables), or one clear error.

    Every config model of hasim (scenario, airspace generator, airspace run) goes
    through here, so a bad field reads the same everywhere.

    Raises:
        ScenarioError: ``<source>: <field>: <problem>`` for the first problem.
    """
    try:
        return model.model_validate(dict(data))
    except ValidationError as exc:
        field, problem = _first_error(exc, model)
        raise ScenarioError(source, field, problem) from None


def parse_scenario(data: Mapping[str, Any], source: str = "<scenario>") -> ScenarioConfig:
    """Validate a scenario given as a dict (as tomllib returns it).

    Raises:
        ScenarioError: the first problem, naming ``source`` and the field.
    """
    return validate_model(ScenarioConfig, data, source)


def read_toml(path: str | Path, what: str = "a TOML file") -> dict[str, Any]:
    """The tables of the TOML file ``path`` (``what`` names it in errors).

    Raises:
        ScenarioError: ``<path>: <problem>``: missing, a directory, unreadable, not
            UTF-8, or not valid TOML.
    """
    src = str(path)
    try:
        raw = Path(path).read_bytes()
    except FileNotFoundError:
        raise ScenarioError(src, "", "file not found") from None
    except IsADirectoryError:
        raise ScenarioError(src, "", f"is a directory, not {what}") from None
    except OSError as exc:
        raise ScenarioError(src, "", f"cannot read: {exc.strerror or exc}") from None
    if len(raw) > MAX_TOML_BYTES:
        raise ScenarioError(
            src, "", f"{len(raw)} bytes, more than the {MAX_TOML_BYTES} a TOML input may have"
        )
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ScenarioError(src, "", f"not UTF-8 text (byte {exc.start})") from None
    return loads_toml(text, src)


MAX_TOML_BYTES: int = 64 * 2**20
"""Largest TOML input, bytes (64 MiB: a scenario of 100000 aircraft is ~30 MB)."""
MAX_TOML_DEPTH: int = 16
"""Deepest nesting of tables and arrays in a TOML input (a scenario needs 4)."""


def _depth(value: Any, limit: int) -> int:
    """Nesting depth of dicts and lists in ``value``, counting no further than ``limit + 1``."""
    stack: list[tuple[Any, int]] = [(value, 0)]
    deepest = 0
    while stack:
        node, d = stack.pop()
        deepest = max(deepest, d)
        if deepest > limit:
            return deepest
        if isinstance(node, dict):
            stack.extend((v, d + 1) for v in node.values())
        elif isinstance(node, list):
            stack.extend((v, d + 1) for v in node)
    return deepest


def loads_toml(text: str, source: str) -> dict[str, Any]:
    """Parse TOML ``text`` (from ``source``) with the limits of an untrusted input: at
    most :data:`MAX_TOML_DEPTH` levels of tables and arrays.

    Raises:
        ScenarioError: not valid TOML (with the line), or nested too deeply.
    """
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(source, "", f"not valid TOML: {exc}") from None
    except RecursionError:
        raise ScenarioError(
            source, "", f"tables or arrays nested too deeply (at most {MAX_TOML_DEPTH})"
        ) from None
    if _depth(data, MAX_TOML_DEPTH) > MAX_TOML_DEPTH:
        raise ScenarioError(
            source, "", f"tables or arrays nested too deeply (at most {MAX_TOML_DEPTH})"
        )
    return data


def load_scenario(path: str | Path) -> ScenarioConfig:
    """Read and validate a TOML scenario file.

    A missing ``name`` becomes the file stem, so resolved configs always carry one.

    Raises:
        ScenarioError: missing or unreadable file, empty file, invalid TOML (with its
            line), unknown field, wrong type, NaN/inf, or a physically impossible value.
    """
    p = Path(path)
    src = str(path)
    data = read_toml(p, "a scenario file")
    if not data:
        raise ScenarioError(
            src, "", "empty scenario (needs a [sim] table and [[aircraft]] entries)"
        )
    data.setdefault("name", p.stem)
    return parse_scenario(data, src)


_PATH_PART = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)((?:\[\d+\])*)")


def split_path(path: str) -> list[str | int]:
    """``aircraft[1].speed_kt`` or ``aircraft.1.speed_kt`` -> ``['aircraft', 1, 'speed_kt']``."""
    parts: list[str | int] = []
    for chunk in path.split("."):
        if chunk.isdigit():
            parts.append(int(chunk))
            continue
        m = _PATH_PART.fullmatch(chunk)
        if m is None:
            raise ScenarioError("override", path, "not a dotted field path")
        parts.append(m.group(1))
        parts += [int(i) for i in re.findall(r"\[(\d+)\]", m.group(2))]
    return parts


def _set_path(data: dict[str, Any], path: str, value: Any) -> None:
    parts = split_path(path)
    node: Any = data
    model: type[BaseModel] | None = ScenarioConfig
    for k, part in enumerate(parts):
        last = k == len(parts) - 1
        if isinstance(part, int):
            if not isinstance(node, list) or not 0 <= part < len(node):
                raise ScenarioError("override", path, f"no list entry [{part}]")
            if last:
                node[part] = value
            else:
                node = node[part]
            continue
        if model is None or part not in model.model_fields or not isinstance(node, dict):
            raise ScenarioError("override", path, f"unknown field {part!r}")
        if last:
            node[part] = value
            return
        model = _inner_model(model.model_fields[part].annotation)
        if node.get(part) is None and model is not None:
            node[part] = {}  # an absent optional table, e.g. [frame]
        node = node[part]


def apply_overrides(cfg: ScenarioConfig, overrides: Mapping[str, Any]) -> ScenarioConfig:
    """A new validated config with dotted-path fields replaced.

    ``apply_overrides(cfg, {"saa.resolver": "mujumdar", "aircraft[0].speed_kt": 300})``.
    Paths name schema fields (list entries by ``[i]`` or ``.i``); values are checked
    exactly as in a file.

    Raises:
        ScenarioError: unknown path, or the new config does not validate.
    """
    data = copy.deepcopy(cfg.model_dump(exclude_none=True))
    for path, value in overrides.items():
        _set_path(data, path, value)
    return parse_scenario(data, "override")
