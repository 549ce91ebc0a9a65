"""``report.html`` of ``hasim paper``: each figure of the paper, ours beside the paper's.

One self-contained page (inline CSS, every figure a ``data:`` URI, no script, no
network). Sections in the paper's order, each with a stable ``id``
(:data:`SECTIONS`): the shipped policies (paper III; their validation LoS rates), the
crowded airspace (Fig. 1), single encounters (Fig. 5), the scripted encounters
(Figs. 6-17), the responsibility study (Figs. 18-21), the same study on the
interaction preset and its sensitivity to the SAA and traffic parameters (beyond the
paper; issue 14), the DO-365 alerting extension (beyond the paper; issue 17), then the
run configuration and the timings. The study sections
render the same Markdown as ``docs/results.md`` (:mod:`hasim.studies.encounters.docs`,
:mod:`hasim.studies.scripted.docs`, :mod:`hasim.studies.responsibility.report`), so
the report and the docs can never disagree on a number or a verdict. The airspace
and scripted runs link to their replay pages (``replays/*.html``, beside the report).
"""

from __future__ import annotations

import html
import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from hasim.io.atomic import atomic_write_text
from hasim.pilots.policy_store import available_policies, policies_dir, policy_filename
from hasim.studies.encounters.docs import encounters_markdown
from hasim.studies.responsibility.claims import FIGURES
from hasim.studies.responsibility.daa_table import daa_markdown
from hasim.studies.responsibility.report import INTERACTION_TITLE, TABLE_FILE, retitle
from hasim.studies.responsibility.sensitivity import SENSITIVITY_FIGURE, SENSITIVITY_TABLE
from hasim.studies.results_doc import pct
from hasim.studies.scripted.docs import scripted_markdown
from hasim.viz.htmlpage import Embedder, Section, kv_table, pre, render_page
from hasim.viz.mdhtml import markdown_to_html

__all__ = ["REPORT_FILE", "SECTIONS", "render_report", "write_report"]

REPORT_FILE = "report.html"
"""The report's file name in the paper directory."""

SECTIONS: dict[str, str] = {
    "policies": "Shipped level-k policies (paper III)",
    "fig1": "The crowded airspace (paper Fig. 1)",
    "fig5": "Single encounters (paper Fig. 5)",
    "fig6-17": "Scripted encounters (paper Figs. 6-17)",
    "fig18-21": "Responsibility (paper Figs. 18-21)",
    "interaction": "Responsibility where pilots and UAS interact (interaction preset)",
    "sensitivity": "Sensitivity to the SAA and traffic parameters",
    "daa": "Extension: DO-365 detect-and-avoid alerting of the UAS (beyond the paper)",
    "config": "Run configuration",
    "timings": "Timings",
}
"""Section id -> title (the table of contents)."""

_STAGE_CMD = "hasim paper, stage {} (hasim.studies.paper.run)"


def _read_json(path: Path) -> dict[str, Any] | None:
    try:
        doc: dict[str, Any] = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError):
        return None
    return doc


def _policies() -> str:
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
            f"<tr><td>{level}</td><td>{h:g} nm</td><td>{pct(prev.get('rate'))} "
            f"[{pct(ci[0])}, {pct(ci[1])}]</td><td>{pct(own.get('rate'))}</td>"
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


def _fmt(x: Any, decimals: int) -> str:
    """A number to the precision it is known to (the run's figures: nm to 0.001, ft and
    sim-s per wall-s to 1), or n/a."""
    return "n/a" if not isinstance(x, int | float) else f"{x:.{decimals}f}"


def _fig1(root: Path, embed: Embedder, replays: Mapping[str, str]) -> str:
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
         f"{_fmt(s['mean_deviation_nm_manned'], 3)} / {_fmt(s['mean_deviation_nm_uas'], 3)}"),
        ("mean vertical deviation manned / UAS (ft)",
         f"{_fmt(s.get('mean_vertical_deviation_ft_manned'), 0)} / "
         f"{_fmt(s.get('mean_vertical_deviation_ft_uas'), 0)}"),
        ("UAS completed their plan", f"{s['uas_completed']} of {s['n_uas']}"),
        ("sim-s per wall-s", _fmt(t.get("sim_s_per_wall_s"), 0)),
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
        + kv_table(rows)
        + "<details><summary>run config (airspace.toml)</summary>"
        + pre(cfg)
        + "</details>"
    )


def _fig5(root: Path, embed: Embedder) -> str:
    s = _read_json(root / "encounters" / "summary.json")
    if s is None:
        return '<p class="missing">the encounters stage has no summary.json</p>'
    md = encounters_markdown(s, "encounters/fig5.png", _STAGE_CMD.format("encounters"))
    return markdown_to_html(md, embed)


def _scripted(root: Path, embed: Embedder, replays: Mapping[str, str]) -> str:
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


def _responsibility(
    root: Path, embed: Embedder, stage: str = "responsibility", title: str | None = None
) -> str:
    d = root / stage
    if not (d / TABLE_FILE).is_file():
        return f'<p class="missing">the {stage} stage has no {TABLE_FILE}</p>'
    md = (d / TABLE_FILE).read_text(encoding="utf-8")
    if title is not None:
        md = retitle(md, title)
    md += "\n" + "\n".join(f"![{t}]({stage}/{n})" for t, _, n in FIGURES.values()) + "\n"
    return markdown_to_html(md, embed)


def _sensitivity(root: Path, embed: Embedder) -> str:
    d = root / "sensitivity"
    if not (d / SENSITIVITY_TABLE).is_file():
        return f'<p class="missing">the sensitivity stage has no {SENSITIVITY_TABLE}</p>'
    heading = (
        f"## {SECTIONS['sensitivity']}\n\nThe interaction preset with one SAA or traffic "
        "parameter changed at a time (the first configuration is the preset itself), each "
        "judged on its own paired runs; docs/responsibility.md explains the verdicts."
    )
    md = retitle((d / SENSITIVITY_TABLE).read_text(encoding="utf-8"), heading)
    md += f"\n![Paired verdicts per configuration](sensitivity/{SENSITIVITY_FIGURE})\n"
    return markdown_to_html(md, embed)


def _daa(root: Path, embed: Embedder) -> str:
    d = root / "daa"
    if not (d / "summary.json").is_file():
        return '<p class="missing">the daa stage has no summary.json</p>'
    doc = json.loads((d / "summary.json").read_text(encoding="utf-8"))
    return markdown_to_html(daa_markdown(doc, SECTIONS["daa"]), embed)


def _config(root: Path, manifest: Mapping[str, Any]) -> str:
    env = manifest.get("environment", {})
    parts = [
        "<p>The plan of this run (<code>hasim.studies.paper.run.PaperPlan</code>):</p>",
        pre(json.dumps(manifest.get("plan", {}), indent=2)),
        "<p>Environment:</p>",
        pre(json.dumps(env, indent=2)),
    ]
    for stage in ("responsibility", "interaction", "sensitivity", "daa"):
        scen = root / stage / "scenario.toml"
        if scen.is_file():
            parts += [f"<p>Base config of the {stage} study:</p>", pre(scen.read_text("utf-8"))]
    return "".join(parts)


def _timings(root: Path, manifest: Mapping[str, Any]) -> str:
    rows = [(name, f"{st['wall_s']:.1f} s") for name, st in manifest.get("stages", {}).items()]
    total = manifest.get("total_wall_s")
    rows.append(("total", "n/a" if total is None else f"{total:.1f} s"))
    enc = _read_json(root / "encounters" / "timings.json")
    extra = ""
    if enc is not None:
        extra = "<p>Encounter study, per stage (s):</p>" + pre(json.dumps(enc, indent=2))
    return kv_table(rows) + extra


def render_report(root: Path, manifest: Mapping[str, Any]) -> tuple[str, list[str]]:
    """The report page and the figures it could not find (relative paths)."""
    embed = Embedder(root)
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
        "interaction": _responsibility(root, embed, "interaction", INTERACTION_TITLE),
        "sensitivity": _sensitivity(root, embed),
        "daa": _daa(root, embed),
        "config": _config(root, manifest),
        "timings": _timings(root, manifest),
    }
    own_heading = {"policies", "fig1", "config", "timings"}
    sections = [Section(k, v, bodies[k], heading=k in own_heading) for k, v in SECTIONS.items()]
    banner = (
        '<p class="quick">This is the <strong>--quick</strong> version (reduced studies, for '
        "CI): the numbers are not the paper-scale results.</p>"
        if quick
        else ""
    )
    meta = kv_table(
        [
            ("command", manifest.get("command", "hasim paper")),
            ("hasim", f"{ver.get('hasim')} (git {ver.get('git_describe')})"),
            ("started (UTC)", manifest.get("started_utc")),
            ("total wall time", f"{manifest.get('total_wall_s', 0):.0f} s"),
            ("machine", f"{env.get('platform')}, {env.get('cpu_count')} cores"),
        ]
    )
    page = render_page(
        "hasim paper report",
        "hasim: reproduction of <em>A 3D Game Theoretical Framework for the Evaluation "
        "of Unmanned Aircraft Systems Airspace Integration Concepts</em>",
        sections,
        banner + meta,
    )
    return page, embed.missing


def write_report(root: Path, manifest: Mapping[str, Any]) -> tuple[Path, list[str]]:
    """Write ``root/report.html`` atomically; returns its path and the figures that were
    missing (relative paths; each is marked in the page)."""
    page, missing = render_report(Path(root), manifest)
    path = Path(root) / REPORT_FILE
    atomic_write_text(path, page)
    return path, missing
