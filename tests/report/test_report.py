"""The HTML report and the 3D replay of a run, looked at as a person would: headless
Chromium opens both from file://, a screenshot is taken, the console has no error and the
3D canvas is not blank."""

import re
from pathlib import Path

import numpy as np
import pytest

from dynstack.cli import main
from dynstack.log import Log
from dynstack.replay import StaticWindow, frame_indices
from dynstack.report import find_chromium, screenshot, table_cells
from dynstack.summary import format_table, summarize

DURATION = 0.1  # s of simulated time: 100 cycles, 4 replay frames at 25 fps
CHROMIUM = find_chromium()
needs_chromium = pytest.mark.skipif(
    CHROMIUM is None, reason="Chromium is not installed (Debian: apt-get install chromium; "
    ".ci/run installs it)")


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    """A short waist run by the CLI: the report and the replay are written at its end."""
    out = tmp_path_factory.mktemp("run")
    status = main(["run", "waist", "--duration", str(DURATION), "--solver", "daqp",
                   "--out", str(out), "--quiet"])
    assert status == 0
    return out


def test_run_writes_the_report_and_the_replay(run_dir):
    assert (run_dir / "index.html").is_file()
    replay = run_dir / "waist_red_replay.html"
    assert replay.is_file()
    assert replay.stat().st_size < 20e6


def test_report_links_are_relative_and_exist(run_dir):
    page = (run_dir / "index.html").read_text()
    links = re.findall(r'(?:href|src)="([^"]+)"', page)
    assert "waist_red_replay.html" in links and "waist_red.npz" in links
    for suffix in ("_com_zmp.png", "_timings.png", "_forces.png", "_task_errors.png"):
        assert f"waist_red{suffix}" in links
    for link in links:
        assert "://" not in link and not link.startswith("/"), link
        assert (run_dir / link).is_file(), link


def test_report_table_has_the_summary_cells(run_dir):
    log = Log.load(run_dir / "waist_red.npz")
    header, rows, _ = table_cells(format_table([summarize(log)]))
    page = (run_dir / "index.html").read_text()
    assert header[:3] == ["scenario", "formulation", "solver"]
    assert rows[0][:4] == ["waist", "red", "daqp", str(len(log))]
    for cell in header + rows[0]:
        assert f">{cell.replace('&', '&amp;')}<" in page, cell


def test_replay_is_self_contained(run_dir):
    page = (run_dir / "waist_red_replay.html").read_text()
    assert "<script src" not in page and "<link" not in page
    assert 'fetch("http' not in page
    assert "MeshCat.Viewer" in page and "handle_command_bytearray" in page


def test_report_command_and_its_errors(run_dir, tmp_path, capsys):
    index = run_dir / "index.html"
    index.unlink()
    assert main(["report", str(run_dir), "--no-replay"]) == 0
    assert index.is_file() and str(index) in capsys.readouterr().out
    assert main(["report", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("dynstack: error: no run log")


def test_table_cells_cut_format_table_columns():
    text = "a    bb  c\n---  --  ---\nx y  1   2/3 (+1 n/r)\n  goal failed: x"
    header, rows, notes = table_cells(text)
    assert header == ["a", "bb", "c"]
    assert rows == [["x y", "1", "2/3 (+1 n/r)"]]
    assert notes == ["goal failed: x"]


def test_frame_indices_sample_the_log_at_fps():
    t = np.arange(1000) * 1e-3
    rows = frame_indices(t, 25)
    assert rows[0] == 0 and rows[-1] == 999
    assert np.allclose(np.diff(t[rows[:-1]]), 0.04)


def test_static_window_keeps_the_scene_like_the_server():
    import meshcat
    import meshcat.geometry as g
    window = StaticWindow()
    vis = meshcat.Visualizer(window=window)
    vis["a/b"].set_object(g.Box([1, 1, 1]))
    vis["a/b"].set_property("visible", False)
    vis["a/b"].set_object(g.Sphere(1.0))  # a new object drops the old properties
    vis["a/c"].set_transform(np.eye(4))
    vis["a/c"].delete()
    assert len(window.commands()) == 1
    assert "MeshCat.Viewer" in vis.static_html()


# -- headless Chromium ---------------------------------------------------------------------

def _foreground_fraction(png: Path, box) -> tuple[float, int]:
    """Fraction of the pixels of ``box`` that differ from the background (the median colour
    of their row: meshcat's background is a vertical gradient) and their distinct colours."""
    from PIL import Image
    pixels = np.asarray(Image.open(png).convert("RGB").crop(box), dtype=int)
    background = np.median(pixels, axis=1, keepdims=True)
    foreground = np.abs(pixels - background).max(axis=2) > 40
    colours = np.unique(pixels[foreground].reshape(-1, 3), axis=0)
    return float(foreground.mean()), len(colours)


@needs_chromium
def test_console_errors_are_detected(tmp_path):
    page = tmp_path / "broken.html"
    page.write_text("<html><body><p>x</p><script>undefined_function();</script></body></html>")
    shot = screenshot(page, tmp_path / "broken.png", size=(200, 200), budget_ms=500)
    assert shot.errors, shot.console


@needs_chromium
def test_report_opens_without_console_errors(run_dir, tmp_path):
    shot = screenshot(run_dir / "index.html", tmp_path / "report.png", size=(1200, 1400))
    assert shot.png.is_file(), shot.stderr
    assert not shot.errors, shot.errors
    fraction, colours = _foreground_fraction(shot.png, (0, 0, 1200, 1400))
    assert fraction > 0.02 and colours > 50  # text, table and figures drawn


@needs_chromium
def test_replay_draws_the_robot_without_console_errors(run_dir, tmp_path):
    shot = screenshot(run_dir / "waist_red_replay.html", tmp_path / "replay.png",
                      fragment=f"t={DURATION / 2}", size=(1280, 800))
    assert shot.png.is_file(), shot.stderr
    assert not shot.errors, shot.errors
    # the 3D canvas between the legend (top left) and the controls (right)
    fraction, colours = _foreground_fraction(shot.png, (300, 170, 1000, 800))
    assert fraction > 0.05, fraction  # the robot covers part of the view
    assert colours > 200, colours     # shaded meshes, not flat fills
