"""USD export: the file read back by usd-core (Usd.Stage.Open, UsdSkel's own skinning) holds the recording: an
18-joint skeleton per fish, an animation over the recording's frames at its fps, joint transforms that reproduce the
simulated midline, a skinned mesh whose tail follows the recorded tail tip; and USD's validators report no error."""

import re

import numpy as np
import pytest
from gltf_helpers import many_fish

pxr = pytest.importorskip("pxr", reason="usd-core not installed: pip install -e '.[usd]'")

from pxr import Sdf, Tf, Usd, UsdGeom, UsdSkel  # noqa: E402

from fishmotion import FishmotionError, get_species, simulate_motion  # noqa: E402
from fishmotion.cli import main  # noqa: E402
from fishmotion.exporters import exporter_for  # noqa: E402
from fishmotion.exporters import usd as usd_module  # noqa: E402
from fishmotion.exporters.usd import UsdWriter, joint_paths  # noqa: E402
from fishmotion.mesh import fish_mesh, inverse_bind_matrices  # noqa: E402

SECONDS, FPS = 4.0, 30.0


def write(rec, path):
    writer = exporter_for(path)
    writer.open(rec.info)
    for frame in rec.frames:
        writer.write(frame)
    writer.close()
    return path


@pytest.fixture(scope="module")
def cturn(tmp_path_factory):
    """A C-turn (the body bends hard) as text and as binary crate."""
    folder = tmp_path_factory.mktemp("usd")
    rec = simulate_motion("c-turn", seconds=SECONDS, fps=FPS)
    return rec, write(rec, folder / "cturn.usda"), write(rec, folder / "cturn.usdc")


def errors(path) -> list[str]:
    """What USD's validators (usdchecker's checks) report as errors for the file."""
    stage = Usd.Stage.Open(str(path))
    try:
        from pxr import UsdValidation
    except ImportError:  # usd-core before 25: the older compliance checker
        from pxr import UsdUtils

        checker = UsdUtils.ComplianceChecker()
        checker.CheckCompliance(str(path))
        return list(checker.GetErrors()) + list(checker.GetFailedChecks())
    context = UsdValidation.ValidationContext(UsdValidation.ValidationRegistry().GetOrLoadAllValidators())
    return [e.GetErrorAsString() for e in context.Validate(stage)
            if e.GetType() == UsdValidation.ValidationErrorType.Error]


def skinned(stage, fish: int, time: float):
    """(V, 3) the fish's body points skinned by UsdSkel at ``time``, and its rest points."""
    root = UsdSkel.Root(stage.GetPrimAtPath(f"/World/fish{fish:03d}"))
    cache = UsdSkel.Cache()
    assert cache.Populate(root, Usd.PrimDefaultPredicate)
    (binding,) = cache.ComputeSkelBindings(root, Usd.PrimDefaultPredicate)
    xforms = cache.GetSkelQuery(binding.GetSkeleton()).ComputeSkinningTransforms(time)
    (query,) = binding.GetSkinningTargets()
    rest = UsdGeom.Mesh(query.GetPrim()).GetPointsAttr().Get(time)
    points = UsdGeom.Mesh(query.GetPrim()).GetPointsAttr().Get(time)
    assert query.ComputeSkinnedPoints(xforms, points, time)
    return np.array(points, float), np.array(rest, float)


def tail_region_error(stage, rec, fish: int, k: int, species) -> float:
    """Distance (m) between where UsdSkel puts the mesh's tail-tip region at frame ``k`` and where the recording's
    tail tip and caudal segment put it (the region's rest offset from the tip, carried by the caudal segment)."""
    pts, rest = skinned(stage, fish, float(k))
    tip_rest = np.array([-species.length_m, 0.0, 0.0])
    near = np.argsort(np.linalg.norm(rest - tip_rest, axis=1))[:20]  # the region: the 20 vertices nearest the tip
    frame = rec.frames[k]
    p15, p16 = frame.points[fish, 15], frame.points[fish, 16]
    x = (p15 - p16) / np.linalg.norm(p15 - p16)  # the caudal segment's X_c, toward the head
    y = frame.rotation[fish, :, 1]  # joints turn about the body's up axis only
    expected = p16 + np.stack([x, y, np.cross(x, y)], axis=1) @ (rest[near].mean(axis=0) - tip_rest)
    return float(np.linalg.norm(pts[near].mean(axis=0) - expected))


@pytest.mark.parametrize("which", [1, 2], ids=["usda", "usdc"])
def test_validators_report_no_errors(cturn, which):
    assert errors(cturn[which]) == []


def test_stage_metadata_and_time_range(cturn):
    rec, path, _ = cturn
    stage = Usd.Stage.Open(str(path))
    assert UsdGeom.GetStageMetersPerUnit(stage) == 1.0
    assert UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.y
    assert stage.GetTimeCodesPerSecond() == FPS == stage.GetFramesPerSecond()
    assert stage.GetEndTimeCode() - stage.GetStartTimeCode() == SECONDS * FPS == len(rec.frames) - 1
    anim = UsdSkel.Animation(stage.GetPrimAtPath("/World/fish000/animation"))
    samples = anim.GetRotationsAttr().GetTimeSamples()
    assert samples == list(range(len(rec.frames)))


def test_skeleton_has_18_joints_in_hierarchy_order(cturn):
    rec, path, _ = cturn
    stage = Usd.Stage.Open(str(path))
    skel = UsdSkel.Skeleton(stage.GetPrimAtPath("/World/fish000/skeleton"))
    trout = get_species("rainbow-trout")
    joints = list(skel.GetJointsAttr().Get())
    assert len(joints) == 18 and joints == joint_paths(trout.pectoral_joint)
    topology = UsdSkel.Topology(joints)
    assert topology.Validate()[0]
    assert list(topology.GetParentIndices())[:3] == [-1, 0, 1]
    # bind transforms: the inverses of the mesh's inverse bind matrices (USD stores the transpose, row vectors)
    bind = np.array(skel.GetBindTransformsAttr().Get())
    np.testing.assert_allclose(np.linalg.inv(bind.transpose(0, 2, 1)), inverse_bind_matrices(trout), atol=1e-6)
    anim_rel = UsdSkel.BindingAPI(skel.GetPrim()).GetAnimationSourceRel().GetTargets()
    assert [str(p) for p in anim_rel] == ["/World/fish000/animation"]


def test_tail_joint_rotation_varies(cturn):
    _, path, _ = cturn
    stage = Usd.Stage.Open(str(path))
    rot = UsdSkel.Animation(stage.GetPrimAtPath("/World/fish000/animation")).GetRotationsAttr()
    q = np.array([[r.GetReal(), *r.GetImaginary()] for r in (rot.Get(t)[15] for t in rot.GetTimeSamples())])
    np.testing.assert_allclose(q[:, [1, 3]], 0.0, atol=1e-6)  # a turn about the joint's up axis only
    angle = 2 * np.arctan2(q[:, 2], q[:, 0])
    assert np.ptp(angle) > np.radians(10)


@pytest.mark.parametrize("which", [1, 2], ids=["usda", "usdc"])
def test_joint_world_transforms_reproduce_the_midline(cturn, which):
    """UsdSkel's own forward kinematics over the file puts every centerline joint on the recorded points."""
    rec, *paths = cturn
    stage = Usd.Stage.Open(str(paths[which - 1]))
    cache = UsdSkel.Cache()
    query = cache.GetSkelQuery(UsdSkel.Skeleton(stage.GetPrimAtPath("/World/fish000/skeleton")))
    for k in (0, 30, 60, len(rec.frames) - 1):
        world = np.array(query.ComputeJointWorldTransforms(UsdGeom.XformCache(k)))
        np.testing.assert_allclose(world[:16, 3, :3], rec.frames[k].points[0, :16], atol=1e-5)


def test_skinned_tail_follows_the_recorded_tail_tip(cturn):
    rec, path, _ = cturn
    stage = Usd.Stage.Open(str(path))
    trout = get_species("rainbow-trout")
    # frames before, in and after the turn's bend
    worst = max(tail_region_error(stage, rec, 0, k, trout) for k in (0, 12, 24, 45, 90))
    assert worst < 0.002


def test_mesh_primvars(cturn):
    _, path, _ = cturn
    stage = Usd.Stage.Open(str(path))
    body = stage.GetPrimAtPath("/World/fish000/body")
    mesh = fish_mesh(get_species("rainbow-trout"))
    binding = UsdSkel.BindingAPI(body)
    assert body.HasAPI(UsdSkel.BindingAPI)
    idx, w = binding.GetJointIndicesPrimvar(), binding.GetJointWeightsPrimvar()
    assert idx.GetElementSize() == w.GetElementSize() == 4
    np.testing.assert_array_equal(np.array(idx.Get()).reshape(-1, 4), mesh.joints)
    np.testing.assert_allclose(np.array(w.Get()).reshape(-1, 4).sum(axis=1), 1.0, atol=1e-6)
    assert np.array(binding.GetGeomBindTransformAttr().Get()).tolist() == np.eye(4).tolist()
    geom = UsdGeom.Mesh(body)
    assert len(geom.GetNormalsAttr().Get()) == len(mesh.positions)
    colour = UsdGeom.PrimvarsAPI(body).GetPrimvar("displayColor")
    assert colour.GetInterpolation() == UsdGeom.Tokens.vertex
    np.testing.assert_allclose(np.array(colour.Get()), mesh.colors[:, :3], atol=1e-6)


def test_many_fish_of_two_species_share_meshes(tmp_path):
    sim, rec, seconds, fps = many_fish(4)
    path = tmp_path / "school.usdc"
    sim.run(seconds, fps, [rec, UsdWriter(path)])
    assert errors(path) == []
    stage = Usd.Stage.Open(str(path))
    # one mesh per species in the file's own layer; every fish's body references it
    layer = stage.GetRootLayer()
    assert [p.name for p in layer.GetPrimAtPath("/_species").nameChildren] == ["rainbow_trout", "goldfish"]
    assert sum(p.IsA(UsdSkel.Root) for p in stage.Traverse()) == 4
    for f, name in enumerate(["rainbow-trout", "goldfish"] * 2):
        assert tail_region_error(stage, rec, f, len(rec.frames) - 1, get_species(name)) < 0.002


def test_missing_usd_core_says_what_to_install(tmp_path, monkeypatch):
    monkeypatch.setattr(usd_module, "Usd", None)
    with pytest.raises(FishmotionError, match=r"pip install 'fishmotion\[usd\]'"):
        exporter_for(tmp_path / "x.usda")


def test_abort_and_empty_recordings_leave_no_file(tmp_path):
    rec = simulate_motion("cruise", seconds=0.2, fps=10)
    writer = UsdWriter(tmp_path / "x.usda")
    writer.open(rec.info)
    writer.write(rec.frames[0])
    writer.abort()
    writer = UsdWriter(tmp_path / "y.usda")
    writer.open(rec.info)
    with pytest.raises(FishmotionError, match="no frames"):
        writer.close()
    assert list(tmp_path.iterdir()) == []


def test_cli_writes_usda(tmp_path):
    out = tmp_path / "cturn.usda"
    assert main(["motion", "c-turn", "--out", str(out), "--seconds", "2", "--fps", "24"]) == 0
    stage = Usd.Stage.Open(str(out))
    assert stage.GetEndTimeCode() == 48 and stage.GetTimeCodesPerSecond() == 24
    assert set(tmp_path.iterdir()) == {out}  # no temporary file left behind


def tf_error(text: str):
    """A `Tf.Error` posted with ``text``, as usd-core's C++ posts them."""
    try:
        Tf.RaiseRuntimeError(text)
    except Tf.ErrorException as exc:
        return exc.args[0]


@pytest.mark.parametrize("suffix, first, free, reason", [
    (".usda", "Error occurred writing file: No space left on device", 10**9, "no space left on device"),
    (".usdc", "Failed to write bytes", 0, "no space left on device"),  # a vague error, but the disk is full
    # usd-core's own words, whatever prefix Tf gives an error raised from Python (as this test's are)
    (".usd", "Failed to write bytes", 10**9, re.compile(r"usd-core: (.*: )?Failed to write bytes")),
], ids=["usda-quoted-errno", "usdc-vague-full-disk", "usd-vague"])
def test_a_failed_export_fails_the_run_with_one_line_and_leaves_no_file(tmp_path, monkeypatch, capsys, suffix, first,
                                                                        free, reason):
    """Export on a full disk writes part of the file, then raises `Tf.ErrorException` whose text holds every Tf
    error posted (thousands of lines for a .usda): the run ends with one line naming the file, status 2, nothing
    left behind."""
    import shutil

    flood = [tf_error(first)] + [tf_error("Failed to write bytes")] * 5000

    def full(layer, path, *args, **kw):
        with open(path, "wb") as f:
            f.write(b"#usda 1.0\n")
        usage = shutil.disk_usage(tmp_path)  # the disk fills as the file is written
        monkeypatch.setattr(shutil, "disk_usage", lambda folder: usage._replace(free=free))
        raise Tf.ErrorException(*flood)

    monkeypatch.setattr(Sdf.Layer, "Export", full)
    out = tmp_path / f"a{suffix}"
    status = main(["motion", "cruise", "--out", str(out), "--seconds", "1", "--fps", "10"])
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1
    said = lines[0].removeprefix(f"fishmotion: error: cannot write {str(out)!r}: ")
    assert reason.fullmatch(said) if isinstance(reason, re.Pattern) else said == reason, lines[0]
    assert status == 2
    assert list(tmp_path.iterdir()) == []
