"""GET /ui: the operator's A/B dashboard, a static page that talks to this API only.

The page (``service/ui/index.html``), its ES module and stylesheet, and the vendored charting
library (uPlot, MIT, with its licence beside it) ship inside the package, so the dashboard works on
an air-gapped ground station: nothing is loaded from a CDN. The page keeps its state (scenario
fields and variants) in its query string; the server ignores the query string and serves the same
file. Everything it shows comes from the API: ``/v1/robots``, ``/openapi.json``, queued compares
(``/v1/compare/jobs?series=true``, ``/v1/jobs/{id}``) and sweeps (``/v1/sweeps``).
"""

from __future__ import annotations

from importlib import resources

from fastapi import APIRouter, FastAPI
from fastapi.staticfiles import StaticFiles
from starlette.responses import FileResponse

ASSETS_URL = "/ui/assets"
#: index.html, app.js, app.css and vendor/ (the charting library and its licence).
ASSETS_DIRECTORY = resources.files("service") / "ui"

router = APIRouter(include_in_schema=False)


@router.get("/ui")
async def dashboard() -> FileResponse:
    # no-cache: a browser revalidates (ETag) so an upgraded server's page is picked up at once.
    return FileResponse(str(ASSETS_DIRECTORY / "index.html"), media_type="text/html", headers={"Cache-Control": "no-cache"})


def install(app: FastAPI) -> None:
    """Serve the page at ``/ui`` and its assets under :data:`ASSETS_URL`."""
    app.mount(ASSETS_URL, StaticFiles(directory=str(ASSETS_DIRECTORY)), name="ui-assets")
    app.include_router(router)
