"""The HTML report of `report --html` and `compensate --html`: every plot and table, the hashes, offline.

The last tests render the pages in headless Chromium (Debian's ``chromium``; skipped, saying so,
where it is not installed): the DOM Chromium builds holds every image and table, and the
screenshot shows the images at their decoded size.
"""

import base64
import io
import json
import re
import shutil
import subprocess
from html.parser import HTMLParser

import numpy as np
import pytest
from click.testing import CliRunner
from matplotlib.image import imread
from robots import BIPED130, sha256, standing_pattern_of

from gaitfix import __version__
from gaitfix.cli import cli
from gaitfix.reporting.html import html_path
from gaitfix.reporting.table import STAGE_HEADER, report_rows, stage_rows

URDF = BIPED130.parent / "biped130.urdf"
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
DATA_URI = re.compile(r"data:image/png;base64,[A-Za-z0-9+/=]+")


class Page(HTMLParser):
    """What a page holds: its tags, images, tables (rows of cell texts), attribute names and values."""

    def __init__(self, text: str):
        super().__init__()
        self.tags, self.images, self.tables, self.attributes, self.attribute_names = [], [], [], [], []
        self._cell = None
        self.feed(text)

    def handle_starttag(self, tag, attrs):
        self.tags.append(tag)
        self.attributes += [value or "" for _, value in attrs]
        self.attribute_names += [name for name, _ in attrs]
        if tag == "img":
            self.images.append(dict(attrs))
        elif tag == "table":
            self.tables.append([])
        elif tag == "tr":
            self.tables[-1].append([])
        elif tag in ("td", "th"):
            self._cell = []

    def handle_endtag(self, tag):
        if tag in ("td", "th"):
            self.tables[-1][-1].append("".join(self._cell))
            self._cell = None

    def handle_data(self, data):
        if self._cell is not None:
            self._cell.append(data)

    def table_with(self, header) -> list[tuple[str, ...]]:
        """The body rows of the table whose header row is ``header``."""
        found = [t for t in self.tables if tuple(t[0]) == tuple(header)]
        assert len(found) == 1, [t[0] for t in self.tables]
        return [tuple(row) for row in found[0][1:]]

    def pngs(self) -> list[bytes]:
        """The images' decoded bytes (each must be a base64 PNG data URI)."""
        out = []
        for image in self.images:
            prefix = "data:image/png;base64,"
            assert image["src"].startswith(prefix)
            out.append(base64.b64decode(image["src"][len(prefix):], validate=True))
        return out


def invoke(*args):
    return CliRunner().invoke(cli, [str(a) for a in args], catch_exceptions=False)


@pytest.fixture(scope="module")
def pages(tmp_path_factory, biped130):
    """`report --html` and `compensate --html` of a 3-step walk, with --json/--report and --plots beside."""
    from gaitfix.generate.walk import generate_walk
    from gaitfix.io import write_pattern

    folder = tmp_path_factory.mktemp("html")
    walk = folder / "walk3.csv"
    write_pattern(generate_walk(biped130, speed_kmh=3.0, steps=3), walk)
    robot = ("--robot", BIPED130)
    result = invoke("report", walk, *robot, "--json", folder / "report.json", "--plots", folder / "report_plots",
                    "--html", folder / "report.html", "--min-force", 0.2)
    assert result.exit_code == 0, result.output
    result = invoke("compensate", walk, *robot, "-o", folder / "out.csv", "--report", folder / "stages.json",
                    "--plots", folder / "compensate_plots", "--html", folder / "compensate.html")
    assert result.exit_code == 0, result.output
    return folder, walk


def load(path):
    text = path.read_text(encoding="utf-8")
    return text, Page(text)


@pytest.mark.slow
def test_report_page_holds_the_table_every_plot_and_the_hashes(pages):
    folder, walk = pages
    text, page = load(folder / "report.html")
    summary = json.loads((folder / "report.json").read_text())
    assert page.table_with(("section", "value")) == report_rows(summary)
    pngs = page.pngs()
    written = sorted((folder / "report_plots").iterdir())
    assert len(pngs) == len(written) == 4  # zmp_error, moment_force, zmp_top, joint_effort
    assert sorted(pngs) == sorted(p.read_bytes() for p in written)  # the very images --plots writes
    files = page.table_with(("file", "name", "SHA-256"))
    assert files == [("input", walk.name, sha256(walk)), ("config", BIPED130.name, sha256(BIPED130)),
                     ("URDF", URDF.name, sha256(URDF))]
    options = dict(page.table_with(("option", "value")))
    assert options["--min-force"] == "0.2" and options["--robot"] == str(BIPED130)
    assert "--fail-above" not in options  # not given
    assert f"gaitfix {__version__}" in text and "biped130" in page.tables[0][2][1]


@pytest.mark.slow
def test_compensate_page_holds_the_stage_table_each_stage_report_and_four_plots(pages):
    folder, walk = pages
    _, page = load(folder / "compensate.html")
    summary = json.loads((folder / "stages.json").read_text())
    assert page.table_with(STAGE_HEADER) == stage_rows(summary)
    stage_reports = [t for t in page.tables if tuple(t[0]) == ("section", "value")]
    assert [[tuple(r) for r in t[1:]] for t in stage_reports] == [report_rows(s) for s in summary["stages"].values()]
    pngs = page.pngs()
    assert len(pngs) == 4 and all(png.startswith(PNG_SIGNATURE) for png in pngs)
    shapes = [imread(p).shape for p in sorted((folder / "compensate_plots").iterdir())]
    assert sorted(imread(io.BytesIO(png)).shape for png in pngs) == sorted(shapes)
    assert ("input", walk.name, sha256(walk)) in page.table_with(("file", "name", "SHA-256"))
    options = dict(page.table_with(("option", "value")))
    assert options["--ff"] == "ff3" and options["--knee"] == "on" and options["--refine"] == "false"


@pytest.mark.slow
@pytest.mark.parametrize("name", ["report.html", "compensate.html"])
def test_pages_need_nothing_from_outside(pages, name):
    text, page = load(pages[0] / name)
    assert not {"script", "link", "iframe", "object", "embed"} & set(page.tags)
    assert all(value.startswith("data:image/png;base64,") for value in
               (image["src"] for image in page.images))
    rest = DATA_URI.sub("", text)
    assert "://" not in rest and "url(" not in rest and "@import" not in rest
    assert not [name for name in page.attribute_names if name.startswith("on")]  # no event handlers
    assert not [a for a in page.attributes if a.startswith(("http", "//", "file:", "javascript:"))]


@pytest.mark.slow
def test_the_same_report_gives_the_same_page_byte_for_byte(pages):
    folder, walk = pages
    before = (folder / "report.html").read_bytes()
    result = invoke("report", walk, "--robot", BIPED130, "--json", folder / "report.json", "--plots",
                    folder / "report_plots", "--html", folder / "report.html", "--min-force", 0.2)
    assert result.exit_code == 0 and (folder / "report.html").read_bytes() == before


@pytest.mark.slow
def test_several_inputs_give_one_page_each_named_after_the_input(tmp_path, biped130):
    from gaitfix.io import write_pattern

    standing = standing_pattern_of(biped130, duration=0.3)
    sources = [tmp_path / "stand.csv", tmp_path / "stand.mcap"]
    for source in sources:
        write_pattern(standing, source)
    result = invoke("compensate", *sources, "--robot", BIPED130, "--out-dir", tmp_path / "out", "--ff", "ff2",
                    "--fb", "off", "--html", tmp_path / "pages" / "run.html")
    assert result.exit_code == 0, result.output
    assert sorted(p.name for p in (tmp_path / "pages").iterdir()) == ["run.stand.csv.html", "run.stand.mcap.html"]
    for source in sources:
        page = Page(html_path(tmp_path / "pages" / "run.html", source, 2).read_text())
        assert page.table_with(("file", "name", "SHA-256"))[0] == ("input", source.name, sha256(source))
        assert len(page.pngs()) == 4


def test_html_path_of_one_input_is_the_file_itself(tmp_path):
    assert html_path(tmp_path / "a.html", "x/walk.csv", 1) == tmp_path / "a.html"
    assert html_path(tmp_path / "a.html", "x/walk.csv", 3) == tmp_path / "a.walk.csv.html"


@pytest.mark.slow
def test_divergence_still_writes_the_page_saying_so(tmp_path, biped130):
    from gaitfix.generate.walk import generate_walk
    from gaitfix.io import write_pattern

    config = tmp_path / "robot.toml"
    config.write_text(BIPED130.read_text().replace('urdf = "biped130.urdf"', f'urdf = "{URDF}"')
                      + "\n[compensation]\nmax_pendulum = 0.001\n")
    walk = tmp_path / "walk.csv"
    write_pattern(generate_walk(biped130, speed_kmh=3.0, steps=3), walk)
    result = invoke("compensate", walk, "--robot", config, "-o", tmp_path / "out.csv", "--html", tmp_path / "d.html")
    assert result.exit_code == 3
    text, page = load(tmp_path / "d.html")
    assert "Diverged: stage ff" in text and not (tmp_path / "out.csv").exists()
    assert [row[0] for row in page.table_with(STAGE_HEADER)][-1] == "ff" and len(page.pngs()) == 4


# -- rendered by Chromium -----------------------------------------------------------------------

WINDOW_WIDTH = 1280
MAIN_WIDTH = 1000  # main's max-width in the page's style: the images are drawn this wide


@pytest.fixture(scope="module")
def browser() -> str:
    """Debian's chromium, or the test skipped saying it is missing."""
    found = shutil.which("chromium") or shutil.which("chromium-browser")
    if found is None:
        pytest.skip("chromium is not installed (Debian: apt-get install chromium; .ci/run tries): "
                    "the HTML report was not rendered in a browser")
    return found


def run_chromium(browser, page, *args, tmp_path) -> str:
    command = [browser, "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
               "--force-device-scale-factor=1", f"--user-data-dir={tmp_path / 'profile'}", *args, page.as_uri()]
    return subprocess.run(command, capture_output=True, text=True, timeout=120, check=True).stdout


@pytest.mark.slow
@pytest.mark.parametrize("name", ["report.html", "compensate.html"])
def test_chromium_builds_every_image_and_table(browser, pages, name, tmp_path):
    source = Page((pages[0] / name).read_text())
    dom = Page(run_chromium(browser, pages[0] / name, "--dump-dom", tmp_path=tmp_path))
    assert dom.pngs() == source.pngs()
    assert dom.tables == source.tables and len(dom.tables) >= 3


def last_drawn_row(browser, chromium_page, tmp_path, height: int) -> tuple[int, np.ndarray]:
    """Screenshot a page in a ``WINDOW_WIDTH`` × ``height`` window: its last non-white pixel row, and the image."""
    shot = tmp_path / "shot.png"
    run_chromium(browser, chromium_page, f"--window-size={WINDOW_WIDTH},{height}", f"--screenshot={shot}",
                 tmp_path=tmp_path)
    image = imread(shot)[:, :, :3]
    assert image.shape[:2] == (height, WINDOW_WIDTH)
    return int(np.flatnonzero(np.any(image < 0.98, axis=(1, 2)))[-1]), image


def saturated(image: np.ndarray) -> int:
    """Pixels of a colour (not white, grey or black): the plot lines."""
    return int(np.sum(image.max(axis=2) - image.min(axis=2) > 0.3))


@pytest.mark.slow
@pytest.mark.parametrize("name", ["report.html", "compensate.html"])
def test_chromium_draws_every_image_at_its_decoded_size(browser, pages, name, tmp_path):
    """The page is taller than the same page without its images by exactly the images' drawn height.

    A broken image would be drawn as its alt text, one line high (the smallest plot is 200 px high).
    """
    path = pages[0] / name
    text = path.read_text()
    images = [imread(io.BytesIO(png))[:, :, :3] for png in Page(text).pngs()]
    images_height = sum(image.shape[0] * MAIN_WIDTH / image.shape[1] for image in images)
    window = int(images_height) + 3000
    bare = tmp_path / "bare.html"
    bare.write_text(re.sub(r"<img [^>]*>", "", text))
    full_end, shot = last_drawn_row(browser, path, tmp_path, window)
    bare_end, _ = last_drawn_row(browser, bare, tmp_path, window)
    assert full_end < window - 100  # the whole page is in the window
    assert full_end - bare_end == pytest.approx(images_height, abs=10)
    expected = sum(saturated(image) * MAIN_WIDTH / image.shape[1] for image in images)
    assert saturated(shot) > 0.6 * expected  # their colours are drawn (resampled to MAIN_WIDTH)
