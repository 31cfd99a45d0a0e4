"""The HTML report of a run directory: ``index.html`` next to the logs and figures.

``write_report(run_dir) -> Path`` reads every run log ``RUN_DIR/*.npz`` (as written by
``dynstack run/compare``), writes the 3D replay of each one (``<stem>_replay.html``, see
:mod:`dynstack.replay`; only when missing or older than its log) and ``index.html``: the
summary table (:func:`dynstack.summary.format_table`, as an HTML table), the paper-style
figures found in the directory (COM/ZMP, formulation/solver times, forces, task errors,
torque check) and the links to the replays. Every link is relative: the directory can be
moved, zipped or opened from ``file://``.

``dynstack report RUN_DIR`` calls it; ``dynstack run/compare/demo`` call it at the end
(``--no-report`` to skip). Headless screenshots of the pages (for the docs, and what the
tests look at) by :func:`screenshot`, with Chromium::

    python -m dynstack.report --screenshots docs/img RUN_DIR
"""

from __future__ import annotations

import argparse
import html
import os
import shutil
import subprocess
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

from dynstack.log import Log
from dynstack.summary import format_table, summarize

#: (title, file suffix) of the figure sections, in the order of the paper.
FIGURES = (
    ("COM and ZMP in the support polygon (Fig. 2)", "_com_zmp.png"),
    ("Formulation time (bold) and solver time (thin) per cycle (Figs. 3-5)", "_timings.png"),
    ("Contact forces", "_forces.png"),
    ("Task errors", "_task_errors.png"),
    ("Torque check: ‖q̈(τ) − q̈ commanded‖", "_torque_check.png"),
    ("Walk: footprints, COM, ZMP reference and ZMP (top view)", "_walk_top.png"),
    ("Walk: centre of pressure of each sole", "_walk_cop.png"),
    ("Push recovery: survival over push impulse × direction (dynstack sweep)", "_survival.png"),
)
REPLAY_SUFFIX = "_replay.html"
CHROMIUM_NAMES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")
#: Flags of every headless Chromium call (no network, no GPU, a fresh profile each time);
#: --enable-unsafe-swiftshader: WebGL by the software renderer (no GPU in CI).
CHROMIUM_FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--no-first-run",
                  "--disable-background-networking", "--disable-component-update",
                  "--disable-sync", "--enable-unsafe-swiftshader", "--hide-scrollbars")


# -- the report ---------------------------------------------------------------------------

def run_logs(run_dir) -> list[Path]:
    """The run logs of ``run_dir`` (``*.npz``), sorted by name."""
    return sorted(Path(run_dir).glob("*.npz"))


def replay_path(log_path) -> Path:
    log_path = Path(log_path)
    return log_path.with_name(log_path.stem + REPLAY_SUFFIX)


def table_cells(text: str) -> tuple[list[str], list[list[str]], list[str]]:
    """(header, rows, notes) of a :func:`format_table` text: the columns are cut at the
    positions of its dashed rule, so the HTML table shows exactly the same cells."""
    lines = text.splitlines()
    if len(lines) < 2:
        return [], [], lines
    rule = lines[1]
    spans, start = [], None
    for i, char in enumerate(rule + " "):
        if char == "-" and start is None:
            start = i
        elif char != "-" and start is not None:
            spans.append((start, i))
            start = None
    starts = [a for a, _ in spans]
    bounds = list(zip(starts, starts[1:] + [None]))

    def cut(line: str) -> list[str]:
        return [line[a:b].strip() for a, b in bounds]

    rows, notes = [], []
    for line in lines[2:]:
        if line.startswith("  "):  # "  goal failed: ..." after the table
            notes.append(line.strip())
        else:
            rows.append(cut(line))
    return cut(lines[0]), rows, notes


def _html_table(header, rows) -> str:
    head = "".join(f"<th>{html.escape(h)}</th>" for h in header)
    body = "\n".join("<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in row) + "</tr>"
                     for row in rows)
    return f'<table class="summary">\n<tr>{head}</tr>\n{body}\n</table>'


def _ran_on(log: Log, robot) -> bool:
    """Whether ``log`` is a run of ``robot`` (same name and configuration size)."""
    return (robot is not None and log.meta.get("robot") == robot.name
            and log["q"].shape[1] == robot.nq)


def _run_line(log: Log, log_path: Path, replay: Path | None) -> str:
    meta = log.meta
    duration = float(log["t"][-1] - log["t"][0] + meta.get("dt", 0.0)) if len(log) else 0.0
    parts = [f"<b>{html.escape(str(meta.get('scenario', '')))} / "
             f"{html.escape(str(meta.get('formulation', '')))}</b>",
             f"solver {html.escape(str(meta.get('solver', '')))}",
             f"robot {html.escape(str(meta.get('robot', '')))}",
             f"dt {float(meta.get('dt', 0.0)) * 1e3:g} ms", f"{duration:.3g} s, {len(log)} cycles",
             f'log <a href="{html.escape(log_path.name)}">{html.escape(log_path.name)}</a>']
    if replay is not None:
        parts.insert(0, f'<a class="replay" href="{html.escape(replay.name)}">3D replay</a>')
    return "<li>" + " · ".join(parts) + "</li>"


_STYLE = """
body { font: 14px/1.45 sans-serif; margin: 1.5em auto; max-width: 1200px; padding: 0 1em;
       color: #222; }
h1 { font-size: 1.5em; } h2 { font-size: 1.2em; margin-top: 1.6em; }
table.summary { border-collapse: collapse; font-size: 13px; }
table.summary th, table.summary td { border: 1px solid #bbb; padding: 3px 7px;
       text-align: left; white-space: nowrap; }
table.summary th { background: #eee; }
a.replay { font-weight: bold; }
.figures img { max-width: 100%; border: 1px solid #ddd; margin: 4px 0; }
.notes { color: #a00; }
"""


def write_report(run_dir, replays: bool = True, fps: float | None = None, robot=None) -> Path:
    """Write ``run_dir/index.html`` (and the missing or outdated replays); return its path.

    A replay draws ``robot`` (the Robot that ran, e.g. the scenario's) for the logs of
    that robot, and rebuilds the robot from the log's ``meta["robot_source"]`` for the
    others (:func:`dynstack.replay.replay_robot`)."""
    from dynstack import replay as replay_module
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise ValueError(f"run directory {str(run_dir)!r} does not exist")
    paths = run_logs(run_dir)
    if not paths:
        raise ValueError(f"no run log (*.npz) in {str(run_dir)!r}; write one with `dynstack run`")
    logs = [Log.load(path) for path in paths]
    items = []
    for path, log in zip(paths, logs):
        target = replay_path(path)
        if replays and len(log) and (not target.exists()
                                     or target.stat().st_mtime < path.stat().st_mtime):
            ran = robot if _ran_on(log, robot) else None
            replay_module.write_replay(log, target, fps=fps or replay_module.DEFAULT_FPS,
                                       robot=ran)
        items.append(_run_line(log, path, target if target.exists() else None))
    header, rows, notes = table_cells(format_table([summarize(log) for log in logs]))
    sections = []
    for title, suffix in FIGURES:
        images = sorted(p.name for p in run_dir.glob(f"*{suffix}"))
        if images:
            tags = "\n".join(f'<p><img src="{html.escape(name)}" alt="{html.escape(name)}"></p>'
                             for name in images)
            sections.append(f"<h2>{html.escape(title)}</h2>\n<div class=\"figures\">{tags}</div>")
    scenarios = sorted({str(log.meta.get("scenario", "")) for log in logs})
    title = f"dynstack report — {', '.join(scenarios)}"
    notes_html = ("<ul class=\"notes\">" + "".join(f"<li>{html.escape(n)}</li>" for n in notes)
                  + "</ul>") if notes else ""
    page = f"""<!DOCTYPE html>
<html>
<head>
<meta charset="utf-8">
<title>{html.escape(title)}</title>
<style>{_STYLE}</style>
</head>
<body>
<h1>{html.escape(title)}</h1>
<p>Whole-body inverse dynamics as a strict hierarchy of tasks (Mansard, ICRA 2012):
the runs of <code>{html.escape(run_dir.resolve().name)}</code>.</p>
<h2>Runs</h2>
<ul>
{chr(10).join(items)}
</ul>
<h2>Summary</h2>
<p>Times are per control cycle (median/90th percentile); ZMP out is the largest distance of
the ZMP outside the support polygon; min fn the smallest normal point force; goals the
phase goals met.</p>
{_html_table(header, rows)}
{notes_html}
{chr(10).join(sections)}
</body>
</html>
"""
    index = run_dir / "index.html"
    index.write_text(page, encoding="utf-8")
    return index


# -- headless Chromium ----------------------------------------------------------------------

def find_chromium() -> str | None:
    """The path of a Chromium (or Chrome) binary, or None."""
    override = os.environ.get("DYNSTACK_CHROMIUM")
    if override:
        return override
    for name in CHROMIUM_NAMES:
        path = shutil.which(name)
        if path:
            return path
    return None


@dataclass
class PageCapture:
    """What headless Chromium saw of a page: its console lines and the errors among them."""

    png: Path
    console: list[str] = field(default_factory=list)
    errors: list[str] = field(default_factory=list)
    returncode: int = 0
    stderr: str = ""


def _console_errors(lines: list[str]) -> list[str]:
    """The console lines that are page errors: console.error and uncaught exceptions."""
    return [line for line in lines
            if ":ERROR:CONSOLE" in line or "Uncaught" in line or "SyntaxError" in line]


def screenshot(page, png, fragment: str = "", size: tuple[int, int] = (1280, 800),
               budget_ms: int = 8000, timeout: float = 180.0) -> PageCapture:
    """Open the HTML file ``page`` from ``file://`` in headless Chromium (a fresh profile),
    let it run ``budget_ms`` of virtual time, save a screenshot to ``png`` and collect the
    console messages. ``fragment`` is appended to the URL (``"t=2.0"``: replay time)."""
    chromium = find_chromium()
    if chromium is None:
        raise RuntimeError("Chromium was not found (Debian: apt-get install chromium)")
    png = Path(png).resolve()
    png.parent.mkdir(parents=True, exist_ok=True)
    if png.exists():
        png.unlink()
    url = Path(page).resolve().as_uri() + (f"#{fragment}" if fragment else "")
    with tempfile.TemporaryDirectory(prefix="dynstack-chromium-") as profile:
        command = [chromium, *CHROMIUM_FLAGS, f"--user-data-dir={profile}",
                   "--enable-logging=stderr", "--v=0", f"--window-size={size[0]},{size[1]}",
                   f"--virtual-time-budget={budget_ms}", f"--screenshot={png}", url]
        result = subprocess.run(command, capture_output=True, text=True, timeout=timeout,
                                stdin=subprocess.DEVNULL)
    console = [line for line in result.stderr.splitlines() if "CONSOLE" in line]
    return PageCapture(png=png, console=console, errors=_console_errors(console),
                       returncode=result.returncode, stderr=result.stderr)


def screenshots(run_dir, out_dir, replay_time: float | None = None) -> list[Path]:
    """Screenshots of a run directory's report and of its first replay, as
    ``out_dir/report_<scenario>.png`` and ``out_dir/replay_<scenario>.png``."""
    run_dir, out_dir = Path(run_dir), Path(out_dir)
    index = write_report(run_dir)
    log_path = run_logs(run_dir)[0]
    log = Log.load(log_path)
    scenario = str(log.meta.get("scenario", "run"))
    if replay_time is None:  # the middle of the run
        replay_time = float(log["t"][0] + 0.5 * (log["t"][-1] - log["t"][0]))
    shots = [screenshot(index, out_dir / f"report_{scenario}.png", size=(1200, 1400)),
             screenshot(replay_path(log_path), out_dir / f"replay_{scenario}.png",
                        fragment=f"t={replay_time:.3f}")]
    for shot in shots:
        if shot.errors or not shot.png.exists():
            raise RuntimeError(f"{shot.png.name}: " + ("; ".join(shot.errors)
                                                       or f"no screenshot\n{shot.stderr}"))
    return [shot.png for shot in shots]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m dynstack.report",
                                     description="Write RUN_DIR/index.html and the 3D replays.")
    parser.add_argument("run_dir")
    parser.add_argument("--no-replay", action="store_true", help="no 3D replay pages")
    parser.add_argument("--screenshots", metavar="DIR",
                        help="also save report_<scenario>.png and replay_<scenario>.png in DIR "
                        "(headless Chromium)")
    parser.add_argument("--time", type=float, default=None,
                        help="replay time of the screenshot, s (default: mid-run)")
    args = parser.parse_args(argv)
    try:
        index = write_report(args.run_dir, replays=not args.no_replay)
        print(index)
        if args.screenshots:
            for path in screenshots(args.run_dir, args.screenshots, args.time):
                print(path)
    except (ValueError, RuntimeError) as error:
        print(f"dynstack.report: error: {error}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
