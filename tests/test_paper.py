"""``hasim paper --quick`` end to end, its report, and the Markdown renderer (issue 7)."""

from __future__ import annotations

import base64
import io
import json
import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from matplotlib import image as mpimg

from hasim.cli.main import main
from hasim.studies.paper.report import SECTIONS
from hasim.studies.paper.run import MANIFEST_FILE, REPORT_FILE, STAGES
from hasim.studies.responsibility.report import FIGURES
from hasim.studies.scripted.study import CASES
from hasim.viz.mdhtml import inline, markdown_to_html


def _run(argv: list[str]) -> int:
    try:
        main(argv)
    except SystemExit as exc:
        return int(exc.code or 0)
    return 0


@pytest.fixture(scope="module")
def paper_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("paper") / "p"
    assert _run(["paper", "--quick", "--out", str(out), "--n-jobs", "1"]) == 0
    return out


@pytest.fixture(scope="module")
def report(paper_dir: Path) -> str:
    return (paper_dir / REPORT_FILE).read_text(encoding="utf-8")


def _load(path: Path) -> dict[str, Any]:
    doc: dict[str, Any] = json.loads(path.read_text(encoding="utf-8"))
    return doc


def test_every_section_in_order(report: str) -> None:
    ids = re.findall(r'<section id="([^"]+)">', report)
    assert ids == list(SECTIONS)
    assert "missing figure" not in report and 'class="missing"' not in report
    assert "--quick" in report  # the banner says it is the reduced version


def test_every_figure_embedded_and_not_blank(paper_dir: Path, report: str) -> None:
    scripted_pngs = sorted((paper_dir / "scripted").glob("s*.png"))
    # per scenario: a plan view per case, 2 distance figures
    assert len(scripted_pngs) == 2 * len(CASES) + 2 * 2
    srcs = re.findall(r'<img alt="[^"]*" src="data:image/png;base64,([^"]+)"', report)
    # Fig. 1 + Fig. 5 + Figs. 6-17 + Figs. 18-21 (paper and interaction preset) + the
    # sensitivity grid
    assert len(srcs) == 1 + 1 + len(scripted_pngs) + 2 * len(FIGURES) + 1
    for b64 in srcs:
        img = mpimg.imread(io.BytesIO(base64.b64decode(b64)), format="png")
        assert img.shape[0] >= 300 and img.shape[1] >= 400
        assert float(np.std(img[..., :3])) > 0.01  # not a blank canvas
    # the embedded figures are the study's files, byte for byte
    fig5 = base64.b64encode((paper_dir / "encounters" / "fig5.png").read_bytes()).decode()
    assert fig5 in srcs


def test_self_contained(report: str) -> None:
    assert "<script" not in report and "<link" not in report
    for attr in re.findall(r'(?:src|href)="([^"]+)"', report):
        assert not re.match(r"^[a-z]+://", attr), attr
        assert attr.startswith(("#", "data:image/png;base64,", "replays/")), attr


def test_replay_links_resolve(paper_dir: Path, report: str) -> None:
    links = re.findall(r'href="(replays/[^"]+\.html)"', report)
    scripted_runs = [p.parent.name for p in (paper_dir / "scripted").glob("s*_*/summary.json")]
    assert len(scripted_runs) == 2 * len(CASES)
    assert sorted(links) == sorted(
        ["replays/airspace.html", *(f"replays/{r}.html" for r in scripted_runs)]
    )
    for link in links:
        page = (paper_dir / link).read_text(encoding="utf-8")
        assert page.startswith("<!DOCTYPE html>") and "/*__HASIM_DATA__*/" not in page


def test_numbers_come_from_the_studies(paper_dir: Path, report: str) -> None:
    enc = _load(paper_dir / "encounters" / "summary.json")
    assert enc["n"] == 60
    r = enc["results"]["10"]["L1vL0"]
    lo, hi = r["los_rate_ci95"]
    assert f"{100 * r['los_rate']:.1f}% [{100 * lo:.1f}, {100 * hi:.1f}]%" in report
    scripted = _load(paper_dir / "scripted" / "summary.json")
    case = scripted["scenarios"]["s1"]["cases"]["L1vL0"]
    assert f"| {case['min_horizontal_nm']:.3f} |" not in report  # rendered as a table
    assert f"<td>{case['min_horizontal_nm']:.3f}</td>" in report
    resp = _load(paper_dir / "responsibility" / "summary.json")
    assert resp and "Responsibility study: the paper" in report
    inter = _load(paper_dir / "interaction" / "summary.json")
    assert inter["base_config"]["saa"]["lookahead_s"] == 7.0  # the preset
    assert inter["base_config"]["traffic"]["uas"]["count"] == 30
    assert "UAS sense and avoid: look-ahead 7 s" in report
    assert "UAS sense and avoid: look-ahead 120 s" in report  # the paper's configuration
    sens = _load(paper_dir / "sensitivity" / "summary.json")
    labels = [c["labels"] for c in sens["sensitivity"]]
    assert labels == [
        {"saa.lookahead_s": 7.0, "traffic.uas.count": 30},
        {"saa.lookahead_s": 120.0, "traffic.uas.count": 30},
        {"saa.lookahead_s": 7.0, "traffic.uas.count": 6},
    ]
    import html

    from hasim.studies.responsibility.claims import ALL_CLAIMS

    for c in sens["sensitivity"]:  # each configuration's rows carry its own verdicts
        label = ", ".join(f"{k}={v}" for k, v in c["labels"].items())
        verdict = {x["key"]: x["paired_verdict"] for x in c["claims"]}
        for claim in ALL_CLAIMS:
            cell = html.escape(f"{claim.text} ({claim.paper_figure})", quote=False)
            row = (
                f"<td>{html.escape(label, quote=False)}</td><td>{c['n_runs']}</td><td>{cell}</td>"
                f"<td><strong>{verdict[claim.key]}</strong>"
            )
            assert row in report, row
    air = _load(paper_dir / "airspace" / "summary.json")
    assert air["n_manned"] == 40 and air["n_uas"] == 3
    assert f"{air['n_manned']} + {air['n_uas']} (paper: 188 + 3)" in report
    # the airspace run's figures to their precision, not raw floats
    dev = f"{air['mean_deviation_nm_manned']:.3f} / {air['mean_deviation_nm_uas']:.3f}"
    assert f"<td>{dev}</td>" in report
    vdev = (
        f"{air['mean_vertical_deviation_ft_manned']:.0f} / "
        f"{air['mean_vertical_deviation_ft_uas']:.0f}"
    )
    assert f"<td>{vdev}</td>" in report


def test_manifest_has_every_stage(paper_dir: Path) -> None:
    m = _load(paper_dir / MANIFEST_FILE)
    assert list(m["stages"]) == list(STAGES)
    assert all(m["stages"][s]["wall_s"] > 0 for s in STAGES)
    assert m["total_wall_s"] >= sum(m["stages"][s]["wall_s"] for s in STAGES) - 1e-6
    assert m["plan"]["quick"] is True and m["plan"]["encounters_n"] == 60
    assert m["stages"]["responsibility"]["runs"] == 2 * 3 * 3
    assert m["stages"]["responsibility"]["failed"] == 0
    assert m["stages"]["interaction"]["runs"] == 2 * 3 * 3
    # the quick sweep: the preset, then the look-ahead and the UAS count changed alone
    assert m["stages"]["sensitivity"]["configurations"] == 3
    assert m["stages"]["sensitivity"]["runs"] == 3 * 2 * 3 * 1
    assert m["stages"]["daa"]["runs"] == 2 * 3 * 2  # DO-365: SAA1 and daa_bands, 2 seeds
    assert m["environment"]["code_version"]["hasim"]
    assert m["report_missing_figures"] == []


def test_a_missing_figure_is_marked_and_listed(paper_dir: Path, tmp_path: Path) -> None:
    import shutil

    from hasim.studies.paper.report import render_report

    copy = tmp_path / "p"
    shutil.copytree(paper_dir, copy)
    (copy / "encounters" / "fig5.png").unlink()
    page, missing = render_report(copy, _load(copy / MANIFEST_FILE))
    assert missing == ["encounters/fig5.png"]
    assert page.count('class="missing"') == 1 and "missing figure: encounters/fig5.png" in page


def test_bad_out_dir_exit_2_nothing_written(tmp_path: Path, capsys: Any) -> None:
    f = tmp_path / "a_file"
    f.write_text("x", encoding="utf-8")
    assert _run(["paper", "--quick", "--out", str(f)]) == 2
    assert f.read_text(encoding="utf-8") == "x"
    other = tmp_path / "other"
    other.mkdir()
    (other / "mine.txt").write_text("keep", encoding="utf-8")
    assert _run(["paper", "--quick", "--out", str(other)]) == 2
    assert sorted(p.name for p in other.iterdir()) == ["mine.txt"]
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and all(e.startswith("error: --out") for e in err)
    assert "not a hasim paper directory" in err[1]


def test_results_doc_from_the_paper_dir(paper_dir: Path, tmp_path: Path) -> None:
    from hasim.studies.paper.docs import PAPER_SECTIONS

    docs = tmp_path / "docs"
    assert _run(["results-doc", "--paper", str(paper_dir), "--docs-dir", str(docs)]) == 0
    text = (docs / "results.md").read_text(encoding="utf-8")
    begins = re.findall(r"<!-- BEGIN (\S+) -->", text)
    assert begins == list(PAPER_SECTIONS)
    # the sections are the stages' own tables
    table = (paper_dir / "sensitivity" / "sensitivity_table.md").read_text(encoding="utf-8")
    assert table.strip() in text
    inter = (paper_dir / "interaction" / "responsibility_table.md").read_text(encoding="utf-8")
    assert inter.partition("\n")[2].strip() in text  # retitled, body unchanged
    # the DO-365 extension: every group's row of its figures, marked beyond the paper
    daa = _load(paper_dir / "daa" / "summary.json")
    assert daa["base_config"]["daa"]["alerting"] == "DO_365B_no_SUM"
    assert "*Beyond the paper.*" in text
    assert {g["resolver"] for g in daa["groups"]} == {"fasano", "daa_bands"}
    for g in daa["groups"]:
        lowc = g["figures"]["daa_lowc_s_uas"]
        label = "SAA1" if g["resolver"] == "fasano" else "daa_bands"
        assert f"| {g['mode']} | {label} | " in text and lowc["n"] == 2
    for link in re.findall(r"\]\((figures/[^)]+)\)", text):
        assert (docs / link).is_file(), link
    assert (docs / "figures" / "sensitivity.png").read_bytes() == (
        paper_dir / "sensitivity" / "sensitivity.png"
    ).read_bytes()
    assert _run(["results-doc", "--paper", str(tmp_path / "none"), "--docs-dir", str(docs)]) == 2


@pytest.mark.slow
def test_rerun_resumes_responsibility(paper_dir: Path, tmp_path: Path) -> None:
    import shutil

    copy = tmp_path / "p"
    shutil.copytree(paper_dir, copy)
    before = (copy / "encounters" / "summary.json").read_bytes()
    assert _run(["paper", "--quick", "--out", str(copy), "--n-jobs", "1"]) == 0
    m = _load(copy / MANIFEST_FILE)
    assert m["stages"]["responsibility"]["skipped"] == m["stages"]["responsibility"]["runs"]
    assert (copy / "encounters" / "summary.json").read_bytes() == before  # same plan, same bits


# --- the Markdown subset ------------------------------------------------------------


def _no_image(alt: str, path: str) -> str:
    return f"[img {alt} {path}]"


def test_inline_escapes_before_markup() -> None:
    assert inline("a <b> & `x<y>` **bold** *it*") == (
        "a &lt;b&gt; &amp; <code>x&lt;y&gt;</code> <strong>bold</strong> <em>it</em>"
    )
    assert inline("2 * 3 * 4") == "2 * 3 * 4"  # spaced asterisks are not emphasis


def test_markdown_blocks() -> None:
    md = "\n".join(
        [
            "<!-- BEGIN x -->",
            "## Title *x*",
            "",
            "para one",
            "continues",
            "",
            "| a | b |",
            "|---|---|",
            "| 1 | **2** |",
            "| 3 | 4 |",
            "",
            "- item `c`",
            "- item d",
            "![alt](fig/a.png)",
        ]
    )
    out = markdown_to_html(md, _no_image, heading_offset=1)
    assert out.splitlines() == [
        "<h3>Title <em>x</em></h3>",
        "<p>para one continues</p>",
        "<table><thead><tr><th>a</th><th>b</th></tr></thead><tbody>"
        "<tr><td>1</td><td><strong>2</strong></td></tr><tr><td>3</td><td>4</td></tr>"
        "</tbody></table>",
        "<ul><li>item <code>c</code></li><li>item d</li></ul>",
        "[img alt fig/a.png]",
    ]


def test_table_needs_separator_row() -> None:
    assert markdown_to_html("| a | b |\n| c |", _no_image) == "<p>| a | b | | c |</p>"


def test_paper_seeds_option(capsys: Any) -> None:
    """``--seeds N``: N seeds for the responsibility (0..N-1) and interaction (3000..)
    studies, the other stages unchanged; fewer than 2 is refused (exit 2, no traceback)."""
    from hasim.studies.paper.run import paper_plan

    plan, base = paper_plan(seeds=100), paper_plan()
    assert plan.responsibility_seeds == tuple(range(100))
    assert plan.interaction_seeds == tuple(range(3000, 3100))
    assert (
        base.interaction_seeds == tuple(range(3000, 3030)) and len(base.responsibility_seeds) == 30
    )
    assert (plan.sensitivity_seeds, plan.daa_seeds) == (base.sensitivity_seeds, base.daa_seeds)
    with pytest.raises(ValueError, match="seeds must be >= 2"):
        paper_plan(seeds=1)
    assert _run(["paper", "--seeds", "1", "--out", "x"]) == 2
    assert "Traceback" not in capsys.readouterr().err


def test_the_daa_stage_base_is_the_shipped_example() -> None:
    """``hasim paper``'s DO-365 stage and examples/daa_study.toml (whose commands docs/daa.md
    quotes for the same figures) hold the same base config."""
    import tomllib

    from hasim.studies.paper.run import DAA_BASE

    example = Path(__file__).parents[1] / "examples" / "daa_study.toml"
    assert tomllib.loads(example.read_text(encoding="utf-8")) == DAA_BASE
