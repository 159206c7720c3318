"""Open a page in a real headless browser: Debian's ``chromium`` driven through ``chromedriver`` with
selenium (the ``dev`` extra). Used by the viewer's browser test and benchmark; nothing is downloaded
(the system's browser and driver only) and the browser gets a fresh profile that is removed afterwards.
"""

from __future__ import annotations

import contextlib
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path

from uavai.errors import UavaiError

CHROMIUM = "/usr/bin/chromium"
CHROMEDRIVER = "/usr/bin/chromedriver"
FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
         "--disable-component-update", "--disable-sync", "--no-first-run", "--window-size=1280,900")


def browser_available() -> bool:
    """Whether the system's Chromium, its driver and selenium are installed."""
    try:
        import selenium  # noqa: F401
    except ImportError:
        return False
    return Path(CHROMIUM).exists() and Path(CHROMEDRIVER).exists()


@contextlib.contextmanager
def headless_chromium() -> Iterator:
    """A selenium WebDriver on headless Chromium, with the browser console log recorded."""
    if not browser_available():
        raise UavaiError(f"headless browser: needs {CHROMIUM}, {CHROMEDRIVER} (apt-get install chromium "
                         "chromium-driver) and selenium (pip install selenium)")
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    profile = tempfile.mkdtemp(prefix="uavai-chromium-")
    options = webdriver.ChromeOptions()
    options.binary_location = CHROMIUM
    for flag in (*FLAGS, f"--user-data-dir={profile}"):
        options.add_argument(flag)
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    driver = webdriver.Chrome(options=options, service=Service(CHROMEDRIVER))
    try:
        yield driver
    finally:
        driver.quit()
        shutil.rmtree(profile, ignore_errors=True)


__all__ = ["CHROMEDRIVER", "CHROMIUM", "FLAGS", "browser_available", "headless_chromium"]
