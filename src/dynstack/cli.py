"""The ``dynstack`` command line: run the paper's experiments, plot them, summarize them.

    dynstack run SCENARIO [--formulation red] [--solver active_set] [--robot ROBOT]
                          [--dt 0.001] [--duration S] [--out DIR] [--check-torques]
                          [--sim rigid|mujoco]   # mujoco: the torques drive MuJoCo
                          [--steps N --stride L --lateral L --turn DEG]   # walk only
                          [--push FORCE,DIRECTION,START,DURATION]   # mujoco only
                          [--support scenario|ankle|sole] [--stack paper|hip|hip_arms]
                          [--effort-scale X] [--f-min N]   # efforts × X, corner forces ≥ N
                          [--gain-scale X]   # every task's kp × X, kd × √X
    dynstack compare SCENARIO [--formulations red,hqp,pinv] ... [--out DIR]
    dynstack demo [--out out]            # compare waist into out/
    dynstack report RUN_DIR [--no-replay]  # RUN_DIR/index.html and the 3D replays
    dynstack bench [--quick] [--json FILE] [--docs]   # the benchmark suite (dynstack.bench)
    dynstack sweep SCENARIO --push-force 50:400:50 --push-direction 0:360:45 ... --out R.parquet
                                         # push-recovery sweep on Ray (dynstack.sweep.command)

``--push``: a push on the base in MuJoCo (N, degrees about the vertical from +x, s, s,
:mod:`dynstack.sim.push`); the summary then says whether the robot survived
(:mod:`dynstack.sweep.survival`).

ROBOT is a catalogue name (default talos), a URDF file or a TOML description
(``dynstack.load_robot``, docs/robots.md). Every option is checked, and every scenario
built, before anything runs; the output
directory is created only once the runs are done; run/compare/demo end by writing the
report of the output directory (``--no-report`` to skip). A bad input prints one line
``dynstack: error: ...`` on stderr and exits with status 2.

When stdout is a terminal, run/compare/demo draw a tqdm bar per run and bench one over its
sections, on stderr (``--quiet``: none); otherwise nothing but the table is printed. A
first control cycle that lasts more than COMPILE_NOTICE_DELAY is compiling the numba
kernels (no cache yet): COMPILE_NOTICE is printed once on stderr.
"""

from __future__ import annotations

import argparse
import math
import shutil
import sys
import threading
from pathlib import Path

FORMULATIONS = ("red", "hqp", "pinv")
SOLVERS = ("active_set", "daqp", "cascade")
SIMULATORS = ("rigid", "mujoco")
CONTACT_MODELS = ("points", "wrench")  # dynstack.contacts.CONTACT_MODELS (no import at start-up)
EXIT_USAGE = 2
COMPILE_NOTICE = "dynstack: compiling kernels, first run only"
COMPILE_NOTICE_DELAY = 5.0  # s: a first cycle slower than this compiles kernels (cached: < 1 s)
BENCH_SECTIONS = 6  # numbered sections of dynstack.bench.main (the last one optional)


class UsageError(Exception):
    """A bad command line or option value: one line on stderr, exit 2."""


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, no usage block
        raise UsageError(message)


def _positive(kind: str, unit: str = " of seconds"):
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"{kind} must be a number{unit}, got {text!r}") from None
        if not (math.isfinite(value) and value > 0):
            raise argparse.ArgumentTypeError(
                f"{kind} must be a positive number{unit}, got {text!r}")
        return value
    return parse


def _count(kind: str):
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{kind} must be an integer, got {text!r}") from None
        if value < 1:
            raise argparse.ArgumentTypeError(f"{kind} must be at least 1, got {text!r}")
        return value
    return parse


def _finite(kind: str):
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{kind} must be a number, got {text!r}") from None
        if not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"{kind} must be a finite number, got {text!r}")
        return value
    return parse


WALK_OPTIONS = ("steps", "stride", "lateral", "turn")


def _walk_options(args) -> dict:
    """The walk's options given on the command line (an error for another scenario)."""
    given = {name: getattr(args, name) for name in WALK_OPTIONS
             if getattr(args, name, None) is not None}
    if given and args.scenario != "walk":
        raise ValueError(f"--{'/--'.join(given)} only apply to the walk scenario, "
                         f"not {args.scenario!r}")
    return given


def _formulation_list(text: str) -> list[str]:
    names = [name.strip() for name in text.split(",") if name.strip()]
    unknown = [name for name in names if name not in FORMULATIONS]
    if unknown or not names:
        raise argparse.ArgumentTypeError(
            f"unknown formulation(s) {unknown or [text]}; "
            f"expected a comma-separated subset of {list(FORMULATIONS)}")
    return list(dict.fromkeys(names))


def _scenario_names() -> list[str]:
    from dynstack.scenarios import scenario_names
    return scenario_names()


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="dynstack",
                     description="Whole-body inverse dynamics as a strict hierarchy of tasks "
                     "(Mansard, ICRA 2012): run and compare the paper's experiments.")
    commands = parser.add_subparsers(dest="command",
                                     metavar="{run,compare,demo,report,bench,sweep}")
    commands.required = True

    def common(sub, default_out):
        sub.add_argument("--solver", choices=SOLVERS, default="active_set", help="HQP backend")
        sub.add_argument("--robot", default="talos",
                         help="a catalogue name (default talos), a URDF file or a TOML "
                         "description of the robot (docs/robots.md)")
        sub.add_argument("--dt", type=_positive("dt"), default=1e-3, help="control period, s")
        sub.add_argument("--duration", type=_positive("duration"), default=None,
                         help="simulated time, s (default: the scenario's)")
        sub.add_argument("--out", default=default_out,
                         help=f"output directory (default {default_out})")
        sub.add_argument("--contact-model", choices=CONTACT_MODELS, default="points",
                         help="the soles' forces: points (one per corner, default) or wrench "
                         "(one 6D wrench in the sole's contact wrench cone; waist, lotus)")
        sub.add_argument("--check-torques", action="store_true",
                         help="log |qdd(tau) - qdd_cmd| (Pinocchio's rigid-contact dynamics)")
        sub.add_argument("--log-scale", action="store_true", help="log scale on the timing figure")
        sub.add_argument("--quiet", action="store_true", help="no progress bar")
        sub.add_argument("--no-report", action="store_true",
                         help="no index.html and 3D replays in the output directory")

    scenarios = _scenario_names()
    run = commands.add_parser("run", help="run one scenario with one formulation")
    run.add_argument("scenario", choices=scenarios)
    run.add_argument("--formulation", choices=FORMULATIONS, default="red")
    run.add_argument("--sim", choices=SIMULATORS, default="rigid",
                     help="rigid: the commanded accelerations integrated with rigid contacts; "
                     "mujoco: the torques drive MuJoCo (docs/mujoco.md)")
    run.add_argument("--steps", type=_count("steps"), default=None,
                     help="walk: number of steps before the closing one (default 10)")
    run.add_argument("--stride", type=_finite("stride"), default=None,
                     help="walk: forward advance per step, m (default: from the leg size)")
    run.add_argument("--lateral", type=_finite("lateral"), default=None,
                     help="walk: leftward advance per step, m (default 0)")
    run.add_argument("--turn", type=_finite("turn"), default=None,
                     help="walk: total change of heading, degrees (positive: left)")
    run.add_argument("--push", default=None, metavar="FORCE,DIRECTION,START,DURATION",
                     help="--sim mujoco: push the base (N, degrees from +x, s, s), "
                     "e.g. 150,90,1.0,0.1; the summary says whether the robot survived")
    run.add_argument("--support", choices=("scenario", "ankle", "sole"), default="scenario",
                     help="the sole contacts: the scenario's, the ankle rectangles or the "
                     "full soles (docs/robustness.md)")
    run.add_argument("--stack", choices=("paper", "hip", "hip_arms"), default="paper",
                     help="hip: add the hip strategy level; hip_arms: that, the hands "
                     "below the COM and the angular momentum damped (docs/robustness.md)")
    run.add_argument("--effort-scale", type=_positive("effort-scale", unit=""), default=1.0,
                     help="every actuator's effort × this, in the controller's torque "
                     "limits and MuJoCo's motors (docs/robustness.md)")
    run.add_argument("--f-min", type=_finite("f-min"), default=0.0,
                     help="N, each contact point's normal force >= this from 0.5 s before "
                     "the push (the pressure margin, docs/robustness.md)")
    run.add_argument("--gain-scale", type=_positive("gain-scale", unit=""), default=1.0,
                     help="every task's kp × this and kd × its square root, from t = 0 "
                     "(the sweep's gains axis, docs/robustness.md)")
    common(run, "out")
    compare = commands.add_parser("compare", help="run one scenario with several formulations")
    compare.add_argument("scenario", choices=scenarios)
    compare.add_argument("--formulations", type=_formulation_list, default=list(FORMULATIONS),
                         help="comma-separated, default red,hqp,pinv")
    common(compare, "out")
    demo = commands.add_parser("demo", help="what `make demo` runs: compare waist into --out")
    common(demo, "out")
    report = commands.add_parser("report", help="write RUN_DIR/index.html and the 3D replays")
    report.add_argument("run_dir", help="a directory written by run/compare/demo")
    report.add_argument("--no-replay", action="store_true", help="no 3D replay pages")
    bench = commands.add_parser("bench", help="the benchmark suite (docs/benchmarks.md)")
    bench.add_argument("--quick", action="store_true", help="a small run, under a minute")
    bench.add_argument("--json", metavar="FILE", help="write every figure to FILE")
    bench.add_argument("--docs", action="store_true",
                       help="write docs/benchmarks.md and docs/img/bench_*.png")
    bench.add_argument("--no-tsid-venv", action="store_true",
                       help="do not create .venv-tsid or .venv-placo when missing (no TSID "
                            "or PlaCo rows then)")
    bench.add_argument("--quiet", action="store_true", help="no progress bar")
    from dynstack.sweep.command import add_sweep_parser
    add_sweep_parser(commands, scenarios, _positive, _count)
    return parser


def show_progress(quiet: bool = False, stdout=None) -> bool:
    """Whether to draw progress bars: stdout is a terminal and ``--quiet`` was not given.
    Otherwise (a pipe, a file, CI) nothing is drawn and the output is the table alone."""
    stdout = stdout if stdout is not None else sys.stdout
    return not quiet and bool(getattr(stdout, "isatty", lambda: False)())


def _terminal_size() -> dict:
    """tqdm's ``ncols`` and ``nrows``: the terminal's, 80 × 24 when it tells none (a fresh
    pseudo-terminal says 0 × 0, and tqdm then draws nothing)."""
    size = shutil.get_terminal_size((80, 24))
    return {"ncols": size.columns or 80, "nrows": size.lines or 24}


_compile_announced = False


def announce_compile(stream=None) -> None:
    """Print COMPILE_NOTICE on stderr, once per process."""
    global _compile_announced
    if _compile_announced:
        return
    _compile_announced = True
    stream = stream or sys.stderr
    stream.write(COMPILE_NOTICE + "\n")
    stream.flush()


class RunProgress:
    """The ``progress(fraction)`` callback of one run (``Scenario.run``, ``run_in_mujoco``).

    With ``show`` a tqdm bar of the run's cycles on ``stream`` (stderr by default), labelled
    ``label``. Whatever ``show``: when the first call (made after the first control cycle)
    has not come COMPILE_NOTICE_DELAY seconds after construction, the first cycle is
    compiling numba kernels and :func:`announce_compile` says so (once per process).
    """

    def __init__(self, label: str, cycles: int, show: bool, stream=None,
                 notice_delay: float = COMPILE_NOTICE_DELAY):
        stream = stream or sys.stderr
        self.bar = None
        if show:
            from tqdm import tqdm
            self.bar = tqdm(total=max(int(cycles), 1), desc=label, unit="cycle", file=stream,
                            mininterval=0.2, leave=True, **_terminal_size())
        self._timer = threading.Timer(notice_delay, announce_compile, kwargs={"stream": stream})
        self._timer.daemon = True
        self._timer.start()

    def __call__(self, fraction: float) -> None:
        self._stop_timer()
        if self.bar is not None:
            done = int(round(self.bar.total * min(max(fraction, 0.0), 1.0)))
            if done > self.bar.n:
                self.bar.update(done - self.bar.n)

    def _stop_timer(self) -> None:
        if self._timer is not None:
            self._timer.cancel()
            self._timer = None

    def close(self) -> None:
        self._stop_timer()
        if self.bar is not None:
            self.bar.close()


class BenchProgress:
    """``log`` of ``dynstack.bench.main`` with a tqdm bar of its numbered sections
    (lines ``"\\n<k>. title"``) when ``show``; the lines are printed above the bar."""

    def __init__(self, show: bool, sections: int = BENCH_SECTIONS, stream=None):
        self.bar = None
        if show:
            from tqdm import tqdm
            self.bar = tqdm(total=sections, desc="bench", unit="section", file=stream or sys.stderr,
                            leave=True, **_terminal_size())

    def __call__(self, message: str = "") -> None:
        if self.bar is None:
            print(message)
            return
        title = message.lstrip("\n")
        number = title.split(".", 1)[0]
        if message.startswith("\n") and number.isdigit():
            self.bar.update(max(int(number) - 1 - self.bar.n, 0))
            self.bar.set_description(f"bench {title.split('(')[0].strip()}"[:60])
        self.bar.write(message, file=sys.stdout)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.update(self.bar.total - self.bar.n)
            self.bar.close()


def _build(args, formulations: list[str]) -> list:
    """Every scenario of the command, built (so that a bad option fails before any run)."""
    from dynstack.scenarios import make
    options = _walk_options(args)
    try:
        scenarios = [make(args.scenario, robot=_robot(args), formulation=f, solver=args.solver,
                          dt=args.dt, duration=args.duration,
                          contact_model=getattr(args, "contact_model", "points"), **options)
                     for f in formulations]
    except ImportError as error:  # a scenario listed but not written yet
        raise ValueError(f"scenario {args.scenario!r} is not available: {error}") from None
    support, stack = getattr(args, "support", "scenario"), getattr(args, "stack", "paper")
    f_min, gain_scale = getattr(args, "f_min", 0.0), getattr(args, "gain_scale", 1.0)
    if (support, stack, f_min, gain_scale) != ("scenario", "paper", 0.0, 1.0):
        from dynstack.sweep.run_one import adapt_scenario
        push = _push(args)
        for scenario in scenarios:
            adapt_scenario(scenario, support, stack, gain_scale=gain_scale, f_min=f_min,
                           push_start=push.start if push is not None else 0.0)
    return scenarios


def _robot(args):
    """The robot of a run: its name, or a copy with ``--effort-scale`` efforts."""
    scale = getattr(args, "effort_scale", 1.0)
    if scale == 1.0:
        return args.robot
    from dynstack.robot import load_robot
    from dynstack.sweep.run_one import scaled_robot
    return scaled_robot(load_robot(args.robot), effort_scale=scale)


def _push(args):
    """The ``--push`` of a run (None without one; ValueError when malformed or without
    ``--sim mujoco``)."""
    text = getattr(args, "push", None)
    if text is None:
        return None
    from dynstack.sim.push import parse_push
    push = parse_push(text)
    if getattr(args, "sim", "rigid") != "mujoco":
        raise ValueError("--push acts in MuJoCo: it needs --sim mujoco")
    return push


def _push_summary(scenario, log, push) -> str:
    """The verdict of a pushed run, with the impulse against the capture-point bound."""
    from dynstack.sweep.run_one import row_figures
    row = row_figures(log, scenario, push, scenario.robot.mass)
    verdict = ("survived" if row["survived"] else
               f"did not survive: {row['reason']} at t = {row['fail_time']:.3f} s")
    return (f"push {push.force:g} N towards {push.direction:g}° at {push.start:g} s for "
            f"{push.duration:g} s ({push.impulse:.3g} N·s, {row['bound_fraction']:.2f} of the "
            f"capture-point bound {row['capture_bound']:.3g} N·s): {verdict}")


def _run_all(args, scenarios, push=None) -> list:
    from dynstack.sim import run_with_torque_check
    logs = []
    show = show_progress(args.quiet)
    for scenario in scenarios:
        label = f"{scenario.name}/{scenario.controller.formulation.name}"
        bar = RunProgress(label, round(scenario.duration / scenario.dt), show)
        try:
            if getattr(args, "sim", "rigid") == "mujoco":
                from dynstack.sim.mujoco import run_in_mujoco
                logs.append(run_in_mujoco(scenario, progress=bar, push=push))
            elif args.check_torques:
                logs.append(run_with_torque_check(scenario, progress=bar))
            else:
                logs.append(scenario.run(progress=bar))
        finally:
            bar.close()
    return logs


def _write(args, logs) -> list[Path]:
    from dynstack import plots
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    scenario = args.scenario
    for log in logs:
        stem = f"{scenario}_{log.meta['formulation']}"
        if log.meta.get("sim") == "mujoco":
            stem += "_mujoco"
            written.append(plots.plot_mujoco_check(log, out / f"{stem}_zmp_slip.png"))
        written.append(log.save(out / f"{stem}.npz"))
        written.append(plots.plot_com_zmp(log, out / f"{stem}_com_zmp.png"))
        written.append(plots.plot_forces(log, out / f"{stem}_forces.png"))
        written.append(plots.plot_task_errors(log, out / f"{stem}_task_errors.png"))
        if "walk" in log.meta:
            from dynstack import walk_plots
            written.append(walk_plots.plot_walk_top(log, out / f"{stem}_walk_top.png"))
            written.append(walk_plots.plot_walk_cops(log, out / f"{stem}_walk_cop.png"))
    timing_stem = f"{scenario}_{logs[0].meta['formulation']}" if len(logs) == 1 else scenario
    if logs[0].meta.get("sim") == "mujoco":
        timing_stem += "_mujoco"
    written.append(plots.plot_timings(logs, out / f"{timing_stem}_timings.png",
                                      log_scale=args.log_scale))
    if args.check_torques:
        written.append(plots.plot_torque_check(logs, out / f"{timing_stem}_torque_check.png"))
    return written


def _execute(args, formulations: list[str]) -> int:
    from dynstack.summary import format_table, summarize
    if getattr(args, "sim", "rigid") == "mujoco" and args.check_torques:
        raise ValueError("--check-torques checks the rigid simulation; "
                         "it cannot go with --sim mujoco")
    push = _push(args)
    scenarios = _build(args, formulations)
    logs = _run_all(args, scenarios, push)
    written = _write(args, logs)
    print(format_table([summarize(log) for log in logs]))
    if getattr(args, "sim", "rigid") == "mujoco":
        from dynstack.sim.mujoco import format_mujoco_summary
        print(format_mujoco_summary(logs))
    if push is not None:
        for scenario, log in zip(scenarios, logs):
            print(_push_summary(scenario, log, push))
    for log in logs:
        if "walk" in log.meta:
            from dynstack.walking.targets import format_walk_targets, walk_targets
            print(format_walk_targets(walk_targets(log), f"walk targets ({log.meta['formulation']}"
                                      f", {log.meta.get('sim', 'rigid')})"))
    if not args.no_report:
        from dynstack.report import write_report
        written.append(write_report(args.out, robot=scenarios[0].robot))
    print(f"\nwrote {len(written)} files to {Path(args.out).resolve()}:")
    for path in written:
        print(f"  {path}")
    return 0


def main(argv=None) -> int:
    try:
        args = build_parser().parse_args(argv)
        if args.command == "bench":
            from dynstack.bench import main as bench_main
            progress = BenchProgress(show_progress(args.quiet))
            try:
                bench_main(quick=args.quick, json_path=args.json, docs=args.docs,
                           create_tsid_venv=not args.no_tsid_venv, log=progress)
            finally:
                progress.close()
            return 0
        if args.command == "sweep":
            from dynstack.sweep.command import run_sweep_command
            return run_sweep_command(args, show_progress(args.quiet))
        if args.command == "report":
            from dynstack.report import write_report
            print(write_report(args.run_dir, replays=not args.no_replay))
            return 0
        if args.command == "run":
            formulations = [args.formulation]
        elif args.command == "compare":
            formulations = args.formulations
        else:
            args.scenario = "waist"
            formulations = list(FORMULATIONS)
        return _execute(args, formulations)
    except (UsageError, ValueError) as error:
        message = " ".join(str(error).split())
        print(f"dynstack: error: {message}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("dynstack: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
