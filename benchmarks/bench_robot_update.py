"""Benchmark of Robot.update on talos with six frames in use (a script, not a test).

Prints the median and 90th percentile over many calls at random states of
``Robot.update`` alone (frame quantities are computed lazily, at their first read), of
``Robot.update`` followed by the reads of the four quantities of the six frames (what an
eager update computed), and of a reference update built on ``pinocchio.computeAllTerms``
(plus the frame placements, the classical accelerations it does not compute, and the COM
drift) on its own ``Data``, which yields the same quantities.

    python benchmarks/bench_robot_update.py [--calls 2000]
"""

import os

for _variable in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS",
                  "NUMBA_NUM_THREADS"):
    os.environ.setdefault(_variable, "1")

import argparse  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402
import pinocchio as pin  # noqa: E402

from dynstack.robot import load_robot  # noqa: E402

ROLES = ("left_foot", "right_foot", "left_hand", "right_hand", "waist", "head")
LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def random_states(robot, count, rng):
    """``count`` random (q, v) pairs around q_ref."""
    states = []
    for _ in range(count):
        q = pin.integrate(robot.model, robot.q_ref, 0.3 * rng.normal(size=robot.nv))
        states.append((q, rng.normal(size=robot.nv)))
    return states


def compute_all_terms_update(robot, data, q, v):
    """The same quantities as Robot.update, from computeAllTerms on ``data`` (the reference)."""
    model = robot.model
    zero = np.zeros(robot.nv)
    pin.computeAllTerms(model, data, q, v)
    inertia = np.triu(data.M) + np.triu(data.M, 1).T
    bias = data.nle.copy()
    pin.forwardKinematics(model, data, q, v, zero)  # accelerations at q̈ = 0 for the drifts
    pin.centerOfMass(model, data, pin.KinematicLevel.ACCELERATION, False)
    frames = []
    for frame in robot.registered_frames:
        frame_id = model.getFrameId(frame)
        frames.append((pin.SE3(pin.updateFramePlacement(model, data, frame_id)),
                       pin.getFrameJacobian(model, data, frame_id, LWA),
                       pin.getFrameVelocity(model, data, frame_id, LWA).vector.copy(),
                       pin.getFrameClassicalAcceleration(model, data, frame_id, LWA).vector.copy()))
    return inertia, bias, data.Jcom.copy(), data.acom[0].copy(), frames


def time_calls(function, states, warmup=200):
    """Per-call wall times in µs (after ``warmup`` untimed calls)."""
    for q, v in states[:warmup]:
        function(q, v)
    times = np.empty(len(states))
    for index, (q, v) in enumerate(states):
        start = time.perf_counter()
        function(q, v)
        times[index] = time.perf_counter() - start
    return times * 1e6


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=2000)
    arguments = parser.parse_args()
    print("threads:", ", ".join(f"{name}={os.environ[name]}" for name in
                                ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS",
                                 "NUMBA_NUM_THREADS")))
    robot = load_robot("talos")
    for role in ROLES:
        robot.register_frame(robot.frames[role])
    print(f"robot: talos nq={robot.nq} nv={robot.nv}, frames in use: "
          f"{', '.join(robot.registered_frames)}")
    states = random_states(robot, arguments.calls, np.random.default_rng(0))
    frames = robot.registered_frames

    def update_and_read_frames(q, v):
        robot.update(q, v)
        for frame in frames:
            robot.placement(frame)
            robot.jacobian(frame)
            robot.velocity(frame)
            robot.drift(frame)

    reference_data = robot.model.createData()
    results = {
        "Robot.update": time_calls(robot.update, states),
        "Robot.update + frame reads": time_calls(update_and_read_frames, states),
        "computeAllTerms reference": time_calls(
            lambda q, v: compute_all_terms_update(robot, reference_data, q, v), states),
    }
    for label, times in results.items():
        print(f"{label:>28}: median {np.median(times):6.1f} µs, "
              f"p90 {np.percentile(times, 90):6.1f} µs over {len(times)} calls")
    reference = np.median(results["computeAllTerms reference"])
    for label in ("Robot.update", "Robot.update + frame reads"):
        print(f"{'ratio ' + label + ' / reference':>44}: "
              f"{np.median(results[label]) / reference:.2f}")


if __name__ == "__main__":
    main()
