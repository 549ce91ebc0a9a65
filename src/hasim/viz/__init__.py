"""Pictures of hasim runs and studies (DESIGN 11): figures, the replay page, report pages.

Plain data in (arrays, dicts, :class:`hasim.stats.FigureStats`): ``viz`` knows how to
draw, not what a study means, and imports no study, no runner and no training code.
"""

from __future__ import annotations

from hasim.viz.replay import DEFAULT_MAX_FRAMES, REQUIRED_COLUMNS, build_replay, select_frames

__all__ = ["DEFAULT_MAX_FRAMES", "REQUIRED_COLUMNS", "build_replay", "select_frames"]
