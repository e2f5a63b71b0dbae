"""/docs and /redoc in a real headless browser (Debian's chromium through chromedriver), with
every host but the service's own made unresolvable: the pages must render from vendored assets,
list /plan, and Swagger UI's "Try it out" on the ellipse example must return 200.

Skipped only when no browser can be had: chromium and chromedriver are missing and cannot be
installed with apt-get (.ci/run installs them beforehand); the skip reason says so.
"""

from __future__ import annotations

import json
import time
from urllib.parse import urlparse

import pytest
from browser import headless_chrome

pytestmark = pytest.mark.browser

@pytest.fixture(scope="module")
def driver():
    drv = headless_chrome("--disable-gpu")
    yield drv
    drv.quit()


@pytest.fixture(scope="module")
def docs_service(service):
    """The running service of conftest.py."""
    return service


def _requested_hosts(drv) -> set[str]:
    """Hosts the page fetched from; loads the page's content policy blocked never left it."""
    urls: dict[str, str] = {}
    blocked: set[str] = set()
    for entry in drv.get_log("performance"):
        msg = json.loads(entry["message"])["message"]
        params = msg.get("params", {})
        if msg.get("method") == "Network.requestWillBeSent":
            urls[params["requestId"]] = params["request"]["url"]
        elif msg.get("method") == "Network.loadingFailed" and params.get("blockedReason"):
            blocked.add(params["requestId"])
    return {urlparse(u).netloc for rid, u in urls.items()
            if rid not in blocked and u.startswith(("http://", "https://"))}


def _wait(drv, timeout_s: float, what: str, fn):
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        try:
            value = fn()
        except Exception:  # noqa: BLE001 - element not there yet
            value = None
        if value:
            return value
        time.sleep(0.2)
    drv.save_screenshot("/tmp/mmplan-docs-failure.png")
    pytest.fail(f"timed out waiting for {what} (screenshot /tmp/mmplan-docs-failure.png)")


def test_swagger_ui_offline_lists_plan_and_try_it_out_returns_200(driver, docs_service):
    from selenium.webdriver.common.by import By

    url = docs_service.url
    own_host = urlparse(url).netloc
    driver.get_log("performance")  # drop earlier entries
    driver.get(url + "/docs")
    block = _wait(driver, 30, "the POST /plan operation",
                  lambda: driver.find_element(By.ID, "operations-planning-plan_plan_post"))
    paths = [e.text for e in driver.find_elements(By.CSS_SELECTOR, ".opblock-summary-path")]
    assert "/plan" in paths and "/health" in paths
    block.find_element(By.CSS_SELECTOR, ".opblock-summary").click()
    _wait(driver, 10, "Try it out", lambda: block.find_element(By.CSS_SELECTOR, ".try-out__btn")
          ).click()
    body = _wait(driver, 10, "the request body editor",
                 lambda: block.find_element(By.CSS_SELECTOR, "textarea.body-param__text"))
    assert '"cyclic": true' in body.get_attribute("value")  # the ellipse example is filled in
    block.find_element(By.CSS_SELECTOR, "button.execute").click()
    status = _wait(driver, 120, "the live response",
                   lambda: block.find_element(
                       By.CSS_SELECTOR, ".live-responses-table .response .response-col_status"
                   ).text.strip())
    assert status.startswith("200"), status
    answer = block.find_element(By.CSS_SELECTOR, ".live-responses-table .highlight-code").text
    assert '"status": "solved' in answer
    hosts = _requested_hosts(driver)
    assert hosts == {own_host}, f"the docs page fetched from other hosts: {hosts - {own_host}}"
    driver.save_screenshot("/tmp/mmplan-docs.png")


def test_redoc_offline_renders_plan(driver, docs_service):
    from selenium.webdriver.common.by import By

    url = docs_service.url
    own_host = urlparse(url).netloc
    driver.get_log("performance")
    driver.get(url + "/redoc")
    _wait(driver, 30, "ReDoc's rendering of /plan",
          lambda: "Plan a whole-body motion" in driver.find_element(By.TAG_NAME, "body").text)
    text = driver.find_element(By.TAG_NAME, "body").text
    assert "/plan" in text or "plan" in text.lower()
    hosts = _requested_hosts(driver)
    assert hosts == {own_host}, f"ReDoc fetched from other hosts: {hosts - {own_host}}"
    driver.save_screenshot("/tmp/mmplan-redoc.png")
