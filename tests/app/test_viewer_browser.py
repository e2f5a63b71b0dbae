"""The viewer in a real headless browser (Debian's chromium through chromedriver, WebGL through
SwiftShader) with every host but loopback unresolvable: the page draws a robot (the canvas
changes when the robot is hidden), the slider moves it (two captures differ, the drawn tool sits
at the plan's end effector), no request leaves the page, the console has no errors. Both the
offline file of `mmplan view` and the service's /viewer (by plan_id and by the file picker).

Skipped only when no browser can be had (chromium and chromedriver missing and not installable
with apt-get); the skip reason says so.
"""

from __future__ import annotations

import base64
import io
import json
import socket
import threading
import time
from pathlib import Path
from urllib.parse import urlparse

import numpy as np
import pytest
from browser import headless_chrome

from app import cli, examples
from app.viewer import render_html

pytestmark = pytest.mark.browser

@pytest.fixture(scope="module")
def driver():
    # WebGL without a GPU: ANGLE on SwiftShader (software)
    drv = headless_chrome("--use-gl=angle", "--use-angle=swiftshader",
                          "--enable-unsafe-swiftshader")
    yield drv
    drv.quit()


@pytest.fixture(scope="module")
def planned(tmp_path_factory) -> dict:
    """A real plan (the ellipse at every third sample) by `mmplan plan`, its request and page."""
    folder = tmp_path_factory.mktemp("viewer-browser")
    request = examples.example("ellipse")
    request["trajectory"] = {k: v[::3] for k, v in request["trajectory"].items()}
    request_path = folder / "ellipse.json"
    request_path.write_text(json.dumps(request))
    assert cli.main(["plan", str(request_path), "--quiet"]) == 0
    plan_path = folder / "ellipse.plan.json"
    plan = json.loads(plan_path.read_text())
    page = folder / "ellipse.plan.html"
    page.write_text(render_html(plan, request))
    return {"plan": plan, "request": request, "plan_path": plan_path,
            "request_path": request_path, "page": page}


def _requests(drv) -> list[str]:
    """URLs the page asked for (blocked ones too: a blocked try is still a try)."""
    urls = []
    for entry in drv.get_log("performance"):
        msg = json.loads(entry["message"])["message"]
        if msg.get("method") == "Network.requestWillBeSent":
            urls.append(msg["params"]["request"]["url"])
    return urls


def _console_errors(drv) -> list[str]:
    return [e["message"] for e in drv.get_log("browser") if e["level"] == "SEVERE"]


def _wait(drv, timeout_s: float, what: str, fn):
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        try:
            value = fn()
        except Exception:  # noqa: BLE001 - not there yet
            value = None
        if value:
            return value
        time.sleep(0.2)
    drv.save_screenshot("/tmp/mmplan-viewer-failure.png")
    pytest.fail(f"timed out waiting for {what} (screenshot /tmp/mmplan-viewer-failure.png); "
                f"console: {_console_errors(drv)}")


def _canvas(drv) -> np.ndarray:
    """The 3-D canvas' pixels (RGB) as the page drew them."""
    from PIL import Image

    data_url = drv.execute_script("return document.getElementById('view3d').toDataURL()")
    png = base64.b64decode(data_url.split(",", 1)[1])
    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(int)


def _changed_pixels(a: np.ndarray, b: np.ndarray) -> int:
    return int(np.count_nonzero(np.abs(a - b).sum(axis=2) > 30))


def _check_drawn_and_moving(drv, plan: dict) -> None:
    """A non-blank robot, moved by the slider to where the plan puts its tool."""
    first = _canvas(drv)
    assert len(np.unique(first.reshape(-1, 3), axis=0)) > 50, "the 3-D view is blank"
    drv.execute_script("window.mmplanViewer.setRobotVisible(false)")
    without_robot = _canvas(drv)
    drv.execute_script("window.mmplanViewer.setRobotVisible(true)")
    assert _changed_pixels(first, without_robot) > 2000, "no robot drawn"
    # the slider, as a user drags it: its input event moves the robot
    k = len(plan["times"]) // 2
    drv.execute_script("const s = document.getElementById('slider'); s.value = arguments[0];"
                       "s.dispatchEvent(new Event('input'));", plan["times"][k])
    time.sleep(0.3)
    moved = _canvas(drv)
    assert _changed_pixels(first, moved) > 500, "the slider did not move the robot"
    tool = drv.execute_script("return window.mmplanViewer.toolWorldPosition()")
    assert np.linalg.norm(np.array(tool) - plan["end_effector"]["positions"][k]) < 1e-3
    shown = drv.find_element("id", "t-now").text
    assert float(shown) == pytest.approx(plan["times"][k], abs=0.006)


def test_offline_page_draws_the_robot_moves_it_and_loads_nothing(driver, planned):
    driver.get_log("performance")
    driver.get_log("browser")
    driver.get(planned["page"].as_uri())
    _wait(driver, 60, "the viewer", lambda: driver.execute_script(
        "return window.mmplanViewer && window.mmplanViewer.ready"))
    _check_drawn_and_moving(driver, planned["plan"])
    # playback at real speed moves time forward
    driver.execute_script("window.mmplanViewer.setTime(0); window.mmplanViewer.play()")
    time.sleep(1.0)
    t_s = driver.execute_script("window.mmplanViewer.pause(); return window.mmplanViewer.state.t")
    assert 0.5 < t_s < 2.5
    # a cyclic plan runs on into its next lap
    driver.execute_script("const v = window.mmplanViewer;"
                          "v.setTime(v.scene.frames.t_s.at(-1) - 0.2); v.play()")
    time.sleep(0.8)
    lap, t_s = driver.execute_script("const v = window.mmplanViewer; v.pause();"
                                     "return [v.state.lap, v.state.t]")
    assert lap == 2 and 0.1 < t_s < 1.5
    assert driver.find_element("id", "lap").text == "lap 2"
    driver.save_screenshot("/tmp/mmplan-viewer.png")
    urls = _requests(driver)
    assert all(u.startswith(("file:", "data:", "blob:")) for u in urls), urls
    assert _console_errors(driver) == []


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def viewer_service(planned):
    """The viewer router and a stand-in GET /plans/{id} (the service's) on a loopback port."""
    import uvicorn
    from fastapi import FastAPI
    from fastapi.responses import JSONResponse

    from app.viewer.router import router

    app = FastAPI()
    app.include_router(router)

    @app.get("/plans/{plan_id}")
    def recent_plan(plan_id: str):
        if plan_id != "p123":
            return JSONResponse({"status": "unknown_plan", "message": "no such plan"}, 404)
        return {**planned["plan"], "plan_id": plan_id}

    port = _free_port()
    server = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=port, log_level="error"))
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    end = time.monotonic() + 20
    while not server.started and time.monotonic() < end:
        time.sleep(0.05)
    yield f"http://127.0.0.1:{port}"
    server.should_exit = True
    thread.join(10)


def test_service_viewer_loads_a_plan_by_id_from_its_own_origin_only(driver, viewer_service,
                                                                     planned):
    own = urlparse(viewer_service).netloc
    driver.get_log("performance")
    driver.get_log("browser")
    driver.get(viewer_service + "/viewer?plan_id=p123")
    _wait(driver, 60, "the plan by id", lambda: driver.execute_script(
        "return window.mmplanViewer && window.mmplanViewer.ready"))
    assert driver.execute_script("return window.mmplanViewer.scene.plan_id") == "p123"
    _check_drawn_and_moving(driver, planned["plan"])
    hosts = {urlparse(u).netloc for u in _requests(driver) if u.startswith("http")}
    assert hosts == {own}, hosts
    assert _console_errors(driver) == []


def test_service_viewer_opens_plan_and_request_from_the_file_picker(driver, viewer_service,
                                                                   planned):
    driver.get_log("browser")
    driver.get(viewer_service + "/viewer")
    picker = _wait(driver, 30, "the file picker", lambda: driver.find_element("id", "file"))
    # A clean-clone CI run once timed out below with the picker untouched and no console
    # error (cause not found; alone it passes): this rules out picking before the page's
    # script listens.
    _wait(driver, 30, "the picker's handler", lambda: driver.execute_script(
        "return document.body.dataset.picker === 'ready'"))
    picker.send_keys(f"{Path(planned['plan_path'])}\n{Path(planned['request_path'])}")
    _wait(driver, 60, "the picked plan", lambda: driver.execute_script(
        "return window.mmplanViewer && window.mmplanViewer.ready"))
    requested = driver.execute_script("return window.mmplanViewer.scene.paths.requested.length")
    assert requested == len(planned["request"]["trajectory"]["positions"])
    assert _console_errors(driver) == []
    driver.save_screenshot("/tmp/mmplan-viewer-service.png")


def test_service_viewer_says_so_when_the_plan_id_is_unknown(driver, viewer_service):
    driver.get(viewer_service + "/viewer?plan_id=nope")
    error = _wait(driver, 30, "the error line", lambda: driver.find_element(
        "id", "load-error").text)
    assert "no such plan" in error
