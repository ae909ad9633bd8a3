"""``singmap plot``: the fixed class palette read back from the PNG, filters, the README's
commands."""

import re
import shlex

import numpy as np
import pytest
from matplotlib.colors import to_rgb
from matplotlib.image import imread
from result_support import RI_IO, RI_RO_IIM, RO_II, fourbar_result_file, record
from service_support import ROOT

from singmap.cli import main
from solver.classes import CLASSES
from solver.palette import CLASS_COLOURS, NONE_LEFT, SEVERAL


@pytest.fixture
def drawn(tmp_path):
    """A result of four large boxes: two confirmed classes, an ambiguous box, a possible class."""
    return fourbar_result_file(tmp_path / "result.json", [
        record((-3, -1), (-3, -1), [RI_IO], [RI_IO]),
        record((1, 3), (1, 3), [RO_II], [RO_II]),
        record((-3, -1), (1, 3), [RI_IO, RO_II], []),
        record((1, 3), (-3, -1), [RI_RO_IIM], []),
    ])


def pixels(path) -> dict[tuple[int, int, int], int]:
    """How many pixels of each 8-bit RGB colour a PNG holds."""
    rgb = np.round(imread(path)[:, :, :3] * 255).astype(np.int64).reshape(-1, 3)
    codes, counts = np.unique(rgb @ np.array([1 << 16, 1 << 8, 1]), return_counts=True)
    return {(c >> 16, c >> 8 & 255, c & 255): int(n) for c, n in zip(codes.tolist(),
                                                                      counts.tolist(), strict=True)}


def rgb8(colour) -> tuple[int, int, int]:
    """A colour as 8-bit RGB."""
    return tuple(int(round(255 * v)) for v in to_rgb(colour))


def faint(colour: str) -> tuple[int, int, int]:
    """The fill of a box whose class is not confirmed (see solver.plot._style)."""
    return rgb8(tuple(1 - 0.45 * (1 - np.array(to_rgb(colour)))))


def test_every_class_has_its_own_fixed_colour():
    assert set(CLASS_COLOURS) == set(CLASSES) and len(CLASSES) == 21
    colours = {c.lower() for c in CLASS_COLOURS.values()}
    assert len(colours) == 21 and not colours & {SEVERAL.lower(), NONE_LEFT.lower()}


def test_the_png_holds_the_palette_colours_of_the_drawn_classes(drawn, tmp_path):
    figure = tmp_path / "fig.png"
    assert main(["plot", str(drawn), "--axes", "t1,t3", "-o", str(figure)]) == 0
    counts = pixels(figure)
    assert counts.get(rgb8(CLASS_COLOURS[RI_IO]), 0) > 5000
    assert counts.get(rgb8(CLASS_COLOURS[RO_II]), 0) > 5000
    assert counts.get(faint(SEVERAL), 0) > 2000  # ambiguous: hatched over faint grey
    assert counts.get(faint(CLASS_COLOURS[RI_RO_IIM]), 0) > 2000
    others = [c for cls, c in CLASS_COLOURS.items() if cls not in (RI_IO, RO_II, RI_RO_IIM)]
    assert all(counts.get(rgb8(c), 0) == 0 for c in others)


def test_classes_filter_keeps_the_boxes_that_may_hold_them(drawn, tmp_path):
    figure = tmp_path / "fig.png"
    assert main(["plot", str(drawn), "--axes", "t1,t3", "--classes", "RO,II", "-o",
                 str(figure)]) == 0
    counts = pixels(figure)
    assert counts.get(rgb8(CLASS_COLOURS[RO_II]), 0) > 5000
    assert counts.get(faint(SEVERAL), 0) > 2000
    assert counts.get(rgb8(CLASS_COLOURS[RI_IO]), 0) == 0


def test_the_readmes_quick_start_and_plot_commands_work(tmp_path, monkeypatch):
    text = (ROOT / "README.md").read_text()
    readme = text[text.index("## Quick start"):text.index("## Command line")]
    commands = re.findall(r"singmap (?:classify examples/fourbar\.json|plot result\.json)[^`\n&#]*",
                          readme)
    assert any(c.startswith("singmap plot") for c in commands), commands
    monkeypatch.chdir(tmp_path)
    (tmp_path / "examples").symlink_to(ROOT / "examples")
    for command in dict.fromkeys(c.strip() for c in commands):
        assert main([*shlex.split(command)[1:], "--processes", "1"] if "classify" in command
                    else shlex.split(command)[1:]) == 0, command
    assert (tmp_path / "fig.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
