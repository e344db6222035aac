import numpy as np
import pytest

from app.sim.cluster_metrics import (
    cluster_sizes,
    expected_cluster_size,
    largest_cluster_fraction,
    total_pairwise_distance,
)


def test_isolated_robots_have_ecs_one():
    pos = np.stack(np.meshgrid(np.arange(5) * 0.3, np.arange(4) * 0.3), -1).reshape(-1, 2)
    assert expected_cluster_size(pos, 0.10) == 1.0


def test_chain_at_9cm_spacing_is_one_cluster_of_20():
    pos = np.stack([np.arange(20) * 0.09, np.zeros(20)], 1)
    assert expected_cluster_size(pos, 0.10) == 20.0
    assert largest_cluster_fraction(pos, 0.10) == 1.0
    assert expected_cluster_size(pos, 0.08) == 1.0  # transitivity needs each link under threshold


def test_two_clusters_of_ten_give_ten_and_19_plus_1_gives_18_1():
    a = np.stack([np.arange(10) * 0.05, np.zeros(10)], 1)
    assert expected_cluster_size(np.concatenate([a, a + np.array([1.0, 1.0])]), 0.10) == 10.0
    b = np.stack([np.arange(19) * 0.05, np.zeros(19)], 1)
    assert expected_cluster_size(np.vstack([b, [1.5, 1.5]]), 0.10) == pytest.approx(18.1)
    assert sorted(cluster_sizes(np.vstack([b, [1.5, 1.5]]), 0.10)) == [1, 19]


def test_total_pairwise_distance_matches_brute_force_in_chunks():
    rng = np.random.default_rng(0)
    pos = rng.uniform(-1, 1, (2500, 2))  # larger than one chunk
    brute = sum(np.hypot(*(pos[i + 1:] - pos[i]).T).sum() for i in range(len(pos)))
    assert total_pairwise_distance(pos) == pytest.approx(brute, rel=1e-9)
