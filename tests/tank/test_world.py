"""The world's near grid: every obstacle that can be nearer a point than NEAR_RANGE is listed for its cell."""

import numpy as np

from fishmotion.tank.world import NEAR_RANGE, near_grid


def test_near_grid_lists_each_cell_s_near_obstacles_across_its_chunks_of_obstacles():
    """150 obstacles (more than the 64 the grid takes at a time): each cell lists exactly the obstacles whose
    bounding sphere comes within NEAR_RANGE of the cell's circumscribed sphere, checked one pair at a time."""
    rng = np.random.default_rng(4)
    size = np.array([6.0, 2.0, 5.0])
    n = 150
    center = rng.uniform(0.0, 1.0, (n, 3)) * size
    half = rng.uniform(0.05, 0.4, (n, 3))
    cell, dims, start, items = near_grid(size, np.zeros(n, np.int64), center, half)
    assert int(np.prod(dims)) == len(start) - 1
    for c in range(len(start) - 1):
        i, j, k = np.unravel_index(c, dims)
        middle = (np.array([i, j, k]) + 0.5) * cell
        expected = [o for o in range(n) if np.sqrt(((middle - center[o]) ** 2).sum()) - np.sqrt((half[o] ** 2).sum())
                    <= NEAR_RANGE + cell * np.sqrt(3) / 2]
        assert list(items[start[c]:start[c + 1]]) == expected
