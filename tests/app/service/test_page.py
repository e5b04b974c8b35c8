"""The experts' page in a real browser (issue 12, item 4): Playwright driving Debian's chromium.

The service runs on 127.0.0.1 (uvicorn in a thread); the browser may fetch nothing from anywhere
else, so the page and the API documentation are shown to work offline. The screenshots are kept
in the test's temporary folder (``pytest --basetemp DIR`` to look at them).
"""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path

import pytest

from hephaestos.app.service import create_app
from hephaestos.domain_db import DomainDB
from hephaestos.domain_db.files import init_db
from hephaestos.engine import RULES_DIR, default_rules_path
from tests.app.service.live_server import serving
from tests.paths import SAMPLES

CHROMIUM = Path("/usr/bin/chromium")
pytestmark = pytest.mark.skipif(not CHROMIUM.exists(), reason="no /usr/bin/chromium: `apt-get install -y chromium` "
                                                              "(.ci/run installs it) to run the page tests")
playwright = pytest.importorskip("playwright.sync_api", reason="the test extra's playwright is not installed")

TOKEN = "page-test-token-0123456789"
ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-component-update",
        "--disable-sync", "--no-first-run"]
DEFAULT = default_rules_path("default").read_text(encoding="utf-8")


@pytest.fixture(scope="module")
def base(tmp_path_factory):
    folder = tmp_path_factory.mktemp("service")
    with DomainDB(folder / "domain.sqlite") as db:
        init_db(db)
    app = create_app(rules_dir=RULES_DIR, db_path=folder / "domain.sqlite", rules_store=folder / "store", token=TOKEN)
    with serving(app) as url:
        yield url


@pytest.fixture(scope="module")
def browser_page(base):
    """A page of a fresh chromium profile that may reach only the service; the requests it tried elsewhere."""
    elsewhere: list[str] = []
    profile = tempfile.mkdtemp(prefix="hephaestos-chromium-")
    with playwright.sync_playwright() as p:
        context = p.chromium.launch_persistent_context(profile, executable_path=str(CHROMIUM), headless=True,
                                                       args=ARGS, viewport={"width": 1400, "height": 1000})

        def only_the_service(route):
            if route.request.url.startswith(base) or route.request.url.startswith("blob:"):
                route.continue_()
            else:
                elsewhere.append(route.request.url)
                route.abort()

        context.route("**/*", only_the_service)
        page = context.pages[0] if context.pages else context.new_page()
        page.set_default_timeout(60_000)
        errors: list[str] = []
        page.on("pageerror", lambda exc: errors.append(str(exc)))
        yield page, elsewhere, errors
        context.close()
    shutil.rmtree(profile, ignore_errors=True)


def _open(page, base):
    page.goto(f"{base}/")
    page.wait_for_function("document.querySelectorAll('#rulesA option').length > 0")


def test_an_uploaded_image_shows_its_lines_and_a_line_its_rules(base, browser_page, tmp_path):
    page, elsewhere, errors = browser_page
    _open(page, base)
    assert page.inner_text("#legend").count("P0") + page.inner_text("#legend").count("P1") == 5
    page.set_input_files("#file", str(SAMPLES / "scene.png"))
    page.wait_for_function("document.getElementById('overlay').dataset.lines > 0 && "
                           "document.getElementById('summary').textContent.includes('kept')", timeout=120_000)
    assert "default version 1" in page.inner_text("#summary")
    # the longest kept line with rules that fired: its midpoint is on no other line
    line = page.evaluate("""() => {
        const r = heph.state.results.A, lines = heph.state.inputLines;
        const kept = r.lines.filter(d => d.status === 'kept' && d.origin === 'input' && d.fired.length);
        const len = d => { const l = lines.get(d.id); return Math.hypot(l.x2 - l.x1, l.y2 - l.y1); };
        kept.sort((a, b) => len(b) - len(a));
        return {id: kept[0].id, rules: kept[0].fired.map(f => f.rule)};
    }""")
    point = page.evaluate(f"heph.clientPoint({line['id']})")
    page.mouse.click(point["x"], point["y"])
    page.wait_for_function(f"document.getElementById('details').textContent.includes('Line {line['id']}')")
    details = page.inner_text("#details")
    assert all(rule in details for rule in line["rules"]) and "steepness" in details and "P = " in details
    page.screenshot(path=str(tmp_path / "page-line.png"), full_page=True)
    assert not elsewhere and not errors


def test_two_rule_bases_side_by_side_show_what_changed(base, browser_page, tmp_path):
    page, elsewhere, errors = browser_page
    page.select_option("#rulesB", "linesel-1992")
    page.click("#compare")
    page.wait_for_selector("#changes h2")
    changed = page.evaluate("heph.state.changed.size")
    assert changed > 0 and f"{changed} lines changed from A (default=1) to B (linesel-1992=1)" in page.inner_text(
        "#changes")
    page.check("input[name=shown][value=B]")
    assert page.evaluate("document.getElementById('overlay').dataset.shown") == "B"
    page.screenshot(path=str(tmp_path / "page-compare.png"), full_page=True)
    assert not elsewhere and not errors


def test_the_editor_shows_lint_messages_at_their_line_and_uploads(base, browser_page, tmp_path):
    page, elsewhere, errors = browser_page
    page.select_option("#editName", "default")
    page.click("#loadText")
    page.wait_for_function("document.getElementById('editor').value.includes('name: default')")
    page.wait_for_selector("#lint li.ok")
    broken = DEFAULT.replace("MINLINELENGTH: {default: 20, unit: px", "MINLINELENGTH: {default: 20, unit: pc")
    line = next(k for k, text in enumerate(broken.splitlines(), start=1) if "unit: pc" in text)
    page.fill("#editor", broken)
    page.wait_for_selector(f"#lint li[data-line='{line}']")
    assert "E112" in page.inner_text(f"#lint li[data-line='{line}']")
    assert page.get_attribute(f"#gutter span.err[data-line='{line}']", "title").startswith("E112")
    page.click(f"#lint li[data-line='{line}']")  # goes to the line: the gutter marks it in view
    assert page.evaluate("document.getElementById('editor').scrollTop") < 16 * line
    page.screenshot(path=str(tmp_path / "page-lint.png"), full_page=True)
    page.click("#upload")  # no token yet: refused, and said so
    page.wait_for_function("document.getElementById('uploadResult').textContent.includes('not uploaded')")
    page.fill("#token", TOKEN)
    page.dispatch_event("#token", "change")
    page.fill("#editor", DEFAULT.replace("name: default", "name: default-edit", 1))
    page.fill("#saveName", "default-edit")
    page.click("#upload")
    page.wait_for_function("document.getElementById('uploadResult').textContent.includes('version 1 is active')")
    page.wait_for_function("[...document.querySelectorAll('#rulesB option')].some(o => o.value === 'default-edit')")
    assert not elsewhere and not errors


def test_seam_hypotheses_with_their_reasons(base, browser_page, tmp_path):
    page, elsewhere, errors = browser_page
    page.select_option("#sample", "workpiece-stiff")
    page.wait_for_function("document.getElementById('status').textContent.includes('lines, judged by')",
                           timeout=120_000)
    assert page.input_value("#workpiece") == "WP-STIFF" and page.input_value("#pose") == "top-down-1m"
    page.click("#findHyp")
    page.wait_for_selector("#hypotheses .hyp", timeout=120_000)
    text = page.inner_text("#hypotheses")
    assert "seams survey by seams=1, default=1" in text and "confirmed" in text and "assert_hypothesis" in text
    page.screenshot(path=str(tmp_path / "page-hypotheses.png"), full_page=True)
    assert not elsewhere and not errors


def test_the_api_documentation_works_offline(base, browser_page, tmp_path):
    page, elsewhere, errors = browser_page
    page.goto(f"{base}/docs")
    page.wait_for_selector(".swagger-ui .info .title")
    assert "Hephaestos" in page.inner_text(".swagger-ui .info .title")
    page.wait_for_selector(".opblock-summary-path[data-path='/rules/{name}/restore']")
    page.screenshot(path=str(tmp_path / "docs.png"))
    assert not elsewhere and not errors
