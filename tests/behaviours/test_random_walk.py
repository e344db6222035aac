import numpy as np

from app.presets import build_simulation, load_preset


def test_random_walkers_keep_moving_and_stay_inside():
    sim = build_simulation(load_preset("random-walk"), robots=20, seed=2)
    sim.run(1500)
    m = sim.metrics()
    assert m["mean_speed_m_s"] > 0.4 * sim.model.max_speed
    assert np.all(np.abs(sim.swarm.pos) < np.array(sim.half_size) - sim.model.radius + 0.003)
    assert m["avoiding_fraction"] < 0.6
