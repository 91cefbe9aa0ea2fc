"""Blender reads the .glb: PyPI's bpy (its own virtual environment, .venv-blender, since it pins its own numpy)
imports it with Blender's glTF importer; the armature has the skeleton's bones, the action spans the recording and
the tail bone swings from side to side."""

import json
import os
import re
import shlex
import subprocess
from pathlib import Path

import numpy as np
import pytest
from clients_helpers import ROOT, missing_tool

from fishmotion import get_species, write_motion
from fishmotion.cli import main

BLENDER_PYTHON = Path(os.environ.get("FISHMOTION_BPY_PYTHON", ROOT / ".venv-blender" / "bin" / "python"))


@pytest.fixture(scope="module")
def blender(tmp_path_factory):
    if not BLENDER_PYTHON.exists():
        missing_tool(f"no bpy at {BLENDER_PYTHON}: python -m venv .venv-blender && .venv-blender/bin/pip install "
                     "bpy==5.0.1")
    folder = tmp_path_factory.mktemp("blender")
    glb, report = folder / "burst.glb", folder / "report.json"
    write_motion("burst", glb, seconds=4.0, fps=30.0)
    run = subprocess.run([str(BLENDER_PYTHON), str(Path(__file__).with_name("blender_import.py")), str(glb), "30",
                          str(report)], capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr[-3000:]
    return json.loads(report.read_text())


def test_armature_has_the_skeleton(blender):
    (arm,) = blender["armatures"]
    names = [f"fish000_{n}" for n in ("root", *[f"spine{j:02d}" for j in range(1, 16)], "fin_l", "fin_r")]
    assert sorted(arm["bones"]) == sorted(names)


def test_mesh_is_skinned_to_every_joint_and_coloured(blender):
    (mesh,) = blender["skinned"]
    assert mesh["vertex_groups"] == 18  # one per joint: every node of the skeleton moves some vertices
    assert mesh["colors"] >= 1
    assert mesh["vertices"] > 1000


def test_action_spans_the_recording(blender):
    (arm,) = blender["armatures"]
    start, end = arm["frame_range"]
    assert blender["fps"] == 30
    assert (start, end) == (0.0, 120.0)  # 4 s at 30 fps, Blender's importer keys time 0 at frame 0


def test_tail_bone_swings(blender):
    """Blender is Z up: glTF's (x, y, z) is Blender's (x, −z, y); the burst heads along +X, so the tail's side
    swing is Blender's Y, and it must reach a good part of the tail-beat amplitude (~0.1 L) to both sides."""
    (arm,) = blender["armatures"]
    tail = np.array(arm["tail"])[:, 1]  # bone positions, (frames, 3)
    root = np.array(arm["root"])
    side = tail[:, 1] - root[:, 1]
    length = get_species("rainbow-trout").length_m
    assert side.max() > 0.03 * length and side.min() < -0.03 * length
    # and the fish swims: the root moves forward along +X by roughly cruise speed × time
    assert root[-1, 0] - root[0, 0] > 0.5 * 4.0 * get_species("rainbow-trout").cruise_speed_mps


@pytest.fixture(scope="module")
def blender_turn(tmp_path_factory):
    if not BLENDER_PYTHON.exists():
        missing_tool(f"no bpy at {BLENDER_PYTHON}")
    folder = tmp_path_factory.mktemp("blender-turn")
    glb, report = folder / "cturn.glb", folder / "report.json"
    write_motion("c-turn", glb, seconds=2.0, fps=30.0, angle=90.0, side=1.0)
    run = subprocess.run([str(BLENDER_PYTHON), str(Path(__file__).with_name("blender_import.py")), str(glb), "30",
                          str(report)], capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr[-3000:]
    return json.loads(report.read_text())


def test_fish_faces_forward_and_turns_the_right_way(blender, blender_turn):
    """Not mirrored, not backward: swimming +X the tail bone trails the head; a 90° left C-turn ends heading
    toward glTF −Z, which is Blender's +Y (counter-clockwise seen from above in both)."""
    (arm,) = blender["armatures"]
    tail = np.array(arm["tail"])[:, 1]
    root = np.array(arm["root"])
    assert np.all(tail[:, 0] < root[:, 0] - 0.5 * get_species("rainbow-trout").length_m)
    (turn,) = blender_turn["armatures"]
    head = np.array(turn["root"])
    travel = head[-1] - head[-4]  # the last 0.3 s, cruising on after the turn
    assert travel[1] > 0 and abs(travel[1]) > 5 * abs(travel[0])


def test_the_gltf_guides_blender_snippet_prints_what_it_says(tmp_path, monkeypatch):
    """docs/gltf.md: its shell block's first command writes cturn.glb, and its Blender Python block, pasted into
    Blender's Python, prints what the comment on its print line says."""
    if not BLENDER_PYTHON.exists():
        missing_tool(f"no bpy at {BLENDER_PYTHON}")
    text = (ROOT / "docs" / "gltf.md").read_text()
    shell = re.search(r"^```sh\n(fishmotion motion c-turn --out cturn\.glb[^\n]*)\n", text, flags=re.M).group(1)
    (snippet,) = re.findall(r"^```python\n(.*?)^```", text, flags=re.S | re.M)
    monkeypatch.chdir(tmp_path)
    assert main(shlex.split(shell, comments=True)[1:]) == 0
    run = subprocess.run([str(BLENDER_PYTHON), "-c", snippet], capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr[-3000:]
    said = re.search(r"^print\(.*#\s*(.+)$", snippet, flags=re.M).group(1).strip()  # what its comment says
    assert said == "18 bones, frames 0.0 to 90.0" and said in run.stdout.splitlines()


def test_a_tank_comes_in_as_an_armature_per_fish(tmp_path):
    """Three fish of a tank: three armatures fish000 … fish002 of 18 bones each, each with its own fish's bones
    (with the skeletons at the scene root Blender made one armature of them all, named after the last fish)."""
    if not BLENDER_PYTHON.exists():
        missing_tool(f"no bpy at {BLENDER_PYTHON}")
    glb, report = tmp_path / "tank.glb", tmp_path / "report.json"
    assert main(["tank", "paper-50", "--fish", "3", "--seconds", "0.5", "--out", str(glb)]) == 0
    run = subprocess.run([str(BLENDER_PYTHON), str(Path(__file__).with_name("blender_import.py")), str(glb), "30",
                          str(report)], capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr[-3000:]
    arms = json.loads(report.read_text())["armatures"]
    assert sorted(a["name"] for a in arms) == ["fish000", "fish001", "fish002"]
    for a in arms:
        assert len(a["bones"]) == 18 and all(b.startswith(a["name"] + "_") for b in a["bones"])
