"""Tests of ipb_vision.config: shipped YAML, round trip, validation."""
import copy

import numpy as np
import pytest

from ipb_vision import config


@pytest.fixture(scope="module")
def data():
    return config.load_config().to_dict()


def test_shipped_config_is_thesis_zed2(data):
    cfg = config.config_from_dict(data)
    assert (cfg.width, cfg.height, cfg.roi_size) == (1280, 720, 100)
    np.testing.assert_allclose(cfg.camera_matrix, [[528.26, 0, 645.525], [0, 527.99, 356.9645], [0, 0, 1]])
    np.testing.assert_allclose(cfg.dist_coeffs, [-0.0421708, 0.0113528, 5.9933e-5, -0.000815951, -0.00532588])


def test_round_trip_through_yaml(tmp_path, data):
    cfg = config.config_from_dict(data)
    config.save_config(cfg, tmp_path / "c.yaml", header="test")
    again = config.load_config(tmp_path / "c.yaml")
    np.testing.assert_allclose(again.homography, cfg.homography)
    assert again.hsv_low == cfg.hsv_low and again.pendulum_length == cfg.pendulum_length


def _set(path, value):
    def mutate(d):
        node = d
        for key in path[:-1]:
            node = node[key]
        node[path[-1]] = value
    return mutate


@pytest.mark.parametrize("mutate,message", [
    (lambda d: d.pop("plane"), "missing section 'plane'"),
    (_set(("camera", "fx"), 0.0), "focal"),
    (_set(("markers", "hsv_low"), [130, 0, 0]), "hsv"),
    (_set(("plane", "homography"), [[1, 0, 0], [0, 1, 0], [0, 0, 0]]), "invertible"),
    (_set(("plane", "homography"), [[1, 0], [0, 1]]), "invertible"),
    (_set(("markers", "length_tolerance"), 1.5), "length_tolerance"),
    (_set(("tracking", "roi_size"), 4), "roi_size"),
    (_set(("markers", "pendulum_length"), "long"), "bad or missing"),
])
def test_bad_config_raises(data, mutate, message):
    bad = copy.deepcopy(data)
    mutate(bad)
    with pytest.raises(config.TrackerConfigError, match=message):
        config.config_from_dict(bad)


def test_unreadable_file_raises(tmp_path):
    (tmp_path / "x.yaml").write_text("camera: [unclosed")
    with pytest.raises(config.TrackerConfigError, match="not valid YAML"):
        config.load_config(tmp_path / "x.yaml")
