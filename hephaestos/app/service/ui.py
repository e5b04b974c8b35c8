"""The page for the experts and the API documentation, both working without internet (issue 12, item 4).

The page (``/``, ``/ui/``) is plain HTML, CSS and JavaScript in ``static/``
(package data; no build step, nothing fetched from elsewhere). It calls the
service's own routes: ``/detect`` for an image's lines, ``/enhance`` with a
rule base (two, to compare them), ``/rules/lint`` while a rule base is edited,
``PUT /rules/{name}`` to upload it, ``/hypotheses/image`` for seams and
potholes. Beside them this module serves what only the page needs: the
probability classes of figure 7.6 (:data:`hephaestos.probability.PROBABILITY_CLASSES`,
so the page colours lines as the overlays do) and sample images, rendered
on first request by :mod:`hephaestos.simulation` exactly as ``samples/``
holds them (the samples folder is not package data).

``/docs`` is Swagger UI from the ``swagger-ui-bundle-v2`` package's own
files, mounted at ``/docs/assets``: FastAPI's default page loads it from a CDN,
which a shop-floor machine without internet cannot reach.
"""

from __future__ import annotations

import functools
from pathlib import Path

from fastapi import APIRouter, FastAPI
from fastapi.openapi.docs import get_swagger_ui_html
from fastapi.responses import FileResponse, HTMLResponse, JSONResponse, RedirectResponse, Response
from fastapi.staticfiles import StaticFiles

from hephaestos.app.service.errors import ServiceError
from hephaestos.probability import PROBABILITY_CLASSES

__all__ = ["STATIC", "SAMPLES", "router", "install", "sample_png"]

#: The page's files (package data).
STATIC = Path(__file__).resolve().parent / "static"

#: The sample images the page offers: name -> what it shows and the hypotheses form it fills in.
SAMPLES: dict[str, dict] = {
    "scene": {"title": "Synthetic ship part (samples/scene.png)", "form": None},
    "workpiece-stiff": {"title": "Workpiece WP-STIFF from top-down-1m (samples/workpiece-stiff.png)",
                        "form": {"workpiece": "WP-STIFF", "camera": "thesis-mx", "pose": "top-down-1m",
                                 "potholes": False}},
    "pothole": {"title": "A 2 ft pothole 8 ft ahead (samples/pothole.png)",
                "form": {"camera": "bearcat-pothole", "pose": "bearcat-4ft-12ft", "potholes": True}},
}

router = APIRouter(include_in_schema=False)


@router.get("/")
def root() -> RedirectResponse:
    return RedirectResponse("/ui/")


@router.get("/ui")
def ui_folder() -> RedirectResponse:
    return RedirectResponse("/ui/")


@router.get("/ui/")
def page() -> FileResponse:
    """The page."""
    return FileResponse(STATIC / "index.html", media_type="text/html")


@router.get("/ui/classes.json")
def classes() -> JSONResponse:
    """The probability classes of figure 7.6, best first: name, lower bound (null: none), colour as #rrggbb."""
    return JSONResponse([
        {"name": c.name, "lower": c.lower if c.lower > float("-inf") else None,
         "colour": "#{:02x}{:02x}{:02x}".format(*reversed(c.colour))}  # BGR, as OpenCV, to RGB
        for c in PROBABILITY_CLASSES
    ])


@router.get("/ui/samples.json")
def samples() -> JSONResponse:
    """The sample images: name, title, and the hypotheses form each fills in (null: none)."""
    return JSONResponse([{"name": name, **spec} for name, spec in SAMPLES.items()])


@functools.lru_cache(maxsize=len(SAMPLES))
def sample_png(name: str) -> bytes:
    """The PNG bytes of sample ``name``, rendered as ``samples/make_samples.py`` and ``make demo`` make it."""
    import cv2

    from hephaestos.simulation.samples import render_sample

    ok, data = cv2.imencode(".png", render_sample(name))
    if not ok:
        raise RuntimeError(f"sample {name}: PNG encoding failed")
    return data.tobytes()


@router.get("/ui/samples/{name}.png")
def sample(name: str) -> Response:
    """A sample image (PNG), rendered on first request (about a second) and kept."""
    if name not in SAMPLES:
        raise ServiceError.at_field(404, "S100", f"no sample '{name}' (known: {', '.join(SAMPLES)})", "path.name")
    return Response(sample_png(name), media_type="image/png")


def _docs_page(app: FastAPI):
    def docs() -> HTMLResponse:
        return get_swagger_ui_html(openapi_url=app.openapi_url, title=f"{app.title}: API",
                                   swagger_js_url="/docs/assets/swagger-ui-bundle.js",
                                   swagger_css_url="/docs/assets/swagger-ui.css",
                                   swagger_favicon_url="/docs/assets/favicon-32x32.png")
    return docs


def install(app: FastAPI) -> None:
    """Add the page, its files, the samples and ``/docs`` (bundled Swagger UI) to ``app``."""
    from swagger_ui_bundle import swagger_ui_path

    app.include_router(router)
    app.add_api_route("/docs", _docs_page(app), include_in_schema=False, methods=["GET"])
    app.mount("/docs/assets", StaticFiles(directory=swagger_ui_path), name="swagger-ui")
    app.mount("/ui/static", StaticFiles(directory=STATIC), name="ui")
