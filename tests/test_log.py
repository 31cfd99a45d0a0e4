"""The run log: columns filled cycle by cycle, frozen into arrays by finish()."""

import numpy as np

from dynstack.log import Log


def test_missing_cells_strings_and_containers():
    log = Log({"scenario": "test"})
    point = [1.0, 2.0]
    log.append(t=0.0, x=np.array([1.0, 2.0, 3.0]), phase="a", point=point)
    point[0] = 99.0  # a list is copied when appended
    log.append(t=0.001, phase="b", late=7)  # no x, no point
    log.append(t=0.002, x=np.array([4.0, 5.0, 6.0]), point=(3.0, 4.0))
    log.finish()
    assert len(log) == 3
    assert np.array_equal(log["t"], [0.0, 0.001, 0.002])
    assert log["x"].shape == (3, 3) and np.isnan(log["x"][1]).all()
    assert np.array_equal(log["x"][2], [4.0, 5.0, 6.0])
    assert log["phase"].tolist() == ["a", "b", ""]
    assert np.array_equal(log["point"][0], [1.0, 2.0]) and np.isnan(log["point"][1]).all()
    assert np.isnan(log["late"][0]) and log["late"][1] == 7 and np.isnan(log["late"][2])


def test_save_and_load(tmp_path):
    log = Log({"dt": 0.001})
    for i in range(4):
        log.append(t=i * 0.001, q=np.full(2, float(i)), status="OPTIMAL")
    log.finish()
    loaded = Log.load(log.save(tmp_path / "run.npz"))
    assert loaded.meta == {"dt": 0.001}
    for key in ("t", "q", "status"):
        assert np.array_equal(loaded[key], log[key])
