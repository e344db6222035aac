import numpy as np
from scipy.spatial import cKDTree

from app.sim.pair_index import PairIndex


def _fresh(pos, radius):
    return {tuple(p) for p in cKDTree(pos).query_pairs(radius, output_type="ndarray").tolist()}


def test_cached_pairs_equal_a_fresh_query_every_step_as_robots_move():
    rng = np.random.default_rng(1)
    pos = rng.uniform(0, 1, (400, 2))
    index = PairIndex(skin=0.03)
    for _ in range(60):
        pos = pos + rng.uniform(-0.004, 0.004, pos.shape)  # up to 5.7 mm a step
        got = {tuple(p) for p in index.pairs(pos, 0.08).tolist()}
        assert got == _fresh(pos, 0.08)
    assert 1 < index.rebuilds < 60  # it did reuse candidates, and did rebuild


def test_mask_and_a_changed_swarm_size():
    rng = np.random.default_rng(2)
    pos = rng.uniform(0, 1, (100, 2))
    index = PairIndex()
    mask = rng.random(100) < 0.5
    got = index.pairs(pos, 0.2, mask)
    assert np.all(mask[got[:, 0]] & mask[got[:, 1]])
    more = np.vstack([pos, [[0.5, 0.5]]])
    assert {tuple(p) for p in index.pairs(more, 0.2).tolist()} == _fresh(more, 0.2)
