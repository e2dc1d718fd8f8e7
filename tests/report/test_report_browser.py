"""The report page in headless Debian Chromium: every figure renders, no console error, no
request other than file: or data:. Skipped (with the reason) where chromium is absent.

The screenshot is written to ``$BCNAV_SCREENSHOT_DIR`` when set (to look at it), else tmp.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from report_browser_check import check_page, chromium_missing_reason
from eval_factories import synthetic_trials

from bcnav_pipeline.config import ReportParams
from bcnav_pipeline.report.build import ReportInputs, build_report

pytestmark = pytest.mark.skipif(chromium_missing_reason() is not None,
                                reason=str(chromium_missing_reason()))


def test_report_renders_in_chromium(tmp_path: Path) -> None:
    trials, worlds, demos = synthetic_trials(trials_per_task=4)
    art = build_report(ReportInputs(trials=trials, worlds={n: w for n, w in worlds.values()},
                                    human_demos=demos,
                                    protocol={"max_decisions": 100, "decision_time_s": 4.0,
                                              "baseline_time_budget_s": 400.0}),
                       ReportParams(bootstrap_samples=100))
    page = tmp_path / "index.html"
    page.write_text(art.html, encoding="utf-8")
    shot_dir = Path(os.environ.get("BCNAV_SCREENSHOT_DIR", tmp_path))
    shot_dir.mkdir(parents=True, exist_ok=True)
    shot = shot_dir / "report_screenshot.png"

    result = check_page(page, shot)

    assert result["href"] == page.resolve().as_uri()
    assert result["figures"] == 4
    assert len(result["imgs"]) == 2
    for img in result["imgs"]:
        assert img["complete"] and img["w"] > 100 and img["h"] > 100, img
    assert len(result["svgs"]) == 2
    for svg in result["svgs"]:
        assert svg["w"] > 300 and svg["h"] > 100 and svg["n"] > 50, svg
    errors = [e for e in result["console"] if e.get("level") in ("SEVERE", "WARNING")]
    assert errors == []
    external = [u for u in result["requests"] + result["resources"]
                if not u.startswith(("file:", "data:"))]
    assert external == []
    assert shot.stat().st_size > 50_000
