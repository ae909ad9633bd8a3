"""The viewer and the API's pages in a real browser: Debian's headless Chromium driven by
Playwright, with every request off this machine refused (the pages must work offline)."""

from __future__ import annotations

import shutil
import time
from collections.abc import Iterator
from contextlib import contextmanager

import httpx
import numpy as np
import pytest
from matplotlib.image import imread
from result_support import RI_IO, RO_II, fourbar_result_file, record
from service_support import mechanism, served, wait_until

from singmap.cli import main

pytestmark = pytest.mark.browser
CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync"]
LOCAL = ("file:", "http://127.0.0.1", "data:", "blob:", "about:")
PLOT_READY = "() => { const p = document.getElementById('plot'); return p && p.data && " \
             "p._fullLayout && p.querySelector('canvas'); }"


@pytest.fixture(scope="module")
def browser() -> Iterator:
    """A headless Chromium (skipped when Playwright or chromium is missing)."""
    sync_api = pytest.importorskip("playwright.sync_api")
    if not shutil.which(CHROMIUM):
        pytest.skip("chromium is not installed (apt-get install chromium)")
    with sync_api.sync_playwright() as playwright:
        launched = playwright.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        yield launched
        launched.close()


@pytest.fixture
def offline(browser) -> Iterator:
    """A page whose requests off this machine are aborted and recorded, and a token setter."""
    refused: list[str] = []

    @contextmanager
    def open_page(headers: dict[str, str] | None = None) -> Iterator:
        """A fresh page (with extra request headers)."""
        context = browser.new_context(extra_http_headers=headers or {})

        def route(request_route) -> None:
            """Let local requests through, refuse the rest."""
            url = request_route.request.url
            if url.startswith(LOCAL):
                request_route.continue_()
            else:
                refused.append(url)
                request_route.abort()

        context.route("**/*", route)
        try:
            yield context.new_page()
        finally:
            context.close()

    yield open_page, refused


def traces(page) -> list[dict]:
    """Name, class label and vertex count of every drawn trace."""
    return page.evaluate("Array.from(document.getElementById('plot').data, "
                         "t => ({name: t.name, meta: t.meta, vertices: t.x.length, "
                         "text: t.text[0], type: t.type}))")


def hover_centre(page, seconds: float = 20.0) -> str:
    """Move the mouse about the plot's centre until a hover label shows; its text."""
    box = page.locator("#plot").bounding_box()
    x, y = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
    deadline = time.monotonic() + seconds
    step = 0
    while time.monotonic() < deadline:
        step += 1
        page.mouse.move(x + 4 * (step % 3), y + 4 * (step % 2))
        page.wait_for_timeout(300)
        label = page.evaluate("Array.from(document.querySelectorAll('.hovertext'), "
                              "e => e.textContent).join(' ')")
        if label:
            return label
    return ""


def test_the_viewer_page_works_offline(offline, tmp_path):
    result = fourbar_result_file(tmp_path / "result.json", [
        record((-3, 3), (-3, 3), [RI_IO], [RI_IO], t2=(-3, 3)),
        record((1, 2), (1, 2), [RO_II], [RO_II]),
        record((1, 2), (-2, -1), [RI_IO], []),
    ])
    html = tmp_path / "result.html"
    assert main(["view", str(result), "-o", str(html)]) == 0
    open_page, refused = offline
    with open_page() as page:
        page.goto(html.as_uri())
        page.wait_for_function(PLOT_READY)
        drawn = traces(page)
        assert [t["meta"] for t in drawn] == ["(RI, IO)", "(RI, IO), not confirmed", "(RO, II)"]
        assert all(t["type"] == "mesh3d" and t["vertices"] == 8 for t in drawn)
        assert "candidates: (RI, IO)" in drawn[0]["text"]
        label = hover_centre(page)
        assert "confirmed: (RI, IO)" in label and "t1: [-3.0000, 3.0000] rad" in label, label
        page.uncheck("input[data-group='(RI, IO)']")
        assert [t["meta"] for t in traces(page)] == ["(RI, IO), not confirmed", "(RO, II)"]
        page.check("input[data-group='(RI, IO)']")
        page.select_option("#axis-z", "cos(t3)")
        title = page.evaluate("document.getElementById('plot')._fullLayout.scene.zaxis.title.text")
        assert title == "cos(t3)" and len(traces(page)) == 3
    assert refused == []


@pytest.fixture
def secured_service(service_settings, fleet_factory) -> Iterator[str]:
    """URL of an API with a token ("tok") and one worker."""
    from service.app import create_app

    settings = service_settings.model_copy(update={"api_token": "tok"})
    fleet_factory(settings).start(1)
    with served(create_app(settings)) as url:
        yield url


def test_the_api_serves_a_finished_jobs_page(offline, secured_service):
    token = {"Authorization": "Bearer tok"}
    with httpx.Client(base_url=secured_service, headers=token) as http:
        job_id = http.post("/v1/jobs", json={"mechanism": mechanism("fourbar"),
                                             "options": {"sigma": 0.1}}).json()["id"]
        assert wait_until(http, job_id)["status"] == "done"
        assert httpx.get(f"{secured_service}/v1/jobs/{job_id}/view").status_code == 401
        assert httpx.get(f"{secured_service}/").status_code == 401
    open_page, refused = offline
    with open_page(token) as page:
        page.goto(f"{secured_service}/")
        page.click(f"a[href='v1/jobs/{job_id}/view']")
        page.wait_for_function(PLOT_READY)
        drawn = traces(page)
        assert [t["meta"] for t in drawn] == ["(RI, IO)"] and drawn[0]["vertices"] == 4 * 8
        assert "confirmed: (RI, IO)" in drawn[0]["text"] and "witness (RI, IO)" in drawn[0]["text"]
        page.uncheck("input[data-group='(RI, IO)']")
        assert traces(page) == []
    assert refused == []


def test_docs_render_with_no_network(offline, service_settings, tmp_path):
    from service.app import create_app

    open_page, refused = offline
    with served(create_app(service_settings)) as url, open_page() as page:
        page.goto(f"{url}/docs")
        page.wait_for_selector(".swagger-ui .info .title", timeout=20000)
        assert "singmap" in page.inner_text(".swagger-ui .info .title")
        page.wait_for_selector(".opblock-summary-path[data-path='/v1/jobs/{job_id}/view']")
        shot = tmp_path / "docs.png"
        page.screenshot(path=str(shot), full_page=True)
    pixels = imread(shot)[:, :, :3].reshape(-1, 3)
    assert len(np.unique(np.round(pixels[::7] * 255), axis=0)) > 20  # drawn, not a blank page
    assert refused == []
