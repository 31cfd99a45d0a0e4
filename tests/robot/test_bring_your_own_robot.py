"""The "bring your own robot" example of docs/robots.md, run as written: Alexander (not in
the catalogue) loaded by path stands and moves its COM with RED in the rigid simulation;
Talos loaded by the path of its URDF, its soles measured on its meshes, reaches."""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

import numpy as np
import pinocchio as pin

from dynstack import load_robot
from dynstack.robot import robots_folder

DOC = Path(__file__).resolve().parents[2] / "docs" / "robots.md"


def _blocks(language):
    text = DOC.read_text(encoding="utf-8")
    section = text[text.index("## Bring your own robot"):]
    return re.findall(rf"```{language}\n(.*?)```", section, flags=re.DOTALL)


def _run(blocks, namespace):
    namespace.setdefault("__name__", "robots_example")
    for block in blocks:
        exec(compile(block, str(DOC), "exec"), namespace)
    return namespace


def _sole_corners(robot, q, surface):
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    placement = data.oMf[robot.model.getFrameId(surface.frame)]
    return surface.points @ placement.rotation.T + placement.translation


def test_the_example_is_short():
    load, stack, run, _ = _blocks("python")
    lines = [line for block in (load, stack, run) for line in block.splitlines() if line.strip()]
    assert len(lines) < 20


def test_alexander_stands_and_moves_its_com_with_red():
    load, stack, run, _ = _blocks("python")
    namespace = _run([load, stack], {})
    robot, controller = namespace["robot"], namespace["controller"]
    assert robot.name == "Alexander" and robot.source["robot"].endswith(".urdf")
    com_start = robot.com.copy()
    target = com_start + [0.0, 0.03, -0.02]
    soles = {name: _sole_corners(robot, robot.q_ref, robot.surfaces[name])
             for name in ("left_sole", "right_sole")}
    namespace = _run([run], namespace)
    q, command = namespace["q"], namespace["command"]
    assert command.ok and np.isfinite(q).all()
    assert controller.formulation.name == "red"
    robot.update(q, np.zeros(robot.nv))
    np.testing.assert_allclose(robot.com, target, atol=3e-3)
    for name, start in soles.items():  # the feet stayed where they stood
        np.testing.assert_allclose(_sole_corners(robot, q, robot.surfaces[name]), start,
                                   atol=1e-6)


def test_talos_by_the_path_of_its_urdf_reaches():
    load, stack, run, reach = _blocks("python")
    folder = robots_folder() / "talos_data"
    robot = load_robot(folder / "robots/talos_reduced.urdf", srdf=folder / "srdf/talos.srdf",
                       q_ref="half_sitting",
                       frames={"left_foot": "left_sole_link", "right_foot": "right_sole_link",
                               "right_hand": "gripper_right_base_link"})
    # measured on ankle_X_collision.stl, whose footprint spans x in [-0.116, 0.105] and
    # y in [-0.067, 0.067]: its lowest centimetre, a little shorter where the toe rises
    sole = robot.surfaces["left_sole"].points
    assert 0.095 < sole[:, 0].max() <= 0.105 and -0.116 <= sole[:, 0].min() < -0.105
    np.testing.assert_allclose([sole[:, 1].min(), sole[:, 1].max()], [-0.0672, 0.0672], atol=1e-4)
    namespace = _run([load.split("folder =")[0], stack, reach, run], {"robot": robot})
    q, target = namespace["q"], namespace["target"]
    robot.update(q, np.zeros(robot.nv))
    np.testing.assert_allclose(robot.placement("gripper_right_base_link").translation,
                               target.translation, atol=1e-2)


def test_the_toml_example_holds_valid_keys():
    (toml,) = re.findall(r"```toml\n(.*?)```", DOC.read_text(encoding="utf-8"), flags=re.DOTALL)
    description = tomllib.loads(toml)
    folder = robots_folder() / "alexander_description"
    urdf = folder / description.pop("urdf")
    description["srdf"] = folder / description["srdf"]
    robot = load_robot(urdf, **description)
    assert set(robot.surfaces) == {"left_sole", "right_sole", "pelvis_front"}
