"""The live page (`/`) and its static files."""

from __future__ import annotations

from pathlib import Path

from fastapi import FastAPI
from fastapi.responses import HTMLResponse
from fastapi.staticfiles import StaticFiles

STATIC = Path(__file__).resolve().parent.parent / "static"


def page() -> str:
    return (STATIC / "index.html").read_text()


def install(app: FastAPI) -> None:
    app.add_api_route("/", page, response_class=HTMLResponse, include_in_schema=False)
    app.mount("/static", StaticFiles(directory=str(STATIC)), name="static")
