"""The service's routes, one router per resource; :func:`app.main.create_app` includes them in
this order (the order of the OpenAPI document's paths), then the viewer's
(:mod:`app.viewer.router`, which lives with the viewer)."""

from __future__ import annotations

from fastapi import APIRouter

from app.routes import examples, health, plan, robots

ROUTERS: tuple[APIRouter, ...] = (health.router, robots.router, examples.router, plan.router)
