"""Debian's headless chromium through chromedriver, for the browser tests.

Skips the calling test, saying so, only when no browser can be had: chromium and chromedriver
are missing and cannot be installed with apt-get (.ci/run installs them beforehand). Every host
but loopback is unresolvable, so a page that loads anything from a CDN or font host fails.
"""

from __future__ import annotations

import os
import shutil
import subprocess

import pytest

CHROMIUM_NAMES = ("chromium", "chromium-browser", "google-chrome")
COMMON_ARGS = ("--headless=new", "--no-sandbox", "--disable-dev-shm-usage",
               "--window-size=1400,1000",
               # nothing but loopback resolves: a CDN or font host would fail
               "--host-resolver-rules=MAP * ~NOTFOUND, EXCLUDE 127.0.0.1")


def _find_browser() -> tuple[str | None, str | None]:
    browser = next((p for p in map(shutil.which, CHROMIUM_NAMES) if p), None)
    return browser, shutil.which("chromedriver")


def _try_install() -> str:
    if os.geteuid() != 0 or not shutil.which("apt-get"):
        return "not root or no apt-get"
    try:
        subprocess.run(["apt-get", "update", "-qq"], capture_output=True, timeout=300)
        res = subprocess.run(["apt-get", "install", "-y", "-qq", "chromium", "chromium-driver"],
                             capture_output=True, text=True, timeout=900,
                             env={**os.environ, "DEBIAN_FRONTEND": "noninteractive"})
    except (OSError, subprocess.TimeoutExpired) as exc:
        return f"apt-get failed: {exc}"
    return "" if res.returncode == 0 else f"apt-get failed: {res.stderr[-300:]}"


def headless_chrome(*extra_args: str):  # noqa: ANN201 - a selenium WebDriver
    """A chromium WebDriver with :data:`COMMON_ARGS` and ``extra_args``, logging the browser's
    console and network (performance) events; skips the test when none can be had."""
    webdriver = pytest.importorskip("selenium.webdriver",
                                    reason="SKIPPED browser test: selenium is not installed")
    from selenium.webdriver.chrome.service import Service

    browser, chromedriver = _find_browser()
    why = ""
    if not (browser and chromedriver):
        why = _try_install()
        browser, chromedriver = _find_browser()
    if not (browser and chromedriver):
        pytest.skip(f"SKIPPED browser test: no headless chromium/chromedriver and none could be "
                    f"installed ({why or 'apt-get install chromium chromium-driver'})")
    opts = webdriver.ChromeOptions()
    opts.binary_location = browser
    for arg in (*COMMON_ARGS, *extra_args):
        opts.add_argument(arg)
    opts.set_capability("goog:loggingPrefs", {"performance": "ALL", "browser": "ALL"})
    drv = webdriver.Chrome(service=Service(chromedriver), options=opts)
    drv.set_page_load_timeout(60)
    return drv
