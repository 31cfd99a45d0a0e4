"""docs/benchmarks.md and docs/img/bench_*.png from the result of :func:`dynstack.bench.main`."""

from __future__ import annotations

import math
from pathlib import Path

from dynstack.bench.peer_venv import repo_root



def _save(fig, path: Path) -> Path:
    """Lay out, write (110 dpi) and close a figure; returns its path."""
    import matplotlib.pyplot as plt  # already loaded (Agg) by _plots

    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path

def _pinv_weighting(cases) -> str:
    """The sentence on PINV's torque metric in the paper rows of ``cases``."""
    weightings = {r.get("weighting") for r in cases
                  if r.get("kind") == "paper" and r.get("formulation") == "pinv"}
    if weightings == {"paper"}:
        return ("PINV weights its inverses as the paper's eq. (14), W = S A⁻¹ N Sᵀ "
                "(`weighting=\"paper\"`), its inequalities dropped.")
    return ("PINV's weighting is not recorded in this run (runs before the `weighting` "
            "option: W = I), its inequalities dropped.")


def _f(value, digits=0):
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "–"
    return f"{value:.{digits}f}"


def _table(header, lines) -> list[str]:
    out = ["| " + " | ".join(header) + " |", "|" + "|".join(" --- " for _ in header) + "|"]
    out += ["| " + " | ".join(str(c) for c in line) + " |" for line in lines]
    return out


TIMING_COLUMNS = ("form. med", "form. p90", "solver med", "solver p90", "cycle med", "cycle p90")
"""The headers of :func:`_timing_cells`."""


def _timing_cells(r):
    return [
        _f(r["formulation_us"]["median"]),
        _f(r["formulation_us"]["p90"]),
        _f(r["solver_us"]["median"]),
        _f(r["solver_us"]["p90"]),
        _f(r["cycle_us"]["median"]),
        _f(r["cycle_us"]["p90"]),
    ]


def _plots(result, folder: Path) -> dict[str, Path]:
    """Write the figures of ``result`` into ``folder``; their paths by name (those drawn)."""
    import matplotlib

    matplotlib.use("Agg")

    folder.mkdir(parents=True, exist_ok=True)
    cases = [r for r in result["cases"] if "error" not in r]
    written = {}

    paper = [r for r in cases if r.get("kind") == "paper"]
    if paper:
        written["paper"] = _save(_paper_figure(paper), folder / "bench_paper.png")

    backends = [r for r in cases if r.get("kind") == "backend_replay"]
    if backends:
        written["backends"] = _save(_backend_figure(backends), folder / "bench_backends.png")

    tsid = [r for r in cases if r.get("kind") in ("tsid", "placo")]  # the peers
    red = [r for r in paper if r["scenario"] == "waist" and r["formulation"] == "red"]
    if tsid and red:
        written["tsid"] = _save(_peer_figure(red, tsid), folder / "bench_tsid.png")

    growth = [r for r in cases if r.get("kind") == "growth"]
    if growth:
        written["growth"] = _save(_growth_figure(growth), folder / "bench_growth.png")
    return written


def _paper_figure(paper):
    """bench_paper.png: formulation and solver times of the paper's cases, per scenario."""
    import matplotlib.pyplot as plt
    import numpy as np

    scenarios = list(dict.fromkeys(r["scenario"] for r in paper))
    fig, axes = plt.subplots(
        1, len(scenarios), figsize=(4.5 * len(scenarios), 3.8), squeeze=False
    )
    for ax, scenario in zip(axes[0], scenarios):
        rows = [r for r in paper if r["scenario"] == scenario]
        labels = [
            f"{r['formulation']}\n{r['solver'].replace('active_set', 'a.set')}" for r in rows
        ]
        x = np.arange(len(rows))
        for shift, key, label, color in (
            (-0.2, "formulation_us", "formulation", "tab:blue"),
            (0.2, "solver_us", "solver", "tab:orange"),
        ):
            medians = [r[key]["median"] for r in rows]
            ax.bar(x + shift, medians, 0.4, label=label, color=color)
            above = [r[key]["p90"] - r[key]["median"] for r in rows]
            ax.errorbar(x + shift, medians, yerr=[np.zeros(len(rows)), above],
                        fmt="none", ecolor="k", capsize=3)
        ax.set_xticks(x, labels, fontsize=8)
        ax.set_yscale("log")
        ax.set_title(f"{scenario} (median, bar to p90)")
        ax.set_ylabel("µs per cycle")
    axes[0][0].legend(fontsize=8)
    return fig


def _backend_figure(backends):
    """bench_backends.png: the solve medians of each backend on the captured problems."""
    import matplotlib.pyplot as plt
    import numpy as np

    groups = list(dict.fromkeys((r["scenario"], r["formulation"]) for r in backends))
    fig, ax = plt.subplots(figsize=(7, 3.8))
    variants = list(dict.fromkeys((r["solver"], r["warm"]) for r in backends))
    width = 0.8 / len(variants)
    for j, (solver, warm) in enumerate(variants):
        values = []
        for group in groups:
            match = [
                r
                for r in backends
                if (r["scenario"], r["formulation"]) == group
                and (r["solver"], r["warm"]) == (solver, warm)
            ]
            values.append(match[0]["solver_us"]["median"] if match else np.nan)
        ax.bar(
            np.arange(len(groups)) + (j - (len(variants) - 1) / 2) * width,
            values,
            width,
            label=f"{solver} {'warm' if warm else 'cold'}",
        )
    ax.set_xticks(np.arange(len(groups)), [f"{s}/{f}" for s, f in groups])
    ax.set_yscale("log")
    ax.set_ylabel("µs per solve (median)")
    ax.set_title("HQP backends on the captured problems")
    ax.legend(fontsize=8)
    return fig


def _peer_figure(red, tsid):
    """bench_tsid.png: RED's waist runs next to the peers' (``tsid``), cost and task errors."""
    import matplotlib.pyplot as plt
    import numpy as np

    rows = red + tsid
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 3.8))
    labels = [f"{r['formulation']}\n{r.get('variant', r['solver'])[:12]}" for r in rows]
    x = np.arange(len(rows))
    ax1.bar(
        x,
        [r["formulation_us"]["median"] for r in rows],
        0.5,
        label="formulation / problem data",
    )
    ax1.bar(
        x,
        [r["solver_us"]["median"] for r in rows],
        0.5,
        bottom=[r["formulation_us"]["median"] for r in rows],
        label="solver",
    )
    ax1.plot(x, [r["cycle_us"]["p90"] for r in rows], "k_", markersize=20, label="cycle p90")
    ax1.set_xticks(x, labels, fontsize=8)
    ax1.set_ylabel("µs per cycle (median)")
    peers = dict.fromkeys({"tsid": "TSID", "placo": "PlaCo"}[r["formulation"]] for r in tsid)
    ax1.set_title("waist stack: dynstack RED vs " + " and ".join(peers))
    ax1.legend(fontsize=8)
    names = sorted({n for r in rows for n in r["task_errors"]})
    width = 0.8 / len(rows)
    for j, r in enumerate(rows):
        ax2.bar(
            np.arange(len(names)) + (j - (len(rows) - 1) / 2) * width,
            [r["task_errors"].get(n, {}).get("max", np.nan) * 1e3 for n in names],
            width,
            label=f"{r['formulation']} {r.get('variant', r['solver'])[:12]}",
        )
    ax2.set_xticks(np.arange(len(names)), names, rotation=30, fontsize=8)
    ax2.set_yscale("log")
    ax2.set_ylabel("max task error (×1e-3: m or rad)")
    ax2.legend(fontsize=8)
    return fig


def _growth_figure(growth):
    """bench_growth.png: the cycle and solver medians along each growth sweep."""
    import matplotlib.pyplot as plt

    sweeps = list(dict.fromkeys(r["sweep"] for r in growth))
    fig, axes = plt.subplots(1, len(sweeps), figsize=(4.5 * len(sweeps), 3.6), squeeze=False)
    for ax, sweep in zip(axes[0], sweeps):
        rows = [r for r in growth if r["sweep"] == sweep]
        for formulation in dict.fromkeys(r["formulation"] for r in rows):
            sub = [r for r in rows if r["formulation"] == formulation]
            if sweep == "robot":
                order = sorted({(r["nv"], r["robot"]) for r in rows})
                position = {name: i for i, (_, name) in enumerate(order)}
                sub = sorted(sub, key=lambda r: position[r["robot"]])
                xs = [position[r["robot"]] for r in sub]
                ax.set_xticks(
                    range(len(order)), [f"{n}\n(nv {v})" for v, n in order], fontsize=7
                )
            else:
                xs = [r[sweep] for r in sub]
            ax.plot(
                xs, [r["cycle_us"]["median"] for r in sub], "o-", label=f"{formulation} cycle"
            )
            ax.plot(
                xs,
                [r["solver_us"]["median"] for r in sub],
                "x--",
                label=f"{formulation} solver",
            )
        ax.set_xlabel(
            {"robot": "robot", "levels": "task levels (talos)", "contacts": "contacts (talos)"}[
                sweep
            ]
        )
        ax.set_ylabel("µs (median)")
        ax.set_yscale("log")
        ax.legend(fontsize=7)
    return fig


def markdown(result, images: dict[str, Path], docs: Path) -> str:
    """docs/benchmarks.md: its sections in order (images linked relative to ``docs``)."""
    cases = result["cases"]
    paper = [r for r in cases if r.get("kind") == "paper"]
    lines = [
        *_header_lines(result),
        *_goal_lines(result),
        *_paper_lines(result, paper, images, docs),
        *_backend_lines(cases, images, docs),
        *_peer_lines(result, cases, paper, images, docs),
        *_growth_lines(cases, images, docs),
        *_time_lines(result),
    ]
    return "\n".join(lines) + "\n"


def _header_lines(result) -> list[str]:
    """The title, the machine and the run, and how to read the times."""
    m = result["machine"]
    return [
        "# Benchmarks",
        "",
        (
            "Produced by `dynstack bench --docs --json out/bench.json` (`make bench`); every figure "
            "below comes from one run on one machine. Do not edit by hand (re-render from the JSON: "
            "`python -m dynstack.bench.report out/bench.json`)."
        ),
        "",
        (
            f"- machine: {m['cpu']}, {m['cores']} cores, load average (1 min) at the start "
            f"{m.get('load_average_1min')}"
        ),
        (
            f"- BLAS threads: {m['blas_threads']} (OMP/OPENBLAS/MKL/NUMBA_NUM_THREADS=1 and "
            "threadpoolctl)"
        ),
        f"- date: {m['date']}; Python {m['python']}; "
        + ", ".join(f"{k} {v}" for k, v in m.get("versions", {}).items()),
        f"- run: {'quick' if result.get('quick') else 'full'}, {result.get('elapsed_s', 0):.0f} s",
        "",
        (
            "Times are µs per control cycle, median and 90th percentile, after "
            "20 warm-up cycles. Absolute times on a shared machine drift; the ratios of one run hold."
        ),
        "",
    ]


def _goal_lines(result) -> list[str]:
    """The goals section: each goal of issue 6 with its value, target and verdict."""
    lines = ["## Goals (issue 6)", ""]
    lines += _table(
        ["goal", "value", "target", "verdict", "detail"],
        [
            [
                g["goal"],
                _f(g["value"], 2),
                f"≤ {g['target']}",
                {True: "met", False: "**MISSED**", None: "not measured"}[g["met"]],
                g["detail"],
            ]
            for g in result["goals"]
        ],
    )
    return lines


def _paper_lines(result, paper, images, docs) -> list[str]:
    """Section 1, the paper's comparison: the table of its cases, their ratios, the plot."""
    cases = result["cases"]
    lines = [
        "",
        "## 1. The paper's comparison (Sec. IV)",
        "",
        (
            "Formulation = the whole cycle but the solver call (Pinocchio included); solver = "
            f"the HQP call (HQP, RED) or the pseudo-inverse (PINV). {_pinv_weighting(cases)} "
            "Talos, dt = 1 ms; waist: "
            "the whole scenario, lotus and arm_step: their first cycles (see `cycles`)."
        ),
        "",
    ]
    lines += _paper_table(paper)
    lines += [
        "",
        (
            "Ratios of medians (paper: HQP solver ≈ 1.3 × PINV; RED solver ≈ 0.25 × HQP; "
            "formulation ≈ solver for RED and PINV, ≈ 0 for HQP):"
        ),
        "",
    ]
    lines += _ratio_table(result["ratios"])
    if "paper" in images:
        lines += ["", f"![paper comparison]({images['paper'].relative_to(docs)})"]
    return lines


def _paper_table(paper) -> list[str]:
    """Section 1's table of the paper's cases (a failed case: its error)."""
    return _table(
        [
            "scenario",
            "formulation",
            "solver",
            "cycles",
            *TIMING_COLUMNS,
            "iterations med",
            "statuses",
        ],
        [
            [
                r["scenario"],
                r["formulation"],
                r["solver"],
                r.get("cycles", "–"),
                *(_timing_cells(r) if "error" not in r else ["–"] * len(TIMING_COLUMNS)),
                _f(r["iterations"]["median"]) if "error" not in r else "–",
                ", ".join(f"{k} {v}" for k, v in r.get("statuses", {}).items())
                if "error" not in r
                else f"FAILED: {r['error']}",
            ]
            for r in paper
        ],
    )


def _ratio_table(ratios) -> list[str]:
    """Section 1's table of the ratios of medians, per scenario and backend."""
    return _table(
        [
            "scenario",
            "backend",
            "HQP/PINV solver",
            "RED/HQP solver",
            "RED form./solver",
            "PINV form./solver",
            "HQP form./solver",
        ],
        [
            [
                e["scenario"],
                e["solver"],
                _f(e["hqp_solver_over_pinv_solver"], 2),
                _f(e["red_solver_over_hqp_solver"], 2),
                _f(e["red_formulation_over_red_solver"], 2),
                _f(e["pinv_formulation_over_pinv_solver"], 2),
                _f(e["hqp_formulation_over_hqp_solver"], 2),
            ]
            for e in ratios
        ],
    )


def _backend_lines(cases, images, docs) -> list[str]:
    """Section 2, the HQP backends replayed on the captured problems, and its plot."""
    backends = [r for r in cases if r.get("kind") == "backend_replay"]
    lines = [
        "",
        "## 2. HQP backends on the problems of the scenarios",
        "",
        (
            "The `hqp.Level` lists of windows of consecutive cycles spread over a run (the "
            "windows column, in scenario time; a warm start does not cross them), captured "
            "from a run (driven by daqp), "
            "replayed through `dynstack.hqp.solve`: active_set cold (`warm_start=None`), warm "
            "(the previous cycle's active set), daqp, in three rounds of one pass of each "
            "over the problems (each problem's fastest round: a burst of load does not "
            "decide a median). Agreement: the largest difference of "
            "per-level violation norms vs the cascade reference, and vs daqp on the levels "
            "where both must agree (met by both, or rows of equal norms: daqp minimises a "
            "row-normalised violation)."
        ),
        "",
    ]
    lines += _table(
        [
            "problems",
            "windows",
            "n_x × rows (levels)",
            "backend",
            "warm",
            "solves",
            "median",
            "p90",
            "iterations med",
            "Δviolation vs cascade",
            "Δ vs daqp (levels)",
        ],
        [
            [
                f"{r['scenario']}/{r['formulation']}",
                ", ".join("{:g}–{:g}".format(*w) for w in r.get("windows_s", [])) + " s",
                f"{r['problem']['n_x']} × {r['problem']['rows']} ({r['problem']['levels']})",
                r["solver"],
                "yes" if r["warm"] else "no",
                r["cycles"],
                _f(r["solver_us"]["median"]),
                _f(r["solver_us"]["p90"]),
                _f(r["iterations"]["median"]),
                f"{r.get('agreement_vs_cascade', {}).get('max_abs', float('nan')):.1e}",
                (
                    f"{r['agreement_vs_daqp']['max_abs']:.1e} "
                    f"({r['agreement_vs_daqp']['levels_compared']}/{r['agreement_vs_daqp']['levels']})"
                    if "agreement_vs_daqp" in r
                    else "–"
                ),
            ]
            for r in backends
        ],
    )
    for r in (r for r in cases if r.get("kind") == "solver_baseline"):
        lines += ["", (
            f"The same problems on {r['commit']} (before the solver's split by stage), "
            f"active_set warm, {r['pairs']} alternating fresh processes per side "
            "(`dynstack.bench.solver_baseline`), medians per pair this / "
            f"{r['commit']} (µs): " + "; ".join(
                f"{name} " + ", ".join(f"{a:.1f} / {b:.1f}"
                                       for a, b in zip(figures["this"], figures["baseline"]))
                + f" (violations differ by {figures['violation_difference']:.1e})"
                for name, figures in r["sets"].items()) + ".")]
    if "backends" in images:
        lines += ["", f"![backends]({images['backends'].relative_to(docs)})"]
    return lines


def _peer_lines(result, cases, paper, images, docs) -> list[str]:
    """Section 3, TSID and PlaCo on the waist stack (or why they were not run)."""
    tsid = [r for r in cases if r.get("kind") == "tsid"]
    placo = [r for r in cases if r.get("kind") == "placo"]
    lines = ["", "## 3. TSID and PlaCo on the same stack", ""]
    if tsid:
        lines += _tsid_lines(cases, paper, tsid, placo, images, docs)
    else:
        lines += [f"TSID was not run: {result.get('tsid', {}).get('reason', 'unknown')}"]
    lines += _placo_lines(result, cases, paper, tables=not tsid)
    return lines


def _tsid_lines(cases, paper, tsid, placo, images, docs) -> list[str]:
    """Section 3's TSID part: its stack, the peers' tables next to RED, the paired runs."""
    red = [
        r
        for r in paper
        if r["scenario"] == "waist" and r["formulation"] == "red" and "error" not in r
    ]
    lines = _tsid_stack_paragraphs(tsid[0])
    lines += _peer_tables(red + tsid + placo)
    paired = [r for r in cases if r.get("kind") == "paired_tsid"]
    for r in paired:
        lines += _paired_tsid_paragraphs(r)
    if "tsid" in images:
        lines += ["", f"![TSID]({images['tsid'].relative_to(docs)})"]
    return lines


def _tsid_stack_paragraphs(t) -> list[str]:
    """Section 3's paragraphs on TSID's stack and on where it loses the exact stack."""
    lines = [
        (
            f"TSID {t['tsid']['versions']['tsid']} (pin {t['tsid']['versions']['pin']}, its own "
            "venv `.venv-tsid`), the waist scenario's Talos stack: two Contact6d soles on the "
            "same 5 cm × 3 cm rectangles with a friction pyramid of the same mu as dynstack's "
            "soles, joint bounds "
            f"({t['tsid']['joint_bounds']})"
            + (f", |τ| within the URDF efforts ({t['tsid']['actuation_bounds']})"
               if t["tsid"].get("actuation_bounds") else "")
            + ", then one weighted level: right hand "
            f"{t['weights']['right_hand_reach']:g}, left hand {t['weights']['left_hand_reach']:g}, "
            f"COM {t['weights']['com']:g}, waist {t['weights']['waist']:g}, damping (posture, "
            f"dynstack's per-joint gains) {t['weights']['damping']:g}; same gains, references "
            "(sampled per cycle), dt, "
            "duration and integrator. TSID's cycle = setting the references + "
            "`computeProblemData` (Pinocchio included) + `solver.solve` + reading q̈; its "
            f"QP: {t['tsid']['n_var']} variables, {t['tsid']['n_eq']} equalities, "
            f"{t['tsid']['n_in']} inequalities. TSID solves a 2-level weighted QP, dynstack the "
            "strict hierarchy: both the cost and the tracking are shown."
        ),
        "",
    ]
    lines += [
        (
            "TSID loses the exact stack: once the hands are held in 6D (t = 2 s) and the waist "
            "moves sideways, the weighted QP trades the hand and waist tasks against the "
            "contacts and the joint bounds, the right foot unloads, and eiquadprog reports the "
            "QP infeasible; the run stops there (`cycles` counts what was run). The strict "
            "hierarchy keeps every task to a fraction of a millimetre. The second TSID row "
            "keeps the hands' position-only reach tasks instead of the 6D hold: it runs the "
            "whole motion and gives the cost over the same cycles."
        ),
        "",
    ]
    return lines


def _peer_tables(rows) -> list[str]:
    """Section 3's tables of RED's, TSID's and PlaCo's ``rows``: times, largest task errors."""
    lines = _table(
        [
            "",
            "variant / solver",
            "cycles",
            "form./data med",
            "p90",
            "solver med",
            "p90",
            "cycle med",
            "cycle p90",
            "max task error med",
            "max task error max",
        ],
        [
            [
                r["formulation"],
                r.get("variant", r["solver"]),
                r["cycles"],
                *_timing_cells(r),
                _f(r["max_task_error"]["median"], 5),
                _f(r["max_task_error"]["max"], 5),
            ]
            for r in rows
        ],
    )
    names = sorted({n for r in rows for n in r["task_errors"]})
    lines += [
        "",
        "Largest error per task (m or rad; reach tasks: before the hold, hold tasks: after):",
        "",
    ]
    lines += _table(
        ["task", *[f"{r['formulation']} {r.get('variant', r['solver'])}"
                   for r in rows]],
        [
            [
                n,
                *[
                    _f(r["task_errors"].get(n, {}).get("max", float("nan")), 5)
                    for r in rows
                ],
            ]
            for n in names
        ],
    )
    return lines


def _paired_tsid_paragraphs(r) -> list[str]:
    """Section 3's paragraphs on one row of paired RED / TSID runs: in the loop, alone."""
    each = ", ".join(f"{red_run['median']:.0f} / {tsid_run['median']:.0f}"
                     for red_run, tsid_run in zip(r["runs"]["red"], r["runs"]["tsid"]))
    lines = ["", (
        f"Side by side (the goals): RED (active_set) and TSID's same-stack run, "
        f"alternately, {len(r['runs']['red'])} times each on the {r['cycles']} cycles "
        f"TSID completes, each run a fresh process; cycle medians RED / TSID per pair "
        f"(µs): {each}; best medians "
        f"{r['best']['red']['median']:.0f} / {r['best']['tsid']['median']:.0f}, best p90 "
        f"{r['best']['red']['p90']:.0f} / {r['best']['tsid']['p90']:.0f}."
    )]
    if "alone" in r:
        each = ", ".join(f"{red_run['median']:.0f} / {tsid_run['median']:.0f}"
                         for red_run, tsid_run in zip(r["alone"]["red"],
                                                      r["alone"]["tsid"]))
        lines += ["", (
            "The controllers alone, in the same runs: each process then steps a "
            "fresh controller through its run's states back to back, with nothing "
            "between the cycles (no integration, no logging), so its code and data "
            f"stay in the caches; cycle medians RED / TSID per pair (µs): {each}; "
            f"best medians {r['best_alone']['red']['median']:.0f} / "
            f"{r['best_alone']['tsid']['median']:.0f}."
        )]
    return lines


def _growth_lines(cases, images, docs) -> list[str]:
    """Section 4, the growth of the cycle cost over the sweeps, and its plot."""
    growth = [r for r in cases if r.get("kind") == "growth"]
    lines = [
        "",
        "## 4. Growth of the cost",
        "",
        (
            "A generic stack from each robot's roles (joint limits ≺ right hand ≺ left hand "
            "≺ COM ≺ waist ≺ damping, both soles), the waist going down 3 cm; sweeps over the "
            "robots, the number of levels and the contacts (talos; a hand in contact has no "
            "task)."
        ),
        "",
    ]
    lines += _table(
        [
            "sweep",
            "robot",
            "nv",
            "levels",
            "contacts",
            "formulation",
            "solver",
            *TIMING_COLUMNS,
        ],
        [
            [
                r["sweep"],
                r["robot"],
                r["nv"],
                r["levels"],
                r["contacts"],
                r["formulation"],
                r["solver"],
                *_timing_cells(r),
            ]
            for r in growth
        ],
    )
    if "growth" in images:
        lines += ["", f"![growth]({images['growth'].relative_to(docs)})"]
    return lines


def _time_lines(result) -> list[str]:
    """The "Where the time goes" section: the run's notes and how to read them (if any)."""
    if result.get("notes"):
        return ["", "## Where the time goes", "", *result["notes"], *READING]
    return []


def _placo_lines(result, cases, paper, tables: bool) -> list[str]:
    """Section 3's PlaCo paragraphs: its stack, its paired runs with RED, and (``tables``:
    when TSID's tables, which hold PlaCo's rows, are not there) its rows next to RED's."""
    placo = [r for r in cases if r.get("kind") == "placo"]
    if not placo:
        return ["", f"PlaCo was not run: {result.get('placo', {}).get('reason', 'unknown')}"]
    p = placo[0]
    info, settings = p["placo"], p["placo"]["settings"]
    lines = ["", (
        f"PlaCo {info['versions']['placo']} (pin {info['versions']['pin']}, its own venv "
        "`.venv-placo`), the same stack, input, integrator and task errors as TSID's: two "
        "planar contacts (hard frame tasks of zero gains on the soles, the ZMP in the same "
        "5 cm × 3 cm rectangles, a friction pyramid of the same mu on each 6D wrench), the "
        "joint position and velocity limits and |τ| within the URDF efforts (hard), then "
        "one weighted level with TSID's "
        f"weights, contact forces and moments regularised by {settings['weight_forces']:g}, "
        f"torques by `torque_cost` = {settings['torque_cost']:g} (PlaCo's default, 1e-3, "
        "trades the COM and waist tracking for smaller torques); every gain set (PlaCo's "
        "default kp is 1000). PlaCo's cycle = setting the references + the state and `update_kinematics` (the form./data column) + "
        "`solver.solve` (every task's update, the QP's assembly and its solve by qpmad) + "
        f"reading q̈; its QP: {info['n_var']} variables, {info['n_in']} inequalities, the "
        "equalities eliminated before the solve. "
        + (f"It solved every one of the {p['cycles_run']} cycles asked." if p.get("completed")
           else f"It stopped after {p['cycles_run']} cycles: its QP failed.")
    )]
    if tables:
        red = [r for r in paper if r["scenario"] == "waist" and r["formulation"] == "red"
               and "error" not in r]
        lines += [""] + _table(
            ["", "variant / solver", "cycles", *TIMING_COLUMNS, "max task error med",
             "max task error max"],
            [[r["formulation"], r.get("variant", r["solver"]), r["cycles"], *_timing_cells(r),
              _f(r["max_task_error"]["median"], 5), _f(r["max_task_error"]["max"], 5)]
             for r in red + placo])
    for r in (r for r in cases if r.get("kind") == "paired_placo"):
        for label, runs, best in (("in the loop", r["runs"], r["best"]),
                                  ("the controllers alone", r["alone"], r["best_alone"])):
            each = ", ".join(f"{a['median']:.0f} / {b['median']:.0f}"
                             for a, b in zip(runs["red"], runs["placo"]))
            lines += ["", (
                f"RED (active_set) and PlaCo side by side, {label}: alternately, "
                f"{len(runs['red'])} times each on the {r['cycles']} cycles PlaCo completes, "
                f"each run a fresh process; cycle medians RED / PlaCo per pair (µs): {each}; "
                f"best medians {best['red']['median']:.0f} / {best['placo']['median']:.0f}, "
                f"best p90 {best['red']['p90']:.0f} / {best['placo']['p90']:.0f}."
            )]
    return lines


READING = [
    (
        "- Reading: TSID's whole cycle is C++ behind one Python call per phase. dynstack's "
        "cycle is the one cycle of every stack (`Controller.step`): the Pinocchio calls of "
        "`Robot.update`, one numba call for the frames (on views of Pinocchio's joint "
        "data), one call per task writing its rows into its slice (a numba kernel for the "
        "built-in tasks), one numba call for the contact rows, then, for RED with the "
        "active_set backend, one numba call for RED's levels, the solve and the decoding "
        "(the solver time is the solve's, timed inside the call), and with another backend "
        "the levels, the backend's Python entry and the decoding. What is "
        "left above their sum is the cost of those calls' Python and the cache misses "
        "between them: every phase runs noticeably slower inside the closed loop (with the "
        "integration and the logging between the cycles) than repeated in isolation."
    ),
    (
        "- Where a p90 sits far above its median, a few percent of the cycles were stalled by "
        "other processes on this shared 2-core machine. The medians and their ratios, measured "
        "in one run, are the figures to read; the p90s need a quiet machine."
    ),
]


def write_docs(result, root: Path | None = None) -> list[Path]:
    root = root or repo_root()
    docs = root / "docs"
    images = _plots(result, docs / "img")
    path = docs / "benchmarks.md"
    path.write_text(markdown(result, images, docs))
    return [path, *images.values()]


if (
    __name__ == "__main__"
):  # re-render the docs from a saved result: python -m dynstack.bench.report FILE
    import json
    import sys

    for written in write_docs(json.loads(Path(sys.argv[1]).read_text())):
        print(f"wrote {written}")
