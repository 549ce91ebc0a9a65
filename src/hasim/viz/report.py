"""``report.html`` of ``hasim paper``: each figure of the paper, ours beside the paper's.

One self-contained page (inline CSS, every figure a ``data:`` URI, no script, no
network). Sections in the paper's order, each with a stable ``id``
(:data:`SECTIONS`): the shipped policies (paper III; their validation LoS rates), the
crowded airspace (Fig. 1), single encounters (Fig. 5), the scripted encounters
(Figs. 6-17), the responsibility study (Figs. 18-21), then the run configuration and
the timings. The study sections render the same Markdown as ``docs/results.md``
(:mod:`hasim.experiments.results_doc`, :mod:`hasim.experiments.responsibility_report`),
so the report and the docs can never disagree on a number or a verdict. The airspace
and scripted runs link to their replay pages (``replays/*.html``, beside the report).
"""

from __future__ import annotations

import base64
import html
import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from hasim.io.atomic import atomic_write_text
from hasim.viz.mdhtml import markdown_to_html

__all__ = ["SECTIONS", "render_report", "write_report"]

SECTIONS: dict[str, str] = {
    "policies": "Shipped level-k policies (paper III)",
    "fig1": "The crowded airspace (paper Fig. 1)",
    "fig5": "Single encounters (paper Fig. 5)",
    "fig6-17": "Scripted encounters (paper Figs. 6-17)",
    "fig18-21": "Responsibility (paper Figs. 18-21)",
    "config": "Run configuration",
    "timings": "Timings",
}
"""Section id -> title (the table of contents)."""

_STAGE_CMD = "hasim paper, stage {} (hasim.experiments.paper)"
_CSS = """
body{font-family:system-ui,sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;
color:#222;line-height:1.4}
h1{font-size:1.6em}h2{border-bottom:1px solid #ccc;padding-bottom:.2em;margin-top:2em}
table{border-collapse:collapse;margin:.8em 0;font-size:.88em}
th,td{border:1px solid #ccc;padding:.25em .5em;text-align:left;vertical-align:top}
th{background:#f3f3f3}img{max-width:100%;display:block;margin:.6em 0}
code,pre{background:#f6f6f6;font-size:.88em}pre{padding:.6em;overflow-x:auto}
.quick{background:#fff3cd;border:1px solid #e0c060;padding:.5em}
.missing{color:#a00;font-weight:bold}.paper{color:#555}
"""


def _png_uri(path: Path) -> str:
    return "data:image/png;base64," + base64.b64encode(path.read_bytes()).decode("ascii")


class _Embedder:
    """Image resolver: files relative to the paper directory, embedded as data URIs."""

    def __init__(self, root: Path) -> None:
        self.root = root
        self.missing: list[str] = []

    def __call__(self, alt: str, rel: str) -> str:
        path = self.root / rel
        if not path.is_file():
            self.missing.append(rel)
            return f'<p class="missing">missing figure: {html.escape(rel)}</p>'
        return f'<img alt="{html.escape(alt)}" src="{_png_uri(path)}">'


def _read_json(path: Path) -> dict[str, Any] | None:
    try:
        doc: dict[str, Any] = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError):
        return None
    return doc


def _kv_table(rows: list[tuple[str, Any]]) -> str:
    body = "".join(
        f"<tr><th>{html.escape(k)}</th><td>{html.escape(str(v))}</td></tr>" for k, v in rows
    )
    return f"<table>{body}</table>"


def _pre(text: str) -> str:
    return f"<pre>{html.escape(text)}</pre>"


def _pct(x: float | None) -> str:
    return "n/a" if x is None else f"{100.0 * x:.1f}%"


def _policies() -> str:
    from hasim.pilots.policy_store import available_policies, policies_dir, policy_filename

    head = (
        "<tr><th>level</th><th>horizon</th><th>validation LoS vs level-(k-1) (95%)</th>"
        "<th>vs itself</th><th>encounters</th><th>training seed</th><th>train time</th>"
        "<th>code version</th></tr>"
    )
    rows = []
    for level, h in available_policies():
        name = policy_filename(level, h)[:-4] + ".json"
        meta = json.loads(policies_dir().joinpath(name).read_text(encoding="utf-8"))["meta"]
        val = meta.get("validation", {})
        prev, own = val.get("los_vs_prev", {}), val.get("los_vs_self", {})
        ci = prev.get("ci95") or [None, None]
        rows.append(
            f"<tr><td>{level}</td><td>{h:g} nm</td><td>{_pct(prev.get('rate'))} "
            f"[{_pct(ci[0])}, {_pct(ci[1])}]</td><td>{_pct(own.get('rate'))}</td>"
            f"<td>{val.get('encounters', 'n/a')}</td><td>{meta.get('seed')}</td>"
            f"<td>{meta.get('train_time_s', 'n/a')} s</td>"
            f"<td>{html.escape(str(meta.get('code_version', {}).get('git_describe')))}</td></tr>"
        )
    return (
        "<p>The policies every study below uses, trained with NFQ as level-k among frozen "
        "level-(k-1) pilots (<code>hasim train --all</code>; docs/pilots.md). Validation: "
        "LoS rate on the training's own validation set (not the studies' encounters). "
        "Paper Figs. 2-4 (the observation space, the eight encounter types, the dynamic "
        "level-k pseudo-code) are diagrams of the model these pilots implement "
        "(docs/pilots.md); they have no result to reproduce.</p>"
        f"<table>{head}{''.join(rows)}</table>"
    )


def _fig1(root: Path, embed: _Embedder, replays: Mapping[str, str]) -> str:
    d = root / "airspace"
    s = _read_json(d / "summary.json")
    if s is None:
        return '<p class="missing">the airspace stage has no summary.json</p>'
    t = s.get("timings", {})
    rows: list[tuple[str, Any]] = [
        ("aircraft (manned + UAS)", f"{s['n_manned']} + {s['n_uas']} (paper: 188 + 3)"),
        ("traffic", f"{s['traffic']}, seed {s['seed']}"),
        ("responsibility / UAS resolver", f"{s['mode']} / {s['resolver']}"),
        ("pilots", s["pilots"]),
        ("simulated", f"{s['duration_s']:g} s ({s['duration_rule']})"),
        ("LoS events manned-manned / manned-UAS / UAS-UAS",
         f"{s['los_events_manned_manned']} / {s['los_events_manned_uas']} / "
         f"{s['los_events_uas_uas']}"),
        ("NMAC events", s["nmac_events"]),
        ("mean horizontal deviation manned / UAS (nm)",
         f"{s['mean_deviation_nm_manned']} / {s['mean_deviation_nm_uas']}"),
        ("mean vertical deviation manned / UAS (ft)",
         f"{s.get('mean_vertical_deviation_ft_manned')} / "
         f"{s.get('mean_vertical_deviation_ft_uas')}"),
        ("UAS completed their plan", f"{s['uas_completed']} of {s['n_uas']}"),
        ("sim-s per wall-s", t.get("sim_s_per_wall_s", "n/a")),
    ]  # fmt: skip
    link = replays.get("airspace")
    replay = (
        f'<p><a href="{html.escape(link)}">interactive replay of this run</a></p>' if link else ""
    )
    toml = d / "airspace.toml"
    cfg = toml.read_text(encoding="utf-8") if toml.is_file() else ""
    return (
        "<p>Paper Fig. 1 shows the airspace (600 km x 300 km x 45000 ft, 188 manned aircraft "
        "in red, 3 UAS in cyan, one UAS's planned path). Ours: the plan view at the start "
        "of one run of the synthetic traffic (docs/traffic.md).</p>"
        + embed("plan view of the crowded airspace", "airspace/airspace.png")
        + replay
        + _kv_table(rows)
        + "<details><summary>run config (airspace.toml)</summary>"
        + _pre(cfg)
        + "</details>"
    )


def _fig5(root: Path, embed: _Embedder) -> str:
    from hasim.experiments.results_doc import encounters_markdown

    s = _read_json(root / "encounters" / "summary.json")
    if s is None:
        return '<p class="missing">the encounters stage has no summary.json</p>'
    md = encounters_markdown(s, "encounters/fig5.png", _STAGE_CMD.format("encounters"))
    return markdown_to_html(md, embed)


def _scripted(root: Path, embed: _Embedder, replays: Mapping[str, str]) -> str:
    from hasim.experiments.results_doc import scripted_markdown

    d = root / "scripted"
    s = _read_json(d / "summary.json")
    if s is None:
        return '<p class="missing">the scripted stage has no summary.json</p>'
    figures = {p.name: f"scripted/{p.name}" for p in sorted(d.glob("s*.png"))}
    links = [
        f'<li><a href="{html.escape(replays[c["run_dir"]])}">scenario {sk[1:]}: '
        f"{html.escape(c['label'])}</a></li>"
        for sk, sc in s["scenarios"].items()
        for c in sc["cases"].values()
        if c["run_dir"] in replays
    ]
    return (
        markdown_to_html(scripted_markdown(s, figures, _STAGE_CMD.format("scripted")), embed)
        + "<p>Interactive replays:</p><ul>"
        + "".join(links)
        + "</ul>"
    )


def _responsibility(root: Path, embed: _Embedder) -> str:
    from hasim.experiments.responsibility_report import FIGURES, TABLE_FILE

    d = root / "responsibility"
    if not (d / TABLE_FILE).is_file():
        return f'<p class="missing">the responsibility stage has no {TABLE_FILE}</p>'
    md = (d / TABLE_FILE).read_text(encoding="utf-8")
    md += "\n" + "\n".join(f"![{t}](responsibility/{n})" for t, _, n in FIGURES.values()) + "\n"
    return markdown_to_html(md, embed)


def _config(root: Path, manifest: Mapping[str, Any]) -> str:
    env = manifest.get("environment", {})
    parts = [
        "<p>The plan of this run (<code>hasim.experiments.paper.PaperPlan</code>):</p>",
        _pre(json.dumps(manifest.get("plan", {}), indent=2)),
        "<p>Environment:</p>",
        _pre(json.dumps(env, indent=2)),
    ]
    scen = root / "responsibility" / "scenario.toml"
    if scen.is_file():
        parts += ["<p>Responsibility study base config:</p>", _pre(scen.read_text("utf-8"))]
    return "".join(parts)


def _timings(root: Path, manifest: Mapping[str, Any]) -> str:
    rows = [(name, f"{st['wall_s']:.1f} s") for name, st in manifest.get("stages", {}).items()]
    total = manifest.get("total_wall_s")
    rows.append(("total", "n/a" if total is None else f"{total:.1f} s"))
    enc = _read_json(root / "encounters" / "timings.json")
    extra = ""
    if enc is not None:
        extra = "<p>Encounter study, per stage (s):</p>" + _pre(json.dumps(enc, indent=2))
    return _kv_table(rows) + extra


def render_report(root: Path, manifest: Mapping[str, Any]) -> tuple[str, list[str]]:
    """The report page and the figures it could not find (relative paths)."""
    embed = _Embedder(root)
    replays: dict[str, str] = dict(manifest.get("stages", {}).get("replays", {}).get("pages", {}))
    env = manifest.get("environment", {})
    ver = env.get("code_version", {})
    quick = bool(manifest.get("plan", {}).get("quick"))
    bodies = {
        "policies": _policies(),
        "fig1": _fig1(root, embed, replays),
        "fig5": _fig5(root, embed),
        "fig6-17": _scripted(root, embed, replays),
        "fig18-21": _responsibility(root, embed),
        "config": _config(root, manifest),
        "timings": _timings(root, manifest),
    }
    own_heading = {"policies", "fig1", "config", "timings"}
    toc = "".join(f'<li><a href="#{k}">{html.escape(v)}</a></li>' for k, v in SECTIONS.items())
    sections = "".join(
        f'<section id="{k}">'
        + (f"<h2>{html.escape(SECTIONS[k])}</h2>" if k in own_heading else "")
        + bodies[k]
        + "</section>"
        for k in SECTIONS
    )
    banner = (
        '<p class="quick">This is the <strong>--quick</strong> version (reduced studies, for '
        "CI): the numbers are not the paper-scale results.</p>"
        if quick
        else ""
    )
    meta = _kv_table(
        [
            ("command", manifest.get("command", "hasim paper")),
            ("hasim", f"{ver.get('hasim')} (git {ver.get('git_describe')})"),
            ("started (UTC)", manifest.get("started_utc")),
            ("total wall time", f"{manifest.get('total_wall_s', 0):.0f} s"),
            ("machine", f"{env.get('platform')}, {env.get('cpu_count')} cores"),
        ]
    )
    page = (
        '<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
        "<title>hasim paper report</title>"
        f"<style>{_CSS}</style></head><body>"
        "<h1>hasim: reproduction of <em>A 3D Game Theoretical Framework for the Evaluation "
        "of Unmanned Aircraft Systems Airspace Integration Concepts</em></h1>"
        f"{banner}{meta}<h2>Contents</h2><ol>{toc}</ol>{sections}</body></html>\n"
    )
    return page, embed.missing


def write_report(root: Path, manifest: Mapping[str, Any]) -> tuple[Path, list[str]]:
    """Write ``root/report.html`` atomically; returns its path and the figures that were
    missing (relative paths; each is marked in the page)."""
    from hasim.experiments.paper import REPORT_FILE

    page, missing = render_report(Path(root), manifest)
    path = Path(root) / REPORT_FILE
    atomic_write_text(path, page)
    return path, missing
