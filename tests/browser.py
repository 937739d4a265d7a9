"""Open a page in Debian's headless Chromium (through ChromeDriver) and look at it."""

from __future__ import annotations

import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar

import numpy as np
import pytest

CHROMIUM = "/usr/bin/chromium"
CHROMEDRIVER = "/usr/bin/chromedriver"

_T = TypeVar("_T")
_NO_BROWSER = pytest.mark.skipif(
    not (Path(CHROMIUM).exists() and Path(CHROMEDRIVER).exists()),
    reason="Debian chromium/chromium-driver not installed (make browser-deps)",
)


def needs_browser(test: _T) -> _T:
    """A test that drives the headless browser: the ``browser`` marker, skipped without Chromium,
    and in the whole suite only (``slow``: starting Chromium costs seconds; tests/tiers.py)."""
    marked: _T = pytest.mark.slow(pytest.mark.browser(_NO_BROWSER(test)))
    return marked


@dataclass
class Rendered:
    tables: int
    table_cells: int
    images: list[dict[str, Any]]
    videos: int
    text: str
    screenshot: np.ndarray  # RGB


def render(path: Path, width: int = 1280, height: int = 2400) -> Rendered:
    import cv2
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    profile = tempfile.mkdtemp(prefix="longvil-chromium-")
    opts = webdriver.ChromeOptions()
    opts.binary_location = CHROMIUM
    for flag in (
        "--headless=new", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync",
        "--disable-dev-shm-usage", f"--window-size={width},{height}", f"--user-data-dir={profile}",
    ):  # fmt: skip
        opts.add_argument(flag)
    driver = webdriver.Chrome(service=Service(CHROMEDRIVER), options=opts)
    try:
        driver.get(path.resolve().as_uri())
        info = driver.execute_script(
            "return {tables: document.querySelectorAll('table').length,"
            " cells: document.querySelectorAll('td').length,"
            " videos: document.querySelectorAll('video').length,"
            " text: document.body.innerText,"
            " images: [...document.images].map(i => { const r = i.getBoundingClientRect();"
            "   return {alt: i.alt, complete: i.complete, w: i.naturalWidth, h: i.naturalHeight,"
            "   x: r.left + window.scrollX, y: r.top + window.scrollY, cw: r.width, ch: r.height}; })}"
        )
        png = driver.get_screenshot_as_png()
    finally:
        driver.quit()
        shutil.rmtree(profile, ignore_errors=True)
    shot = cv2.cvtColor(
        cv2.imdecode(np.frombuffer(png, np.uint8), cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB
    )
    return Rendered(
        info["tables"], info["cells"], info["images"], info["videos"], info["text"], shot
    )


def has_table_grid(shot: np.ndarray) -> bool:
    """The screenshot shows table borders: long runs of the border grey on some rows."""
    grey = np.all(np.abs(shot.astype(int) - (215, 219, 229)) < 12, axis=2)
    return bool((grey.sum(axis=1) > 200).sum() >= 6)


def image_region(page: Rendered, index: int = 0) -> np.ndarray:
    """The screenshot pixels where image ``index`` is drawn (clipped to the screenshot)."""
    i = page.images[index]
    x0, y0 = max(0, int(i["x"])), max(0, int(i["y"]))
    x1 = min(page.screenshot.shape[1], int(i["x"] + i["cw"]))
    y1 = min(page.screenshot.shape[0], int(i["y"] + i["ch"]))
    return page.screenshot[y0:y1, x0:x1]


def colourful_fraction(shot: np.ndarray) -> float:
    """Share of saturated pixels (plots and images are colourful, text and tables are not)."""
    import cv2

    hsv = cv2.cvtColor(shot, cv2.COLOR_RGB2HSV)
    return float(((hsv[..., 1] > 80) & (hsv[..., 2] > 60)).mean())
