"""The committed openapi/openapi.json is the app's spec; regenerate it with ``make openapi``."""

from __future__ import annotations

import json
from pathlib import Path

from app.openapi_export import spec

COMMITTED = Path(__file__).resolve().parents[2] / "openapi" / "openapi.json"


def test_openapi_json_matches_the_app():
    committed = json.loads(COMMITTED.read_text())
    current = json.loads(json.dumps(spec()))
    assert current == committed, (
        "openapi/openapi.json drifted from the app's schema: run `make openapi` and commit it")


def test_plan_request_example_is_the_ellipse():
    doc = json.loads(COMMITTED.read_text())
    post = doc["paths"]["/plan"]["post"]
    examples = post["requestBody"]["content"]["application/json"]["examples"]
    value = examples["ellipse"]["value"]
    assert value["cyclic"] is True and len(value["trajectory"]["times"]) == 100
    assert {"200", "400", "404", "413", "415", "422", "500", "503"} <= set(post["responses"])
    for path in ("/health", "/robots", "/robots/{name}", "/examples", "/examples/{name}"):
        assert path in doc["paths"]
