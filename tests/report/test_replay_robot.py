"""The replay builds from the Robot that ran (or the one its log's ``robot_source``
describes), with that robot's own meshes: romeo's .dae files (its model with 24 locked
hand joints), g1's .stl files; a log it cannot draw is refused with a clear error."""

import base64
import re

import numpy as np
import pytest
import umsgpack

from dynstack.log import Log
from dynstack.replay import build_replay
from dynstack.robot import load_robot
from dynstack.sim.visuals import visual_model


def _log(robot, source, rows=3):
    log = Log({"robot": robot.name, "robot_source": source, "scenario": "still"})
    for k in range(rows):
        log.append(t=0.04 * k, q=robot.q_ref, com=robot.com)
    return log.finish()


def _payload(data):
    """A mesh file's content as meshcat packs it (bytes in a msgpack extension, or text)."""
    return data.data if isinstance(data, umsgpack.Ext) else data


def _mesh_payloads(vis) -> list:
    """The mesh data of every object of the page (mesh-file geometries and objects)."""
    page = vis.static_html()
    block = page.split("var commands = [", 1)[1].split("];", 1)[0]
    out = []
    for text in re.findall(r'"([A-Za-z0-9+/=]+)"', block):
        command = umsgpack.unpackb(base64.b64decode(text))
        if command.get("type") != "set_object":
            continue
        obj = command["object"]
        out += [_payload(g["data"]) for g in obj.get("geometries", [])
                if g.get("type") == "_meshfile_geometry"]
        if obj.get("object", {}).get("type") == "_meshfile_object":
            out.append(_payload(obj["object"]["data"]))
    return out


@pytest.mark.parametrize("name, extension", [("romeo", ".dae"), ("g1", ".stl")])
def test_replay_from_the_source_embeds_the_robots_meshes(name, extension):
    robot = load_robot(name)
    vis = build_replay(_log(robot, {"robot": name}))
    payloads = _mesh_payloads(vis)
    files = {obj.meshPath for obj in visual_model(robot).geometryObjects
             if obj.meshPath.lower().endswith(extension)}
    assert len(files) >= 10
    for file in files:
        mode = "r" if extension == ".dae" else "rb"
        with open(file, mode) as handle:
            assert handle.read() in payloads, file


def test_replay_refuses_what_it_cannot_draw():
    robot = load_robot("g1")
    with pytest.raises(ValueError, match="robot_source"):
        build_replay(_log(robot, None))
    log = _log(robot, None)
    log.meta["robot"] = "talos"
    with pytest.raises(ValueError, match="'talos'.*'g1'"):
        build_replay(log, robot=robot)
    short = Log({"robot": "g1"})
    short.append(t=0.0, q=np.zeros(robot.nq - 1), com=np.zeros(3))
    with pytest.raises(ValueError, match="columns"):
        build_replay(short.finish(), robot=robot)
