"""The docs site renders in a real browser: headings, images that exist and are real images.

Marked ``site`` and left out of the default run (pyproject): run them with ``pytest -m site``,
as ``.ci/run`` does right after its docs build. The built site is reused when it is newer than
every source of the docs; otherwise the test builds it into a temporary directory first
(Sphinx: ``pip install -e ".[docs]"``). Headless
Chromium (Debian's ``chromium``) dumps each page's DOM after its scripts ran, and one screenshot
of an example page must not be blank. On CI (``CI=true``) a missing Chromium or Sphinx is a
failure, never a skip.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from html.parser import HTMLParser
from pathlib import Path
from urllib.parse import unquote, urlparse

import numpy as np
import pytest

# One worker runs this module (pyproject: --dist loadgroup), whose module fixtures are made
# once; among the slowest, so it is queued first (tests/conftest.py).
pytestmark = [pytest.mark.xdist_group("site"), pytest.mark.slow, pytest.mark.site]

ROOT = Path(__file__).resolve().parents[2]
DOCS = ROOT / "docs"
BUILT = DOCS / "_build" / "html"
ON_CI = os.environ.get("CI", "").lower() == "true"

# page -> a heading it must show (h1)
PAGES = {
    "index.html": "bionic-reflex",
    "guide/concepts.html": "Concepts, units and frames",
    "guide/interpretations.html": "Interpretations of the paper",
    "findings/degradation.html": "Degradation under real-hand conditions",
    "auto_examples/plot_custom_finger.html": (
        "From the paper's finger to the reflex on your own finger"
    ),
    "api/generated/bionic_reflex.PlanarFinger.html": "bionic_reflex.PlanarFinger",
}
# pages whose figures must be there (the example's are made at build time)
PAGES_WITH_IMAGES = {
    "guide/paper.html": 3,
    "auto_examples/plot_custom_finger.html": 2,
    "auto_examples/plot_sweep.html": 1,
    "auto_examples/plot_c_export.html": 1,
}
SOURCES = ("docs", "src", "CHANGELOG.md")
SOURCE_SUFFIXES = {".md", ".rst", ".py", ".toml", ".png", ".html"}


def _unavailable(what: str) -> None:
    if ON_CI:
        pytest.fail(f"{what} is required on CI")
    pytest.skip(f"{what} not available")


def _newest_source_mtime() -> float:
    newest = 0.0
    for name in SOURCES:
        top = ROOT / name
        paths = [top] if top.is_file() else top.rglob("*")
        for path in paths:
            rel = path.relative_to(ROOT).parts
            if "_build" in rel or "__pycache__" in rel or "auto_examples" in rel:
                continue
            if any(p in ("generated", "_generated") for p in rel):
                continue
            if path.name == "sg_execution_times.rst":  # written by the build itself
                continue
            if path.is_file() and path.suffix in SOURCE_SUFFIXES:
                newest = max(newest, path.stat().st_mtime)
    return newest


@pytest.fixture(scope="module")
def site(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The built html directory: the CI build when it is up to date, else a fresh build."""
    # An incremental build rewrites only the pages it changed: the build is as new as its
    # newest output file.
    index = BUILT / "index.html"
    if index.exists():
        built = max(p.stat().st_mtime for p in BUILT.rglob("*") if p.is_file())
        if built >= _newest_source_mtime():
            return BUILT
    try:
        import sphinx  # noqa: F401
    except ImportError:
        _unavailable("Sphinx (pip install -e '.[docs]')")
    out = tmp_path_factory.mktemp("html")
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "sphinx",
            "-W",
            "--keep-going",
            "-q",
            "-b",
            "html",
            str(DOCS),
            str(out),
        ],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=False,
        env={**os.environ, "PYTHONPATH": str(ROOT / "src")},
    )
    assert done.returncode == 0, f"docs build failed:\n{done.stdout[-3000:]}\n{done.stderr[-3000:]}"
    return out


@pytest.fixture(scope="module")
def chromium(tmp_path_factory: pytest.TempPathFactory) -> list[str]:
    """The command line of headless Chromium, isolated in its own profile."""
    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    if exe is None:
        _unavailable("chromium (apt-get install -y chromium)")
    profile = tmp_path_factory.mktemp("chromium-profile")
    return [
        exe,
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--hide-scrollbars",
        f"--user-data-dir={profile}",
    ]


def _run_chromium(command: list[str]) -> subprocess.CompletedProcess:
    done = subprocess.run(command, capture_output=True, text=True, timeout=120, check=False)
    assert done.returncode == 0, f"chromium failed ({done.returncode}): {done.stderr[-2000:]}"
    return done


class _Page(HTMLParser):
    """Headings and image sources of a DOM dump."""

    def __init__(self) -> None:
        super().__init__()
        self.h1: list[str] = []
        self.images: list[str] = []
        self._in_h1 = False

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        if tag == "h1":
            self._in_h1 = True
            self.h1.append("")
        elif tag == "img":
            src = dict(attrs).get("src")
            if src:
                self.images.append(src)

    def handle_endtag(self, tag: str) -> None:
        if tag == "h1":
            self._in_h1 = False

    def handle_data(self, data: str) -> None:
        if self._in_h1:
            self.h1[-1] += data


_DOMS: dict[Path, _Page] = {}


def _dom(chromium: list[str], page: Path) -> _Page:
    """The page's DOM after its scripts ran (each page is loaded once per session)."""
    if page not in _DOMS:
        done = _run_chromium([*chromium, "--dump-dom", page.as_uri()])
        parsed = _Page()
        parsed.feed(done.stdout)
        _DOMS[page] = parsed
    return _DOMS[page]


def _clean(heading: str) -> str:
    """A heading's text without its permalink sign, with plain quotes and spaces."""
    text = heading.replace("#", "").replace("\u2019", "'").replace("\u00b6", "")
    return re.sub(r"\s+", " ", text).strip()


def _image_file(page: Path, src: str) -> Path:
    url = urlparse(src)
    assert url.scheme in ("", "file"), f"{page.name}: image from outside the site: {src}"
    return Path(unquote(url.path)) if url.scheme == "file" else (page.parent / unquote(url.path))


def _is_real_image(path: Path) -> bool:
    head = path.read_bytes()[:512]
    if head.startswith(b"\x89PNG\r\n\x1a\n"):
        return path.stat().st_size > 1000
    return path.suffix == ".svg" and b"<svg" in path.read_bytes()


@pytest.mark.parametrize("name", sorted(PAGES))
def test_page_renders_with_its_heading_and_images(site: Path, chromium: list[str], name: str):
    page = site / name
    assert page.is_file(), f"{name} was not built"
    dom = _dom(chromium, page)
    headings = [_clean(h) for h in dom.h1]
    assert PAGES[name] in headings, f"{name}: h1 {headings}"
    for src in dom.images:
        path = _image_file(page, src)
        assert path.is_file(), f"{name}: missing image {src}"
        assert _is_real_image(path), f"{name}: {src} is not a PNG or SVG"


@pytest.mark.parametrize("name", sorted(PAGES_WITH_IMAGES))
def test_figures_are_on_the_page(site: Path, chromium: list[str], name: str):
    dom = _dom(chromium, site / name)
    figures = [s for s in dom.images if s.endswith((".png", ".svg"))]
    assert len(figures) >= PAGES_WITH_IMAGES[name], f"{name}: images {dom.images}"
    for src in figures:
        assert _is_real_image(_image_file(site / name, src)), src


def test_screenshot_of_an_example_is_not_blank(site: Path, chromium: list[str], tmp_path: Path):
    from PIL import Image

    shot = tmp_path / "shot.png"
    page = site / "auto_examples" / "plot_custom_finger.html"
    _run_chromium([*chromium, "--window-size=1280,2400", f"--screenshot={shot}", page.as_uri()])
    pixels = np.asarray(Image.open(shot).convert("L"), dtype=float)
    assert pixels.shape == (2400, 1280)
    # A blank page is one colour; a rendered one has text, code and figures: many grey levels
    # and a good share of the page away from the background.
    background = np.median(pixels)
    assert len(np.unique(pixels.astype(int))) > 50
    assert 0.03 < np.mean(np.abs(pixels - background) > 32) < 0.9


def test_api_page_lists_the_public_namespace():
    import bionic_reflex

    text = (DOCS / "api" / "index.rst").read_text(encoding="utf-8")
    text = text.split(".. toctree::")[0]  # the autosummary lists, not the page's own toctree
    listed = set(re.findall(r"^   ([A-Za-z_]\w*)$", text, flags=re.MULTILINE))
    assert listed == set(bionic_reflex.__all__) - {"__version__"}
