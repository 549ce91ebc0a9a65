"""The ``scripted`` section of ``docs/results.md``: paper Figs. 6-17 beside our runs.

Paper IV-A (:data:`PAPER_SCRIPTED_LOS`): no LoS in the scripted encounters except
level-1 vs level-1 in scenario 1.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from hasim.studies.results_doc import RESULTS_FILE, copy_figures, update_section

__all__ = ["PAPER_SCRIPTED_LOS", "scripted_markdown", "write_scripted_docs"]

PAPER_SCRIPTED_LOS: dict[tuple[str, str], bool] = {
    (s, c): (s, c) == ("s1", "L1vL1")
    for s in ("s1", "s2")
    for c in ("L1vL0", "L2vL1", "L1vL1", "D1vL1", "D1litvL1")
}
"""Paper IV-A: "no separation violation occurs except the level-1 vs level-1 case, for the
1st scenario" (and "similar observations" for the 2nd). Its dynamic pilot (Fig. 9) is
compared with both of ours: the default belief variant and the literal one."""


def scripted_markdown(
    s: Mapping[str, Any], figures: Mapping[str, str], command: str = "hasim scripted --write-docs"
) -> str:
    """The ``scripted`` section; ``figures`` maps a PNG name to its link relative to docs/.

    ``command``: what produced the summary.
    """
    lines = [
        "## Scripted encounters (paper Figs. 6-17)",
        "",
        f"`{command}`; geometry and the choices behind it in "
        "`hasim.studies.scripted.study` (scenario 1 starts 999 ft apart: at exactly 1000 ft "
        "two level aircraft are separated under the strict rule and nobody reacts; "
        "scenario 2 flies at 500 kt, the lowest round speed at which its geometry is a "
        f"conflict). Pilots: {s.get('pilots', 'trained policies')}.",
        "",
        "| scenario | case | min horizontal (nm) | min vertical (ft) | LoS | paper | verdict |",
        "|---|---|---|---|---|---|---|",
    ]
    for sk, sc in s["scenarios"].items():
        for ck, c in sc["cases"].items():
            paper = PAPER_SCRIPTED_LOS.get((sk, ck))
            verdict = "n/a" if paper is None else ("agrees" if paper == c["los"] else "differs")
            lines.append(
                f"| {sk[1:]} | {c['label']} | {c['min_horizontal_nm']:.3f} | "
                f"{c['min_vertical_ft']:.0f} "
                f"| {'yes' if c['los'] else 'no'} | "
                f"{'n/a' if paper is None else ('yes' if paper else 'no')} | {verdict} |"
            )
    lines.append("")
    for sk, sc in s["scenarios"].items():
        det = sc["first_detection_s"]
        lines.append(
            f"Scenario {sk[1:]} ({sc['title']}): first detection at "
            f"{'never' if det is None else f'{det:g} s'}, oracle: "
            f"{'difficult' if sc['difficult'] else 'resolvable'} ({sc['difficult_reason']})."
        )
        lines.append("")
        order = [f"{sk}_{ck}_plan.png" for ck in sc["cases"]]
        order += [f"{sk}_horizontal.png", f"{sk}_vertical.png"]
        for name in order:
            if name in figures:
                lines.append(f"![{name}]({figures[name]})")
        lines.append("")
    return "\n".join(lines) + "\n"


def write_scripted_docs(summary: Mapping[str, Any], study_dir: Path, docs_dir: Path) -> Path:
    """Copy the scripted PNGs to ``docs/figures/scripted_*.png`` and write the section."""
    names = sorted(p.name for p in Path(study_dir).glob("s*.png"))
    links = copy_figures(Path(study_dir), names, Path(docs_dir), "scripted_")
    path = Path(docs_dir) / RESULTS_FILE
    update_section(path, "scripted", scripted_markdown(summary, links))
    return path
