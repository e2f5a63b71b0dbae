"""A 3-D plan viewer: one self-contained HTML page per plan (``mmplan view``), and the same page
served at ``GET /viewer`` where a plan JSON is loaded from a file picker or by ``plan_id``.

The page draws the robot from its URDF shapes (boxes, cylinders, spheres; a skeleton of link
frames when the URDF has none), the base's path on the floor, the requested and the achieved
tool path, the request's obstacles and a floor grid, with a time slider, real-time playback
(lap after lap for cyclic plans), read-outs and plots with a cursor at the slider's time.

Everything is inlined: styles, the page's script, the scene data and three.js (vendored from
npm as ``assets/three.module.min.js``, r170, MIT: ``assets/three.LICENSE``). A content security
policy in the page forbids every load from elsewhere; the service variant may fetch only from
its own origin.
"""

from __future__ import annotations

import json
import re
from functools import cache, lru_cache
from importlib import resources
from typing import Any

from app.viewer.scene import PlanDataError, scene_data

__all__ = ["PlanDataError", "THREE_REVISION", "render_html", "render_service_page", "scene_data"]

THREE_REVISION = "170"
_ASSETS = "assets"
# No load from anywhere: scripts and styles are inline, three.js is imported from a blob: URL.
CSP_FILE = ("default-src 'none'; script-src 'unsafe-inline' blob:; style-src 'unsafe-inline'; "
            "img-src data: blob:; connect-src 'none'; base-uri 'none'; form-action 'none'")
# The service page also fetches /plans/{id} and /viewer/scene from its own origin.
CSP_SERVICE = CSP_FILE.replace("connect-src 'none'", "connect-src 'self'")


@cache
def _asset(name: str) -> str:
    return resources.files(__package__).joinpath(_ASSETS, name).read_text(encoding="utf-8")


def _script_safe(text: str, what: str) -> str:
    """Text that cannot end or re-open the <script> element it is placed in."""
    if re.search(r"</script|<!--", text, flags=re.IGNORECASE):
        raise ValueError(f"{what} contains '</script' or '<!--' and cannot be inlined")
    return text


def _json_for_script(data: Any) -> str:
    """JSON to place inside <script type="application/json">: '<' is escaped, so no string in
    the plan (a message, a name) can close the element."""
    return json.dumps(data, separators=(",", ":"), allow_nan=False).replace("<", "\\u003c")


def _page(scene: dict[str, Any] | None, *, mode: str, title: str) -> str:
    fields = {
        "CSP": CSP_SERVICE if mode == "service" else CSP_FILE,
        "TITLE": title.replace("&", "&amp;").replace("<", "&lt;"),
        "MODE": mode,
        "CSS": _asset("viewer.css"),
        "THREE_REVISION": THREE_REVISION,
        "SCENE_JSON": _json_for_script(scene),
        "THREE_JS": _script_safe(_asset("three.module.min.js"), "three.js"),
        "VIEWER_JS": _script_safe(_asset("viewer.js"), "viewer.js"),
    }
    # one pass, so a placeholder-like text inside the data is never substituted
    return re.sub(r"\{\{([A-Z_]+)\}\}", lambda m: fields[m.group(1)], _asset("viewer.html"))


def render_html(plan: dict[str, Any], request: dict[str, Any] | None = None,
                **scene_options: Any) -> str:
    """The self-contained viewer page of one plan (and its request: requested path, tracking
    error, obstacles). ``scene_options`` go to :func:`scene_data` (``urdf_path``,
    ``max_frames``, ``max_rate_hz``). Raises :class:`PlanDataError` for a plan without a
    trajectory."""
    scene = scene_data(plan, request, **scene_options)
    status = plan.get("status", "plan")
    return _page(scene, mode="file", title=f"mmplan · {plan.get('robot')} · {status}")


@lru_cache(maxsize=1)
def render_service_page() -> str:
    """The page served at ``GET /viewer``: no plan inside; a file picker, drag-and-drop and
    ``?plan_id=`` load one through the service (``POST /viewer/scene``)."""
    return _page(None, mode="service", title="mmplan · plan viewer")
