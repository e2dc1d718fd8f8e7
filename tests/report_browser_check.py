"""Open a local HTML file in headless Debian Chromium (selenium + /usr/bin/chromedriver) and
report what rendered. Shared by tests/test_report_browser.py; runnable by hand:

    python tests/report_browser_check.py reports/index.html /tmp/shot.png
"""

from __future__ import annotations

import json
import shutil
import sys
import tempfile
from pathlib import Path

CHROMIUM = "/usr/bin/chromium"
CHROMEDRIVER = "/usr/bin/chromedriver"


def chromium_missing_reason() -> str | None:
    """Why the browser check cannot run here, or None when it can."""
    for path in (CHROMIUM, CHROMEDRIVER):
        if not Path(path).exists():
            return f"{path} not installed (apt-get install -y chromium chromium-driver)"
    try:
        import selenium  # noqa: F401
    except ImportError:
        return "python package selenium not installed"
    return None


_PROBE = """
const imgs = Array.from(document.images).map(i => ({alt: i.alt, complete: i.complete,
  w: i.naturalWidth, h: i.naturalHeight, src: i.src.slice(0, 30)}));
const svgs = Array.from(document.querySelectorAll('figure svg')).map(s => {
  const r = s.getBoundingClientRect(); return {w: r.width, h: r.height,
  n: s.querySelectorAll('path, rect, use, text').length}; });
const resources = performance.getEntriesByType('resource').map(e => e.name);
return {imgs: imgs, svgs: svgs, resources: resources, href: location.href,
        figures: document.querySelectorAll('figure').length,
        height: document.documentElement.scrollHeight};
"""


def check_page(html_path: Path, screenshot_path: Path, width_px: int = 1280) -> dict:
    """Load ``html_path``; return {imgs, svgs, resources, console, figures, ...} and save a
    full-page screenshot to ``screenshot_path``."""
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    profile = tempfile.mkdtemp(prefix="bcnav-chromium-")
    opts = webdriver.ChromeOptions()
    opts.binary_location = CHROMIUM
    for flag in ("--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                 "--disable-component-update", "--no-first-run", "--disable-dev-shm-usage",
                 f"--user-data-dir={profile}", f"--window-size={width_px},1000"):
        opts.add_argument(flag)
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL", "performance": "ALL"})
    driver = webdriver.Chrome(service=Service(CHROMEDRIVER), options=opts)
    try:
        driver.get("about:blank")
        driver.get_log("performance")  # drop the start-up tab's requests
        driver.get_log("browser")
        driver.get(Path(html_path).resolve().as_uri())
        result = driver.execute_script(_PROBE)
        result["console"] = [e for e in driver.get_log("browser")]
        requests = []
        for entry in driver.get_log("performance"):
            msg = json.loads(entry["message"])["message"]
            if msg.get("method") == "Network.requestWillBeSent":
                requests.append(msg["params"]["request"]["url"])
        result["requests"] = requests
        height = int(result["height"])
        driver.set_window_size(width_px, min(max(height, 800), 16000))
        driver.save_screenshot(str(screenshot_path))
    finally:
        driver.quit()
        shutil.rmtree(profile, ignore_errors=True)
    return result


if __name__ == "__main__":
    print(json.dumps(check_page(Path(sys.argv[1]), Path(sys.argv[2])), indent=1)[:4000])
