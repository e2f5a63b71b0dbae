"""Write the service's OpenAPI document: ``python -m app.openapi_export openapi/openapi.json``.

The committed ``openapi/openapi.json`` is checked against the app by the test suite; after
changing a schema or a route, regenerate it with ``make openapi``.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

from app.main import create_app
from app.settings import Settings


def spec() -> dict[str, Any]:
    # Settings() defaults only: the document must not depend on the environment it is made in.
    return create_app(Settings.model_construct(**{
        name: field.get_default(call_default_factory=True)
        for name, field in Settings.model_fields.items()})).openapi()


def render() -> str:
    return json.dumps(spec(), indent=2, sort_keys=False, ensure_ascii=False) + "\n"


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    out = Path(args[0] if args else "openapi/openapi.json")
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(render())
    print(f"wrote {out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
