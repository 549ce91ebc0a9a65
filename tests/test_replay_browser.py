"""The replay page in a real headless browser (Debian's chromium over the DevTools protocol).

For a 2-aircraft simulated run (head-on without SAA, one LoS) and a synthetic
191-aircraft hour: no console errors or exceptions and no network requests; at frame 0
the page draws exactly the aircraft active at that instant, at pixel positions that
are one affine map (x east, y north, equal scales) of the recorded positions; moving
the slider (the hook's ``setFrame`` and an ``input`` event on the slider) changes the
drawn positions consistently; playing advances frames; the LoS pair is drawn; a
screenshot is saved and shows the aircraft colours. Draw times are measured in the
page with ``performance.now()`` over 100 animation frames.

The websocket client is stdlib-only (``tests/browser/cdp.py``); chromium itself is
installed by ``.ci/run`` (``apt-get install -y chromium``), not by this test.
"""

from __future__ import annotations

import io
import json
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import matplotlib.image as mpimg
import numpy as np
import pyarrow.parquet as pq
import pytest

from browser.cdp import CHROMIUM, Chromium, Page
from browser.synth import write_synthetic_run
from hasim.runner.rundir import run_scenario
from hasim.scenarios import apply_overrides, example_path, load_scenario, resolved_config_toml
from hasim.units import NM, m_to_ft, mps_to_fpm, mps_to_kt
from hasim.viz import build_replay

pytestmark = pytest.mark.skipif(
    not CHROMIUM.exists(),
    reason=f"{CHROMIUM} not found: Debian's chromium is needed (apt-get install -y chromium)",
)

W, H = 1600, 900
MANNED_RGB, UAS_RGB, LOS_RGB = (0xE0, 0x24, 0x24), (0x00, 0xB4, 0xD8), (0xFF, 0x88, 0x00)


@pytest.fixture(scope="module")
def browser() -> Iterator[Chromium]:
    with Chromium() as c:
        yield c


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """Run directories: the head-on example without SAA, and the synthetic airspace hour."""
    root = tmp_path_factory.mktemp("browser")
    cfg = apply_overrides(load_scenario(example_path("head_on")), {"saa.equipped": "none"})
    scenario = root / "head_on.toml"
    scenario.write_text(resolved_config_toml(cfg))
    run_scenario(scenario, root / "two")
    write_synthetic_run(root / "airspace")
    return {"two": root / "two", "airspace": root / "airspace"}


def check_decoded(page: Page, run_dir: Path, k: int) -> None:
    """The page's decoded state of every aircraft at frame k matches the Parquet rows."""
    t = page.evaluate(f"hasimReplay.frameTime({k})")
    table = pq.read_table(
        run_dir / "trajectories.parquet", filters=[("world", "=", 0), ("t_s", "=", t)]
    )
    rows = {r["id"]: r for r in table.to_pylist()}
    for aid, x, y, alt, spd, hdg, vs, level, active, in_los in page.evaluate(
        f"hasimReplay.aircraftAt({k})"
    ):
        r = rows[aid]
        assert active == r["active"]
        if not active:
            continue
        assert in_los == r["in_los"] and level == r["level"]
        assert abs(x - r["x_m"] / NM) < 6 / NM and abs(y - r["y_m"] / NM) < 6 / NM
        assert abs(alt - m_to_ft(r["z_m"])) <= 0.5 + 1e-6
        v = np.sqrt(r["vx_mps"] ** 2 + r["vy_mps"] ** 2 + r["vz_mps"] ** 2)
        assert abs(spd - mps_to_kt(v)) <= 0.5 + 1e-6
        assert abs((hdg - np.degrees(r["heading_rad"]) + 180) % 360 - 180) <= 0.5 + 1e-6
        assert 0 <= hdg < 360 and abs(vs - mps_to_fpm(r["vz_mps"])) <= 5 + 1e-6


def active_at(run_dir: Path, t: float) -> dict[str, tuple[float, float]]:
    """Recorded (x, y) in nm of the aircraft active at time ``t`` (world 0)."""
    table = pq.read_table(
        run_dir / "trajectories.parquet",
        columns=["id", "x_m", "y_m"],
        filters=[("world", "=", 0), ("t_s", "=", t), ("active", "=", True)],
    )
    x, y = table["x_m"].to_numpy() / NM, table["y_m"].to_numpy() / NM
    return {str(i): (a, b) for i, a, b in zip(table["id"].to_pylist(), x, y, strict=True)}


def check_affine(drawn: list[list[Any]], truth: dict[str, tuple[float, float]]) -> np.ndarray:
    """Fit px = a x + b, py = -a y + c; assert the residual is below half a pixel."""
    assert sorted(d[0] for d in drawn) == sorted(truth)
    xy = np.array([truth[d[0]] for d in drawn])
    pix = np.array([[d[1], d[2]] for d in drawn])
    n = len(drawn)
    rows = np.zeros((2 * n, 3))
    rows[:n, 0], rows[:n, 1] = xy[:, 0], 1.0
    rows[n:, 0], rows[n:, 2] = -xy[:, 1], 1.0
    rhs = np.concatenate([pix[:, 0], pix[:, 1]])
    coef, *_ = np.linalg.lstsq(rows, rhs, rcond=None)
    assert coef[0] > 0
    assert np.abs(rows @ coef - rhs).max() < 0.5
    return coef


def count_near(img: np.ndarray, rgb: tuple[int, int, int], tol: int = 40) -> int:
    """Pixels within ``tol`` (per channel, 0-255) of ``rgb``."""
    diff = np.abs(img[..., :3].astype(int) - np.array(rgb)).max(axis=-1)
    return int((diff <= tol).sum())


def open_page(browser: Chromium, html: Path) -> Page:
    page = browser.new_page()
    page.open(html, W, H)
    end = time.monotonic() + 30
    while not page.evaluate("!!(window.hasimReplay && window.hasimReplay.ready)"):
        assert time.monotonic() < end, "the page never became ready"
        time.sleep(0.05)
    return page


def draw_times(page: Page, n: int = 100) -> dict[str, float]:
    """Statistics of ``n`` draws, one per animation frame, spread over the run."""
    stats: dict[str, float] = json.loads(
        page.evaluate(
            f"""new Promise(done => {{
              const h = hasimReplay, n = {n}; let i = 0; h.resetStats();
              const t0 = performance.now();
              const step = () => {{
                if (i >= n) {{
                  const s = h.drawStats(); s.fps = n / ((performance.now() - t0) / 1000);
                  done(JSON.stringify(s)); return;
                }}
                h.setFrame(Math.floor(i * (h.nFrames - 1) / (n - 1))); i++;
                requestAnimationFrame(step);
              }};
              requestAnimationFrame(step); }})"""
        )
    )
    return stats


@pytest.mark.parametrize("name", ["two", "airspace"])
def test_replay_in_browser(
    name: str, runs: dict[str, Path], browser: Chromium, tmp_path: Path
) -> None:
    run = runs[name]
    t0 = time.perf_counter()
    html = build_replay(run, tmp_path / f"replay_{name}.html")
    t_build = time.perf_counter() - t0
    page = open_page(browser, html)
    t_load = time.perf_counter() - t0 - t_build
    h = "window.hasimReplay"
    n_frames, n_aircraft = page.evaluate(f"[{h}.nFrames, {h}.nAircraft]")
    assert (n_frames, n_aircraft) == ((451, 2) if name == "two" else (1800, 191))

    # frame 0: exactly the active aircraft, where the data put them
    assert page.evaluate(f"{h}.frame()") == 0
    truth0 = active_at(run, page.evaluate(f"{h}.frameTime(0)"))
    assert page.evaluate(f"{h}.drawnCount()") == len(truth0) > 0
    drawn0 = page.evaluate(f"{h}.positionsDrawn()")
    coef = check_affine(drawn0, truth0)
    assert abs(coef[0] / page.evaluate(f"{h}.planScale()") - 1) < 1e-3  # px per nm as drawn
    check_decoded(page, run, 0)

    # the hook's setFrame moves them, consistently with the data at that frame
    k1 = n_frames // 3
    assert page.evaluate(f"{h}.setFrame({k1})") == k1
    drawn1 = page.evaluate(f"{h}.positionsDrawn()")
    truth1 = active_at(run, page.evaluate(f"{h}.frameTime({k1})"))
    assert page.evaluate(f"{h}.drawnCount()") == len(truth1)
    check_affine(drawn1, truth1)
    check_decoded(page, run, k1)
    predicted = np.array(
        [
            [coef[0] * truth1[d[0]][0] + coef[1], -coef[0] * truth1[d[0]][1] + coef[2]]
            for d in drawn1
        ]
    )
    assert np.abs(predicted - np.array([d[1:] for d in drawn1])).max() < 0.5  # the same map
    before = {d[0]: (d[1], d[2]) for d in drawn0}
    moved = [
        np.hypot(d[1] - before[d[0]][0], d[2] - before[d[0]][1]) for d in drawn1 if d[0] in before
    ]
    assert moved and max(moved) > 5.0

    # an input event on the slider element does the same
    k2 = (2 * n_frames) // 3
    page.evaluate(
        f"(() => {{ const s = document.getElementById('slider'); s.value = '{k2}';"
        " s.dispatchEvent(new Event('input', {bubbles: true})); })()"
    )
    assert page.evaluate(f"{h}.frame()") == k2
    drawn2 = page.evaluate(f"{h}.positionsDrawn()")
    check_affine(drawn2, active_at(run, page.evaluate(f"{h}.frameTime({k2})")))
    assert drawn2 != drawn1

    # colour toggle and play button
    page.evaluate("document.getElementById('col-level').click()")
    assert page.evaluate(f"{h}.coloring()") == "level"
    page.evaluate("document.getElementById('col-kind').click()")
    page.evaluate(f"{h}.setFrame(0); document.getElementById('play').click()")
    time.sleep(0.6)
    assert page.evaluate(f"{h}.isPlaying()") and page.evaluate(f"{h}.frame()") > 0
    page.evaluate("document.getElementById('play').click()")
    assert not page.evaluate(f"{h}.isPlaying()")

    # a frame with a loss of separation, if any (the head-on run has one)
    k_los = page.evaluate(
        f"(() => {{ for (let k = 0; k < {h}.nFrames; k++) if ({h}.losPairs(k) > 0) return k;"
        " return -1; })()"
    )
    if name == "two":
        assert k_los > 0
    k_shot = max(k_los, k1)
    page.evaluate(f"{h}.setFrame({k_shot})")
    assert page.evaluate(f"{h}.losPairs()") == (
        1 if name == "two" else page.evaluate(f"{h}.losPairs({k_shot})")
    )
    page.evaluate("new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)))")
    png = page.screenshot(tmp_path / f"replay_{name}.png")
    img = np.asarray(mpimg.imread(io.BytesIO(png), format="png"))
    img8 = np.rint(img * 255).astype(np.uint8) if img.dtype.kind == "f" else img
    assert img8.shape[:2] == (H, W)
    rgb = img8[..., :3].astype(np.int64)
    packed = (rgb[..., 0] << 16 | rgb[..., 1] << 8 | rgb[..., 2]).ravel()
    colours, counts = np.unique(packed, return_counts=True)
    assert colours.size >= 200  # text, grid, markers, trails: far from blank
    assert 1 - counts.max() / packed.size > 0.2  # not one flat colour
    assert count_near(img8, MANNED_RGB) >= 40 * (1 if name == "two" else 20)
    assert count_near(img8, UAS_RGB) >= 20
    if name == "two":
        assert count_near(img8, LOS_RGB) >= 30

    stats = draw_times(page)
    print(
        f"\n[{name}] {html.stat().st_size / 1e6:.2f} MB, build {t_build:.2f} s, "
        f"load {t_load:.2f} s, draw median {stats['median']:.1f} ms, "
        f"p95 {stats['p95']:.1f} ms, max {stats['max']:.1f} ms, {stats['fps']:.0f} frames/s; "
        f"screenshot {tmp_path / f'replay_{name}.png'}"
    )
    assert stats["n"] == 100 and stats["median"] < 50.0
    assert page.errors == []
    assert all(u.startswith(("file:", "data:", "about:")) for u in page.requests), page.requests
    page.close()


CLIPPED_JS = """(() => {
  const bad = [];
  for (const id of ['now', 'run', 'legend', 'pairs']) {
    const box = document.getElementById(id);
    if (!box) continue;
    const panel = box.closest('.panel').getBoundingClientRect();
    for (const e of box.querySelectorAll('dd, dt, span, td, th, div')) {
      const r = e.getBoundingClientRect();
      if (r.width === 0) continue;
      const out = r.right > panel.right + 0.5 || r.left < panel.left - 0.5;
      if (e.scrollWidth > e.clientWidth + 1 || out)
        bad.push(id + ': ' + e.tagName + ' "' + e.textContent.slice(0, 40) + '" ' +
                 Math.round(r.left) + '-' + Math.round(r.right) + ' in ' +
                 Math.round(panel.left) + '-' + Math.round(panel.right));
    }
  }
  return bad;
})()"""


@pytest.mark.parametrize("width", [1400, 1920])
def test_side_panel_values_are_not_clipped(
    width: int, runs: dict[str, Path], browser: Chromium, tmp_path: Path
) -> None:
    """Issue 16 item 6: every value of the side panel (this frame, the run, the legend,
    the LoS table) lies inside the panel and shows whole, at 1400 and 1920 px wide."""
    html = build_replay(runs["airspace"], tmp_path / "replay.html")
    page = browser.new_page()
    page.open(html, width, 900)
    end = time.monotonic() + 30
    while not page.evaluate("!!(window.hasimReplay && window.hasimReplay.ready)"):
        assert time.monotonic() < end, "the page never became ready"
        time.sleep(0.05)
    page.evaluate("window.hasimReplay.setFrame(900)")
    assert page.evaluate(CLIPPED_JS) == []
    assert page.evaluate("document.getElementById('run').children.length") >= 8
    # the check can fail: squeezed to 90 px, the panel's values overflow it
    page.evaluate(
        "document.querySelector('main').style.gridTemplateColumns = '1fr 1fr 90px';"
        "window.dispatchEvent(new Event('resize'))"
    )
    assert page.evaluate(CLIPPED_JS) != []
