"""The survival map, drawn from rows, shows on the report page of a run directory."""

from dynstack import cli
from dynstack.report import write_report
from dynstack.sweep import Variation
from dynstack.sweep.survival_map import plot_survival_map


def _row(force, direction, survived, error=None):
    return {**Variation(push_force=force, push_direction=direction).as_row(),
            "survived": survived, "error": error, "capture_bound": 10.0 + direction / 90.0}


def test_survival_map_on_the_report(tmp_path):
    assert cli.main(["run", "waist", "--duration", "0.02", "--out", str(tmp_path),
                     "--no-report", "--quiet"]) == 0
    rows = [_row(f, d, f < 120, None if f < 180 else "ValueError: x")
            for f in (60.0, 150.0, 200.0) for d in (0.0, 90.0, 180.0, 270.0)]
    rows += [{**r, "formulation": "hqp"} for r in rows]
    png = plot_survival_map(rows, tmp_path / "push_survival.png")
    assert png.stat().st_size > 10_000
    page = write_report(tmp_path, replays=False).read_text()
    assert '<img src="push_survival.png"' in page
    assert "Push recovery" in page
