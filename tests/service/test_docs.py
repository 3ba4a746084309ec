"""/docs and /redoc work offline: each page and every asset it references come from the app."""

import re

import pytest

from service.docs import ASSETS_URL

#: src= and href= values in the page's HTML.
_REFERENCE = re.compile(r"""(?:src|href)\s*=\s*["']([^"']+)["']""")
_CONTENT_TYPES = {".js": "javascript", ".css": "text/css", ".png": "image/png"}


@pytest.mark.parametrize("page,script", [("/docs", "swagger-ui-bundle.js"), ("/redoc", "redoc.standalone.js")])
def test_page_and_every_asset_it_references_come_from_the_app(client, page, script):
    response = client.get(page)
    assert response.status_code == 200
    assert response.headers["content-type"].startswith("text/html")
    html = response.text
    # Nothing is fetched from another host: no absolute URL anywhere in the page.
    assert not re.search(r"(?:https?:)?//[A-Za-z0-9.-]+\.[A-Za-z]{2,}", html), html
    references = _REFERENCE.findall(html)
    assert f"{ASSETS_URL}/{script}" in references
    for reference in references:
        assert reference.startswith("/"), reference
        asset = client.get(reference)
        assert asset.status_code == 200, reference
        kind = next(kind for suffix, kind in _CONTENT_TYPES.items() if reference.endswith(suffix))
        assert kind in asset.headers["content-type"], (reference, asset.headers["content-type"])
        assert len(asset.content) > 1000, reference  # the real file, not an empty placeholder
    # The document the page loads is the app's own.
    assert "'/openapi.json'" in html or '"/openapi.json"' in html
    assert client.get("/openapi.json").json()["info"]["title"] == "stribeck"


def test_swagger_ui_is_the_bundle_it_claims_to_be(client):
    bundle = client.get(f"{ASSETS_URL}/swagger-ui-bundle.js").text
    assert "SwaggerUIBundle" in bundle
    assert "Redoc" in client.get(f"{ASSETS_URL}/redoc.standalone.js").text[:5000]


def test_docs_stay_open_and_out_of_the_api_document(client):
    paths = client.get("/openapi.json").json()["paths"]
    assert not any(path.startswith(("/docs", "/redoc", ASSETS_URL)) for path in paths)
    assert client.get(f"{ASSETS_URL}/absent.js").status_code == 404
