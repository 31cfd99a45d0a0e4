"""``dynstack sweep``: the command line of :mod:`dynstack.sweep`.

    dynstack sweep SCENARIO --push-force 50:400:50 --push-direction 0:360:45
                   [--push-start S --push-duration S] [--formulations red,hqp]
                   [--robot NAME] [--duration S] [--workers N | --address ADDR]
                   [--mass-scale LIST] [--friction LIST] [--gain-scale LIST]
                   [--effort-scale LIST] [--f-min LIST]
                   [--support scenario,ankle,sole] [--stack paper,hip,hip_arms]
                   [--sample N [--seed S]] [--bisect STEPS] --out results.parquet

A LIST or range is ``START:STOP:STEP`` (STOP included), ``A,B,C`` or one number; push
directions are taken modulo 360 (0:360:45 is 8 directions). The grid is every
combination; ``--sample N`` draws N of them at random instead; ``--bisect STEPS`` finds,
for every combination but the force, the largest survived force between the smallest
and the largest of ``--push-force`` (:func:`dynstack.sweep.bisection.bisect_pushes`) and
prints it against the capture-point bound. The survival map is written next to the
Parquet file (``<stem>_survival.png``).
"""

from __future__ import annotations

from pathlib import Path

from dynstack.sweep.grid import STACKS, SUPPORTS, parse_range

FORMULATIONS = ("red", "hqp", "pinv")


def _names(text: str, allowed, option: str) -> list[str]:
    names = list(dict.fromkeys(n.strip() for n in text.split(",") if n.strip()))
    unknown = [n for n in names if n not in allowed]
    if unknown or not names:
        raise ValueError(f"--{option}: unknown value(s) {unknown or [text]}; expected a "
                         f"comma-separated subset of {list(allowed)}")
    return names


def add_sweep_parser(commands, scenarios, positive, count) -> None:
    """The ``sweep`` subcommand of the ``dynstack`` parser."""
    sweep = commands.add_parser("sweep", help="push-recovery sweep of MuJoCo runs on Ray "
                                "(docs/robustness.md)")
    sweep.add_argument("scenario", choices=scenarios)
    sweep.add_argument("--push-force", required=True, help="N, range or list")
    sweep.add_argument("--push-direction", default="0:315:45",
                       help="degrees from +x about the vertical, range or list")
    sweep.add_argument("--push-start", default="0.3", help="s, range or list (default 0.3)")
    sweep.add_argument("--push-duration", default="0.1", help="s, range or list (default 0.1)")
    sweep.add_argument("--formulations", default="red", help="comma-separated, default red")
    sweep.add_argument("--robot", default="talos", help="a catalogue name (default talos)")
    sweep.add_argument("--duration", type=positive("duration"), default=None,
                       help="simulated time, s (default: the scenario's)")
    sweep.add_argument("--dt", type=positive("dt"), default=1e-3, help="control period, s")
    sweep.add_argument("--mass-scale", default="1", help="controller's model masses × this")
    sweep.add_argument("--friction", default="1", help="MuJoCo floor friction coefficient")
    sweep.add_argument("--gain-scale", default="1", help="task kp × this, kd × its root")
    sweep.add_argument("--effort-scale", default="1",
                       help="every actuator's effort × this (MuJoCo and the controller)")
    sweep.add_argument("--f-min", default="0",
                       help="N, each contact point's normal force >= this from 0.5 s before "
                       "the push (the pressure margin)")
    sweep.add_argument("--support", default="scenario", help=f"subset of {list(SUPPORTS)}")
    sweep.add_argument("--stack", default="paper", help=f"subset of {list(STACKS)}")
    where = sweep.add_mutually_exclusive_group()
    where.add_argument("--workers", type=count("workers"), default=None,
                       help="local Ray CPUs (default: all)")
    where.add_argument("--address", default=None, help="join this Ray cluster instead")
    sweep.add_argument("--sample", type=count("sample"), default=None,
                       help="draw this many variations of the grid at random")
    sweep.add_argument("--seed", type=int, default=0, help="seed of --sample")
    sweep.add_argument("--bisect", type=count("bisect"), default=None, metavar="STEPS",
                       help="bisect the force per cell, STEPS times")
    sweep.add_argument("--out", required=True, help="the Parquet file of the results")
    sweep.add_argument("--quiet", action="store_true", help="no progress bar")


def sweep_axes(args) -> dict:
    """The grid's axes from the parsed options (ValueError on a bad value)."""
    directions = sorted({d % 360.0 for d in parse_range(args.push_direction, "push-direction")})
    axes = {
        "scenario": [args.scenario], "robot": [args.robot],
        "formulation": _names(args.formulations, FORMULATIONS, "formulations"),
        "duration": [float("nan") if args.duration is None else args.duration],
        "dt": [args.dt],
        "push_force": parse_range(args.push_force, "push-force"),
        "push_direction": directions,
        "push_start": parse_range(args.push_start, "push-start"),
        "push_duration": parse_range(args.push_duration, "push-duration"),
        "mass_scale": parse_range(args.mass_scale, "mass-scale"),
        "friction": parse_range(args.friction, "friction"),
        "gain_scale": parse_range(args.gain_scale, "gain-scale"),
        "support": _names(args.support, SUPPORTS, "support"),
        "stack": _names(args.stack, STACKS, "stack"),
        "effort_scale": parse_range(args.effort_scale, "effort-scale"),
        "f_min": parse_range(args.f_min, "f-min"),
    }
    if min(axes["push_force"]) < 0:
        raise ValueError("--push-force: forces must be >= 0 N")
    if min(axes["f_min"]) < 0:
        raise ValueError("--f-min: forces must be >= 0 N")
    return axes


def format_bisection(cells) -> str:
    """The table of :func:`bisect_pushes`: one line per cell."""
    lines = ["direction  formulation  support   stack  efforts  f_min  largest survived     "
             "smallest failed   capture bound  fraction"]
    for c in cells:
        failed = ("> high" if c["smallest_failed"] is None else
                  f"{c['smallest_failed']:6.1f} N {c['smallest_failed_impulse']:5.2f} N·s")
        survived = f"{c['largest_survived']:6.1f} N {c['largest_survived_impulse']:5.2f} N·s"
        lines.append(f"{c['push_direction']:7.0f}°  {c['formulation']:>11}  {c['support']:>8}  "
                     f"{c['stack']:>5}  {c['effort_scale']:5.3g} ×  {c['f_min']:3.3g} N  "
                     f"{survived}  {failed:>18}  "
                     f"{c['capture_bound']:8.2f} N·s  {c['bound_fraction']:6.2f}"
                     + (f"  ({c['errors']} runs ended on an error)" if c["errors"] else ""))
    return "\n".join(lines)


def run_sweep_command(args, show_progress: bool) -> int:
    """Run the sweep (or the bisection) of the parsed options, print its summary."""
    from dynstack.sweep.grid import grid, sample
    from dynstack.sweep.survival_map import plot_survival_map
    axes = sweep_axes(args)
    out = Path(args.out)
    if out.suffix != ".parquet":
        raise ValueError(f"--out must name a .parquet file, got {args.out!r}")
    out.parent.mkdir(parents=True, exist_ok=True)
    if args.bisect is not None and args.sample is not None:
        raise ValueError("--bisect and --sample cannot go together")
    if args.bisect is not None:
        from dynstack.sweep.bisection import bisect_pushes
        forces = axes.pop("push_force")
        if len(forces) < 2:
            raise ValueError("--bisect needs a --push-force range LOW:HIGH:STEP or list")
        cells = grid(**axes)
        result = bisect_pushes(cells, out, low=min(forces), high=max(forces),
                               steps=args.bisect, workers=args.workers, address=args.address,
                               progress=show_progress)
        print(format_bisection(result))
    from dynstack.sweep.driver import read_results, run_sweep
    if args.bisect is None:
        variations = (sample(args.sample, args.seed, **axes) if args.sample is not None
                      else grid(**axes))
        table = run_sweep(variations, out, workers=args.workers, address=args.address,
                          progress=show_progress)
    else:
        table = read_results(out)
    rows = table.to_pylist()
    errors = sum(1 for r in rows if r["error"] is not None)
    survived = sum(1 for r in rows if r["survived"])
    png = plot_survival_map(rows, out.with_name(out.stem + "_survival.png"))
    print(f"\n{len(rows)} runs in {out}: {survived} survived, "
          f"{len(rows) - survived - errors} fell, {errors} errors; survival map {png}")
    for row in rows:
        if row["error"] is not None:
            print(f"  error: force {row['push_force']:g} N, direction "
                  f"{row['push_direction']:g}°: {row['error']}")
    return 0
