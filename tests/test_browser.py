"""The built test-scale book as a reader sees it: every page opened in headless Chromium, with the network off.

Each page is opened from a copy of the built HTML into which a small probe
script is inserted first thing in ``<head>``.  The probe records every
resource that fails to load and every script error, waits for MathJax, and
writes what it saw (the images, their sizes, the links around them) into the
DOM, which the test reads back.  One browser opens every page in turn
(``tests/headless.py``), and its log of each page (failed requests, messages,
uncaught exceptions) is kept beside the page.  The test then asserts that

* every page loads with no failed request and no network request at all;
* every image has loaded, and each figure opens full size when clicked;
* figure text is at least 9 pt where the figure is shown (from the smallest
  font each figure records in its PNG and the size the browser drew it at);
* MathJax typeset every math span: no raw ``\\(`` or ``\\[`` is left;
* no page shows an error output or a traceback.

It also saves screenshots of the scorecard and the model page under
``book/_build/<scale>/screenshots/`` of the book it tests (and, when that
book was built in a temporary clean copy, in this project's
``book/_build/test/screenshots/``).  Without a
Chromium it is skipped.  ``SBOTLAB_BOOK_HTML=book/_build/test/html`` tests
an already built book instead of building one in a clean copy.
"""
from __future__ import annotations

import html as _html
import json
import os
import re
import shutil
from pathlib import Path

import pytest

from headless import Browser
from sbotlab.book import dag as book_dag, run as book_run
from sbotlab.plots.common import MIN_FONT_KEY

# One test worker renders the pages once (the module's fixture) for all of its tests.
pytestmark = pytest.mark.xdist_group("browser")

REPO = Path(__file__).resolve().parents[1]

CHROMIUM_NAMES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")
# Jupyter Book 1.0.4 declares THEBE_JS_URL twice on every page, even in a minimal book: harmless.
ALLOWED_ERRORS = (re.compile(r"Identifier 'THEBE_JS_URL' has already been declared"),)
WINDOW = (1280, 2400)  # a laptop screen's width: the page width the figures must be readable at
MIN_RENDERED_PT = 9.0
PROBE_REPORTED = "document.getElementById('sbotlab-probe')"  # the probe below has written its report
# a page without the probe: loaded, and every math span typeset
PAGE_LOADED = "document.readyState === 'complete' && !document.querySelector('.math:not(:has(mjx-container))')"
SCREENSHOTS = ("scorecard", "model")

PROBE = r"""<script>
(function () {
  var probe = window.__sbotlabProbe = {failed: [], errors: []};
  window.addEventListener("error", function (e) {
    var t = e.target;
    if (t && t !== window && (t.src || t.href)) { probe.failed.push((t.tagName || "") + " " + (t.src || t.href)); }
    else { probe.errors.push(String(e.message)); }
  }, true);
  function report() {
    var imgs = Array.prototype.map.call(document.images, function (i) {
      var a = i.closest("a");
      return {src: i.getAttribute("src"), complete: i.complete, natural: i.naturalWidth,
              shown: i.getBoundingClientRect().width, link: a ? a.getAttribute("href") : null};
    });
    var resources = performance.getEntriesByType("resource").map(function (r) { return r.name; });
    var out = document.createElement("script");
    out.type = "application/json";
    out.id = "sbotlab-probe";
    out.textContent = JSON.stringify({failed: probe.failed, errors: probe.errors, images: imgs,
                                      resources: resources, mathjax: !!window.MathJax}).replace(/</g, "\\u003c");
    document.body.appendChild(out);
  }
  window.addEventListener("load", function () {
    setTimeout(function () {
      var mj = window.MathJax && window.MathJax.startup && window.MathJax.startup.promise;
      if (mj) { mj.then(report, report); } else { report(); }
    }, 300);
  });
})();
</script>"""


def find_chromium() -> str | None:
    for name in CHROMIUM_NAMES:
        path = shutil.which(name)
        if path:
            return path
    return None


def chromium_args(exe: str) -> list[str]:
    # No network: every host name fails to resolve and every request goes to a closed local port.
    return [exe, "--headless", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
            "--host-resolver-rules=MAP * ~NOTFOUND", "--proxy-server=http://127.0.0.1:9",
            "--no-first-run", "--disable-extensions", "--disable-background-networking",
            "--allow-file-access-from-files", f"--window-size={WINDOW[0]},{WINDOW[1]}"]


def probe_report(dom: str) -> dict | None:
    m = re.search(r'<script type="application/json" id="sbotlab-probe">(.*?)</script>', dom, flags=re.S)
    return json.loads(m.group(1)) if m else None


def probed_copy(html_dir: Path, dest: Path) -> Path:
    """A copy of the built book with the probe inserted at the top of every page's <head>."""
    shutil.copytree(html_dir, dest)
    for page in dest.glob("*.html"):
        text = page.read_text(encoding="utf-8")
        if "<head>" in text:  # index.html only redirects to the first page
            page.write_text(text.replace("<head>", "<head>" + PROBE, 1), encoding="utf-8")
    return dest


def math_spans(dom: str) -> list[str]:
    """The inner HTML of every element Sphinx marks as math."""
    return re.findall(r'<(?:span|div) class="math notranslate nohighlight">(.*?)</(?:span|div)>', dom, flags=re.S)


def rendered_pt(png: Path, shown_px: float) -> float:
    """The smallest font of a figure in CSS points as shown (NaN when the PNG does not record it)."""
    from PIL import Image

    with Image.open(png) as im:
        smallest = float(im.info.get(MIN_FONT_KEY, "nan"))
        dpi = float(im.info.get("dpi", (72.0, 72.0))[0])
        natural = im.size[0]
    return smallest * dpi / 72.0 * (shown_px / natural) * 0.75  # 0.75 CSS pt per CSS px


@pytest.fixture(scope="module")
def chromium():
    exe = find_chromium()
    if exe is None:
        pytest.skip("no Chromium found (looked for " + ", ".join(CHROMIUM_NAMES) + "); "
                    "install Debian's chromium package to run the real-browser test")
    return exe


@pytest.fixture(scope="module")
def built_html(request) -> Path:
    given = os.environ.get("SBOTLAB_BOOK_HTML")
    if given:
        path = Path(given).resolve()
        assert (path / "index.html").exists(), f"SBOTLAB_BOOK_HTML={given} holds no built book"
        return path
    root = request.getfixturevalue("e2e_root")
    return root / "book" / "_build" / "test" / "html"


@pytest.fixture(scope="module")
def browser(chromium):
    """One browser for every page this module opens (a browser started per page costs about 2 CPU-s)."""
    with Browser(chromium_args(chromium)) as b:
        yield b


@pytest.fixture(scope="module")
def rendered(browser, built_html, tmp_path_factory):
    """{page name: (probe report, its DOM, the browser's log of it)} for every page of the table of contents."""
    copy = probed_copy(built_html, tmp_path_factory.mktemp("browser") / "html")
    pages = {}
    names = [p.stem for p in sorted(copy.glob("*.html"))
             if p.stem not in ("search", "genindex") and "sbotlabProbe" in p.read_text(encoding="utf-8")]
    for name in names:
        dom, log = browser.open((copy / f"{name}.html").as_uri(), PROBE_REPORTED)
        pages[name] = (probe_report(dom), dom, "\n".join(log))
    return pages


def network_problems(name: str, probe: dict, log: str) -> list[str]:
    """What a page's probe and the browser's log of it say failed to load or went to the network."""
    problems = [f"{name}: failed {r}" for r in probe["failed"]]
    problems += [f"{name}: network request {r}" for r in probe["resources"] if r.startswith(("http:", "https:"))]
    problems += [f"{name}: {line.strip()}" for line in log.splitlines()
                 if "net::ERR_" in line or "Failed to load resource" in line]
    return problems


@pytest.mark.slow
def test_the_probe_and_the_log_see_a_missing_file_and_a_network_request(browser, tmp_path):
    page = tmp_path / "broken.html"
    page.write_text("<html><head>" + PROBE + '</head><body><p>text</p><img src="missing.png">'
                    '<script src="https://cdn.example.org/lib.js"></script></body></html>', encoding="utf-8")
    dom, log = browser.open(page.as_uri(), PROBE_REPORTED)
    probe = probe_report(dom)
    assert [img["complete"] and img["natural"] > 0 for img in probe["images"]] == [False]
    problems = "\n".join(network_problems("broken", probe, "\n".join(log)))
    assert "missing.png" in problems and "cdn.example.org/lib.js" in problems, problems
    assert "net::ERR_" in problems, problems


@pytest.mark.slow
def test_every_page_of_the_toc_was_opened(rendered, built_html):
    toc = book_dag.toc_files(REPO / "book" / "_toc.yml")
    missing = [n for n in toc if n not in rendered]
    assert not missing, f"pages not opened: {missing}"


@pytest.mark.slow
def test_pages_load_with_no_failed_and_no_network_request(rendered):
    problems = [p for name, (probe, _dom, log) in rendered.items() for p in network_problems(name, probe, log)]
    assert not problems, "\n".join(problems)


@pytest.mark.slow
def test_no_script_errors_but_the_known_thebe_one(rendered):
    problems = [f"{name}: {err}" for name, (probe, _d, _l) in rendered.items() for err in probe["errors"]
                if not any(p.search(err) for p in ALLOWED_ERRORS)]
    assert not problems, "\n".join(problems)


@pytest.mark.slow
def test_every_image_loaded_and_opens_full_size(rendered):
    problems, figures = [], 0
    for name, (probe, _dom, _log) in rendered.items():
        for img in probe["images"]:
            if not img["complete"] or img["natural"] == 0:
                problems.append(f"{name}: image {img['src']} did not load")
            if img["src"] and img["src"].startswith("_images/"):
                figures += 1
                if img["link"] != img["src"]:
                    problems.append(f"{name}: {img['src']} does not open full size (link {img['link']})")
    assert figures >= 10, f"only {figures} figures in the whole book"
    assert not problems, "\n".join(problems)


@pytest.mark.slow
def test_figure_text_is_readable_at_page_width(rendered, built_html):
    problems, measured = [], 0
    for name, (probe, _dom, _log) in rendered.items():
        for img in probe["images"]:
            src = img["src"] or ""
            if not src.startswith("_images/") or not src.endswith(".png") or not img["shown"]:
                continue
            pt = rendered_pt(built_html / src, img["shown"])
            if pt != pt:
                problems.append(f"{name}: {src} records no smallest font ({MIN_FONT_KEY})")
                continue
            measured += 1
            if pt < MIN_RENDERED_PT:
                problems.append(f"{name}: {src}: smallest text {pt:.1f} pt as shown ({img['shown']:.0f} px wide)")
    assert measured >= 10
    assert not problems, "\n".join(problems)


@pytest.mark.slow
def test_mathjax_typeset_every_math_span(rendered):
    spans, problems = 0, []
    for name, (_probe, dom, _log) in rendered.items():
        for inner in math_spans(dom):
            spans += 1
            text = _html.unescape(re.sub(r"<[^>]+>", "", inner))
            if "mjx-container" not in inner or "\\(" in text or "\\[" in text:
                problems.append(f"{name}: untypeset math {text[:60]!r}")
        body = re.sub(r"<(script|style|pre|code)\b.*?</\1>", "", dom, flags=re.S)
        body = _html.unescape(re.sub(r"<[^>]+>", " ", body))
        for raw in ("\\(", "\\["):
            if raw in body:
                problems.append(f"{name}: raw {raw} in the rendered text")
    assert spans >= 20, f"only {spans} math spans in the book"
    assert not problems, "\n".join(problems)


@pytest.mark.slow
def test_no_page_shows_an_error_output(rendered):
    problems = [f"{name}: {marker}" for name, (_p, dom, _l) in rendered.items()
                for marker in book_run.ERROR_MARKERS + ('class="output stderr',) if marker in dom]
    assert not problems, "\n".join(problems)


# The verdicts' colours in book/_static/sbotlab.css, as a browser paints the words.
VERDICT_RGB = {"reproduced": (0x1A, 0x7F, 0x37), "not-reproduced": (0xB3, 0x26, 0x1E)}


def colour_pixels(png: Path, rgb, tolerance: float = 40.0) -> int:
    """How many pixels of ``png`` lie within ``tolerance`` (RGB distance) of ``rgb``."""
    import numpy as np
    from PIL import Image

    px = np.asarray(Image.open(png).convert("RGB"), dtype=float)
    return int((np.linalg.norm(px - np.asarray(rgb, float), axis=-1) < tolerance).sum())


def ink_share(png: Path) -> float:
    """The share of pixels that are not near-white: text, tables and figures."""
    import numpy as np
    from PIL import Image

    return float((np.asarray(Image.open(png).convert("L")) < 200).mean())


@pytest.mark.slow
def test_screenshots_of_the_scorecard_and_the_model_page(browser, built_html):
    out_dir = built_html.parent / "screenshots"
    for name in SCREENSHOTS:
        png = browser.screenshot((built_html / f"{name}.html").as_uri(), PAGE_LOADED, out_dir / f"{name}.png",
                                  WINDOW)
        assert 0.01 < ink_share(png) < 0.6, f"{png} looks blank or solid (ink on {ink_share(png):.1%} of it)"
    # Each verdict the scorecard's page holds is painted in its colour (the stylesheet reached the browser).
    page = (built_html / "scorecard.html").read_text(encoding="utf-8")
    for verdict, rgb in VERDICT_RGB.items():
        if f'sbotlab-verdict {verdict}"' in page:
            assert colour_pixels(out_dir / "scorecard.png", rgb) >= 20, f"no {verdict} verdict painted in its colour"
    # A book built in a temporary clean copy is deleted with it: keep its screenshots where a reader looks.
    kept = REPO / "book" / "_build" / built_html.parent.name / "screenshots"
    if out_dir.resolve() != kept.resolve():
        kept.mkdir(parents=True, exist_ok=True)
        for name in SCREENSHOTS:
            shutil.copy2(out_dir / f"{name}.png", kept / f"{name}.png")
    print(f"screenshots in {out_dir}")
