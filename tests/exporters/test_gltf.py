"""glTF export: the Khronos validator passes every kind of export, and the file read back (pygltflib, an independent
reader) holds the recording: its duration, frame times, and joint transforms that reproduce the simulated midline."""

import numpy as np
import pytest
from gltf_helpers import fake_tank, many_fish, validate

pygltflib = pytest.importorskip("pygltflib", reason="pygltflib not installed: pip install -e '.[gltf]'")

from fishmotion import MOTION_NAMES, simulate_motion  # noqa: E402
from fishmotion.exporters import exporter_for  # noqa: E402
from fishmotion.exporters.gltf import GlbWriter, matrix_to_quaternion  # noqa: E402
from fishmotion.skeleton import yaw_matrix  # noqa: E402

_COUNT = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT4": 16}
_DTYPE = {5126: np.float32, 5121: np.uint8, 5123: np.uint16, 5125: np.uint32}


def read(path):
    g = pygltflib.GLTF2().load(str(path))
    blob = g.binary_blob()

    def accessor(i):
        a = g.accessors[i]
        v = g.bufferViews[a.bufferView]
        n = _COUNT[a.type]
        start = (v.byteOffset or 0) + (a.byteOffset or 0)
        return np.frombuffer(blob, _DTYPE[a.componentType], a.count * n, start).reshape(a.count, n)

    return g, accessor


def channels(g):
    """{(node name, path): sampler} of the file's one animation."""
    anim = g.animations[0]
    return {(g.nodes[c.target.node].name, c.target.path): anim.samplers[c.sampler] for c in anim.channels}


def quat_matrix(q):
    x, y, z, w = np.moveaxis(np.asarray(q, float), -1, 0)
    return np.stack([np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
                     np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
                     np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1)], -2)


@pytest.fixture(scope="module")
def glide(tmp_path_factory):
    path = tmp_path_factory.mktemp("glb") / "glide.glb"
    rec = simulate_motion("glide", seconds=10.0, fps=30.0)
    writer = exporter_for(path)
    writer.open(rec.info)
    for frame in rec.frames:
        writer.write(frame)
    writer.close()
    return path, rec


def test_single_motion_passes_the_validator(glide):
    path, _ = glide
    (issues,) = validate(path)
    assert (issues["numErrors"], issues["numWarnings"]) == (0, 0), issues["messages"]


def test_single_fish_ten_seconds_is_compact(glide):
    path, _ = glide
    assert path.stat().st_size < 200_000  # the issue's budget for 10 s at 30 fps of one fish


def test_animation_spans_the_recording(glide):
    path, rec = glide
    g, acc = read(path)
    assert len(g.animations) == 1
    times = acc(g.animations[0].samplers[0].input)[:, 0]
    assert len(times) == len(rec.frames) == 301
    np.testing.assert_allclose(times[-1], 10.0, atol=1e-5)
    np.testing.assert_allclose(np.diff(times), 1 / 30, atol=1e-5)
    assert g.skins[0].joints == list(range(18))
    assert len(g.meshes) == 1


def test_tail_swings_and_fins_are_not_animated(glide):
    """Glide: the tail beats when the glide ends (a normal wave); the fins never spread, so they get no channel."""
    path, _ = glide
    g, acc = read(path)
    ch = channels(g)
    q = acc(ch[("fish000_spine15", "rotation")].output)
    angle = 2 * np.arctan2(q[:, 1], q[:, 3])
    assert np.ptp(angle) > np.radians(5)
    np.testing.assert_allclose(q[:, [0, 2]], 0.0, atol=1e-7)  # a rotation about the joint's up axis only
    assert ("fish000_fin_l", "rotation") not in ch and ("fish000_fin_r", "rotation") not in ch
    assert ("fish000_root", "translation") in ch


def midline_from_file(path, k):
    """Centerline joints (len(k), 15, 3) of fish 0 at frames ``k``, by forward kinematics over the file's nodes."""
    g, acc = read(path)
    ch = channels(g)
    nodes = {n.name: n for n in g.nodes}

    def value(name, path, default):
        sampler = ch.get((name, path))
        return acc(sampler.output)[k].astype(float) if sampler else np.broadcast_to(default, (len(k), len(default)))

    pos = value("fish000_root", "translation", nodes["fish000_root"].translation)
    rot = quat_matrix(value("fish000_root", "rotation", nodes["fish000_root"].rotation))
    out = []
    for j in range(1, 16):
        name = f"fish000_spine{j:02d}"
        pos = pos + np.einsum("kij,j->ki", rot, nodes[name].translation)
        rot = rot @ quat_matrix(value(name, "rotation", nodes[name].rotation))
        out.append(pos)
    return np.stack(out, axis=1)


def test_joint_transforms_reproduce_the_simulated_midline(glide):
    """Forward kinematics over the file's node hierarchy puts every joint on the recorded centerline points."""
    path, rec = glide
    k = np.array([0, 150, 300])
    np.testing.assert_allclose(midline_from_file(path, k), rec.stack("points")[k, 0, 1:16], atol=2e-6)


@pytest.fixture(scope="module")
def every_motion(tmp_path_factory):
    folder = tmp_path_factory.mktemp("motions")
    out = {}
    for name in MOTION_NAMES:
        rec = simulate_motion(name, seconds=2.5, fps=24.0)
        path = folder / f"{name}.glb"
        writer = GlbWriter(path)
        writer.open(rec.info)
        for frame in rec.frames:
            writer.write(frame)
        writer.close()
        out[name] = (path, rec)
    return out


def test_every_motion_passes_the_validator(every_motion):
    names = list(every_motion)
    for name, issues in zip(names, validate(*[every_motion[n][0] for n in names]), strict=True):
        assert (name, issues["numErrors"], issues["numWarnings"]) == (name, 0, 0), issues["messages"]


@pytest.mark.parametrize("name", MOTION_NAMES)
def test_every_motion_reproduces_its_midline(every_motion, name):
    """Turns, pitch changes and fin spreads included: the file's skeleton is where the simulation put the fish."""
    path, rec = every_motion[name]
    k = np.arange(0, len(rec.frames), 6)
    np.testing.assert_allclose(midline_from_file(path, k), rec.stack("points")[k, 0, 1:16], atol=3e-6)


def test_quaternions_match_matrices():
    rng = np.random.default_rng(0)
    a = rng.normal(size=(200, 3, 3))
    q_ref, _ = np.linalg.qr(a)
    q_ref *= np.sign(np.linalg.det(q_ref))[:, None, None]  # proper rotations
    m = np.concatenate([q_ref, yaw_matrix(np.array([0.0, np.pi, -np.pi / 2]))])
    np.testing.assert_allclose(quat_matrix(matrix_to_quaternion(m)), m, atol=1e-12)


def test_many_fish_of_two_species_share_meshes(tmp_path):
    sim, rec, seconds, fps = many_fish(4)
    path = tmp_path / "school.glb"
    sim.run(seconds, fps, [rec, GlbWriter(path)])
    (issues,) = validate(path)
    assert (issues["numErrors"], issues["numWarnings"]) == (0, 0), issues["messages"]
    g, acc = read(path)
    assert len(g.meshes) == 2 and len(g.skins) == 4
    skinned = [n for n in g.nodes if n.skin is not None]
    assert [n.mesh for n in skinned] == [0, 1, 0, 1]
    # each fish's root follows its own head tip (as posed: it swings about the path, Eq. 1)
    ch = channels(g)
    for f in range(4):
        np.testing.assert_allclose(acc(ch[(f"fish{f:03d}_root", "translation")].output),
                                   rec.stack("points")[:, f, 0], atol=1e-6)


def test_tank_and_obstacles_pass_the_validator(tmp_path):
    sim, rec, seconds, fps = many_fish(2, scene=fake_tank(), seconds=0.5)
    path = tmp_path / "tank.glb"
    sim.run(seconds, fps, [rec, GlbWriter(path)])
    (issues,) = validate(path)
    assert (issues["numErrors"], issues["numWarnings"]) == (0, 0), issues["messages"]
    g, acc = read(path)
    names = {n.name for n in g.nodes}
    assert {"tank", "seabed", "obstacle00", "obstacle01", "obstacle02"} <= names
    tank = next(n for n in g.nodes if n.name == "tank")
    p = acc(g.meshes[tank.mesh].primitives[0].attributes.POSITION)
    np.testing.assert_allclose(p.min(axis=0), 0.0, atol=1e-7)
    np.testing.assert_allclose(p.max(axis=0), [2.0, 1.0, 1.5], rtol=1e-6)


def test_abort_leaves_no_file(tmp_path):
    rec = simulate_motion("cruise", seconds=0.2, fps=10)
    path = tmp_path / "x.glb"
    writer = GlbWriter(path)
    writer.open(rec.info)
    writer.write(rec.frames[0])
    writer.abort()
    assert list(tmp_path.iterdir()) == []


def test_shipped_tank_passes_the_validator(tmp_path):
    """The paper's tank (Fig. 13: walls, mounded sea bed, 11 obstacles) with a few of its fish."""
    from fishmotion.tank import load_scenario, tank_simulation

    scenario = load_scenario("paper-fig13", fish=6, seconds=0.5)
    path = tmp_path / "tank.glb"
    tank_simulation(scenario).run(0.5, 30.0, [GlbWriter(path)])
    (issues,) = validate(path)
    assert (issues["numErrors"], issues["numWarnings"]) == (0, 0), issues["messages"]
    g, _ = read(path)
    world = scenario.world
    assert sum(n.name.startswith("obstacle") for n in g.nodes) == len(world.obstacles) == 11
    assert len(g.skins) == 6


def test_a_file_that_cannot_be_assembled_or_held_is_refused_before_the_run(tmp_path, monkeypatch, capsys):
    """A .glb past the 4 GiB its header can count (every fish animated, as swimming fish are) and a .glb or USD
    stage that cannot be assembled in the memory available are refused in one line before the run (large-100k
    for 10 s to .glb made 9 GB of frames and failed with a struct.error; large-10k for 100 s to .usdc was killed
    for memory); one that fits is not; a document past 4 GiB at the end is one line too."""
    import fishmotion.exporters as exporters
    from fishmotion.cli import main
    from fishmotion.errors import FishmotionError
    from fishmotion.exporters import check_disk_room, exporter_for
    from fishmotion.exporters.gltf import GLB_MOST_BYTES, GlbWriter, _Glb

    out = tmp_path / "tank.glb"
    with pytest.raises(FishmotionError, match=r"100000 fish × 301 frames, swimming, take at least 8.27 GB, past "
                                              r"the 4,294,967,295 bytes a .glb file can hold; use fewer fish, "
                                              r"fewer frames, fewer seconds or .parquet"):
        check_disk_room(exporter_for(out), out, 100_000, 301)
    check_disk_room(exporter_for(out), out, 100, 301)  # 100 fish: 8.3 MB
    check_disk_room(exporter_for(out), out, 1, 15_000_001)  # one cruising fish: 4.02 GB (its fins still), fits
    with pytest.raises(FishmotionError, match=r"1 fish × 16000001 frames, swimming, take at least 4.35 GB, past the "
                                              r"4,294,967,295 bytes a .glb file can hold; use fewer frames"):
        check_disk_room(exporter_for(out), out, 1, 16_000_001)  # (no --fish: a motion has one fish)
    monkeypatch.setattr(exporters, "available_memory", lambda: 10**8)  # 100 MB
    with pytest.raises(FishmotionError, match=r"a .glb file is assembled in memory at the end of the run, and 1000 "
                                              r"fish × 301 frames take at least 157 MB of it, where 100 MB is"):
        check_disk_room(exporter_for(out), out, 1000, 301)
    assert GlbWriter.least_memory(1000, 301) == 520 * 1000 * 301
    assert main(["tank", "large-10k", "--fish", "1000", "--seconds", "10", "--out", str(out)]) == 2
    assert "is assembled in memory" in capsys.readouterr().err and list(tmp_path.iterdir()) == []
    import fishmotion.exporters.gltf as gltf

    assert GLB_MOST_BYTES == 2**32 - 1
    monkeypatch.setattr(gltf, "GLB_MOST_BYTES", 1000)  # (not 4 GiB of zeros)
    big = _Glb()
    big.bin = bytearray(2000)
    with pytest.raises(FishmotionError, match="GB, past the 1,000 bytes a .glb's header can count"):
        big.chunks()
