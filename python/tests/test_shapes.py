"""The numpy shapes and dtypes of the vectors and matrices in every answer."""
import numpy as np
import pytest

import ppcm

SEGMENTS = 12
BENT = dict(inputs=[-0.06, 0.3, 0, 0.1, 0.05, -0.2], load=[1, -2, 0.05], segments=SEGMENTS)


def assert_array(value, shape, dtype=np.float64):
    assert isinstance(value, np.ndarray), type(value).__name__
    assert value.shape == shape and value.dtype == dtype, (value.shape, value.dtype)


def assert_equilibrium(e, segments=SEGMENTS, axial=False):
    for key in ("pose", "load"):
        assert_array(e[key], (3,))
    assert_array(e["inputs"], (6,))
    for key in ("stiffness", "compliance", "tip_wrenches"):
        assert_array(e[key], (3, 3))
    assert_array(e["bending"], (3,), np.int64)
    assert isinstance(e["stable"], bool) and isinstance(e["unique"], bool)
    assert isinstance(e["stability_margin"], float) and isinstance(e["energy"], float)
    assert len(e["limbs"]) == 3
    for limb in e["limbs"]:
        assert_array(limb["joint_angles"], (segments,))
        assert_array(limb["points"], (segments + 2, 2))  # base, n joint points, tip
        if axial:
            assert_array(limb["axial_extensions"], (segments,))
        else:
            assert "axial_extensions" not in limb


def test_forward():
    e = ppcm.forward(**BENT)
    assert_equilibrium(e)
    np.testing.assert_allclose(e["compliance"] @ e["stiffness"], np.eye(3), atol=1e-9)  # rows are rows
    assert e["stiffness"][0, 1] == pytest.approx(e["stiffness"][1, 0], rel=1e-6)


def test_forward_axial():
    assert_equilibrium(ppcm.forward(**BENT, axial_compliance=True), axial=True)


def test_inverse():
    r = ppcm.inverse([0.01, 0.24, 0.05], segments=SEGMENTS)
    assert r["status"] == "converged" and r["meets_request"] is True
    assert_equilibrium(r)
    assert_array(r["motor_angles"], (3, 2))
    assert_array(r["pose_error"], (3,))
    assert isinstance(r["objective"], dict) and r["objective"]["name"] == "nearest"


def test_modes():
    r = ppcm.modes([-0.04, -0.3, 0, 0, 0.04, 0.3], segments=SEGMENTS)
    assert isinstance(r["modes"], list) and r["modes"]
    for mode in r["modes"]:
        assert_equilibrium(mode)
        assert isinstance(mode["found_by"], str)


def test_path():
    r = ppcm.path([-0.05, 0.1, 0, 0, 0.05, -0.1], to_load=[0.45, -9, 0], segments=SEGMENTS)
    assert r["status"] == "converged"
    assert_equilibrium(r["end"])
    assert isinstance(r["points"], list) and len(r["points"]) > 2
    for point in r["points"]:
        assert_array(point["inputs"], (6,))
        assert_array(point["pose"], (3,))
        assert_array(point["bending"], (3,), np.int64)
    for event in r["events"]:
        assert_array(event["pose"], (3,))


def test_stiffness_range():
    r = ppcm.stiffness_range([0, 0.2, 0], direction=[1, 1, 0], samples=True, segments=SEGMENTS)
    assert r["status"] == "converged"
    assert len(r["directions"]) == 4
    for d in r["directions"]:
        assert_array(d["direction"], (3,))
        assert_array(d["min_inputs"], (6,))
        assert_array(d["max_inputs"], (6,))
        assert 0 < d["min"] <= d["max"]
    assert r["samples"] and len(r["samples"]) <= r["samples_count"]
    assert_array(r["samples"][0]["stiffness"], (3, 3))
    assert_array(r["samples"][0]["inputs"], (6,))


def test_unanswered_has_no_arrays():
    """A failed forward: status and message, None where an answer would be."""
    r = ppcm.forward([-0.04, -0.3, 0, 0, 0.04, 0.3], bending=[1, 1, 1], segments=SEGMENTS)
    if r["status"] == "converged":
        pytest.skip("this bending exists at these inputs")
    for key in ("pose", "stiffness", "compliance", "tip_wrenches", "limbs", "stable"):
        assert r[key] is None, key
