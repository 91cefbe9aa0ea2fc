"""The procedural fish mesh: skin weights, bind pose, agreement with the skeleton's forward kinematics, size."""

import numpy as np
import pytest

from fishmotion.mesh import LEFT_FIN_NODE, N_NODES, RIGHT_FIN_NODE, fish_mesh, inverse_bind_matrices
from fishmotion.skeleton import joint_frames, pose_points, segment_yaw
from fishmotion.species import SpeciesTable, get_species, species_names

SPECIES = species_names()


def skin(mesh, species, yaw, gesture):
    """Linear-blend skinning of the mesh by the skeleton's own forward kinematics (one fish)."""
    table = SpeciesTable.of((species,))
    trans, rots = joint_frames(table, np.zeros(1, int), np.zeros((1, 3)), np.eye(3)[None], yaw[None], gesture[None])
    world = np.tile(np.eye(4), (N_NODES, 1, 1))
    world[:, :3, :3] = rots[0]
    world[:, :3, 3] = trans[0]
    joint = world @ inverse_bind_matrices(species).astype(float)  # (18, 4, 4)
    p = np.c_[mesh.positions.astype(float), np.ones(len(mesh.positions))]
    per = np.einsum("vkij,vj->vki", joint[mesh.joints], p)[..., :3]  # (V, 4, 3)
    return (mesh.weights[..., None] * per).sum(axis=1)


@pytest.mark.parametrize("name", SPECIES)
def test_weights_partition_of_unity_on_at_most_four_nodes(name):
    mesh = fish_mesh(get_species(name))
    assert mesh.joints.shape == mesh.weights.shape == (len(mesh.positions), 4)
    assert mesh.joints.dtype == np.uint16 and mesh.weights.dtype == np.float32
    np.testing.assert_allclose(mesh.weights.sum(axis=1), 1.0, atol=1e-6)
    assert mesh.weights.min() >= 0.0
    assert mesh.joints.max() < N_NODES
    # no node appears twice with weight in one vertex
    live = np.where(mesh.weights > 0, mesh.joints.astype(int), -1 - np.arange(4))
    assert all(len(set(row)) == 4 for row in live)
    assert mesh.indices.max() < len(mesh.positions)
    np.testing.assert_allclose(np.linalg.norm(mesh.normals, axis=1), 1.0, atol=1e-5)


@pytest.mark.parametrize("name", SPECIES)
def test_rest_pose_skinning_reproduces_positions(name):
    sp = get_species(name)
    mesh = fish_mesh(sp)
    out = skin(mesh, sp, np.zeros(16), np.zeros(17))
    np.testing.assert_allclose(out, mesh.positions, atol=1e-6)


@pytest.mark.parametrize("name", SPECIES)
def test_bent_skin_follows_the_spine(name):
    """The tail-tip vertex, skinned by joint_frames, lands on the tail tip that the numba pose kernel computes."""
    sp = get_species(name)
    table = SpeciesTable.of((sp,))
    mesh = fish_mesh(sp)
    phase, intensity = np.array([1.1]), np.array([1.5])
    gesture = np.zeros((1, 17))
    gesture[0, 5] = 0.3
    yaw = segment_yaw(table, np.zeros(1, int), phase, intensity, gesture)[0]
    points = pose_points(table, np.zeros(1, int), np.zeros((1, 3)), np.eye(3)[None], phase, intensity, gesture)[0]
    out = skin(mesh, sp, yaw, gesture[0]) + points[0]  # rooted at the head tip, which swings (Eq. 1)
    tip = np.argmin(mesh.positions[:, 0])  # a caudal lobe tip, level with the tail tip but above or below it
    lobe = np.array([0.0, mesh.positions[tip, 1], 0.0])
    np.testing.assert_allclose(out[tip], points[-1] + lobe, atol=1e-6)
    # the head is rigid: a vertex at the nose moves with the root only
    nose = np.argmax(mesh.positions[:, 0])
    np.testing.assert_allclose(out[nose], points[0], atol=1e-6)
    # and the tail really swung sideways (about 0.1-0.3 L for these bends)
    assert abs(out[tip, 2]) > 0.05 * sp.length_m


@pytest.mark.parametrize("name", SPECIES)
def test_bounding_box_matches_the_species(name):
    sp = get_species(name)
    mesh = fish_mesh(sp)
    lo, hi = mesh.positions.min(axis=0), mesh.positions.max(axis=0)
    L = sp.length_m
    np.testing.assert_allclose([lo[0], hi[0]], [-L, 0.0], atol=1e-6)
    depth, width = 2 * max(sp.half_height) * L, 2 * max(sp.half_width) * L
    # fins add height (dorsal, anal, caudal lobes) and width (pectorals), but not more than 40 % of the length
    assert depth <= hi[1] - lo[1] <= depth + 0.4 * L
    assert width <= hi[2] - lo[2] <= width + 2 * sp.pectoral_length * L
    np.testing.assert_allclose(hi[2], -lo[2], rtol=1e-6)  # left-right symmetric


@pytest.mark.parametrize("name", SPECIES)
def test_pectoral_fins_ride_their_fin_nodes(name):
    mesh = fish_mesh(get_species(name))
    on_left = (mesh.joints == LEFT_FIN_NODE) & (mesh.weights > 0)
    on_right = (mesh.joints == RIGHT_FIN_NODE) & (mesh.weights > 0)
    left, right = on_left.any(axis=1), on_right.any(axis=1)
    assert left.sum() == right.sum() > 0
    np.testing.assert_allclose(mesh.weights[on_left], 1.0)
    assert (mesh.positions[left, 2] < 0).all() and (mesh.positions[right, 2] > 0).all()  # right is +Z at rest


def test_trout_look():
    """Olive back darker than the silver belly; dark spots; colours are linear RGB in [0, 1]."""
    mesh = fish_mesh(get_species("rainbow-trout"))
    c = mesh.colors
    assert c.min() >= 0.0 and c.max() <= 1.0
    lum = c[:, :3] @ np.array([0.2126, 0.7152, 0.0722])
    body = mesh.joints[:, 0] < LEFT_FIN_NODE
    back = body & (mesh.positions[:, 1] > 0.005)
    belly = body & (mesh.positions[:, 1] < -0.005)
    assert lum[back].mean() < 0.5 * lum[belly].mean()
    assert (lum[back] < 0.4 * np.median(lum[back])).sum() > 30  # spots
    # the pink band: along the lateral line red clearly exceeds green
    x, y, z = mesh.positions.T
    flank = body & (np.abs(y) < 0.002) & (np.abs(z) > 0.003) & (x < -0.03) & (x > -0.08)
    assert np.median(c[flank, 0] / c[flank, 1]) > 1.5
