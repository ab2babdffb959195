"""An inverse answer round-trips: forward at its inputs, from home, gives
its pose to 1e-8 (every objective, and the requested pose)."""
import numpy as np
import pytest

import ppcm

BENT = dict(inputs=[-0.06, 0.3, 0, 0.1, 0.05, -0.2], load=[1, -2, 0.05])


def reached():
    """A pose, load and stiffness that are attainable together: a forward answer's."""
    e = ppcm.forward(**BENT)
    assert e["status"] == "converged"
    return e


REQUESTS = [
    dict(objective="nearest"),
    dict(objective="min-energy"),
    dict(objective="max-stiffness", direction=[1, 0, 0]),
    dict(objective="nearest", solver="newton"),
    dict(objective="min-energy", solver="nlopt"),
    dict(objective="max-stiffness", direction=[0, 1, 0], solver="nlopt", search="local"),
    dict(objective="target-stiffness"),  # the target: the stiffness reached by BENT
]


@pytest.mark.parametrize("request_", REQUESTS, ids=lambda r: "-".join(str(v) for v in r.values()))
def test_roundtrip(request_):
    e = reached()
    options = dict(request_)
    if options["objective"] == "target-stiffness":
        options["target_stiffness"] = e["stiffness"]  # 3x3, read by rows
    r = ppcm.inverse(e["pose"], e["load"], **options)
    assert r["status"] == "converged", r["message"]
    assert r["meets_request"] is True
    assert r["objective"]["name"] == options["objective"]
    np.testing.assert_allclose(r["pose"], e["pose"], rtol=0, atol=1e-8)
    again = ppcm.forward(r["inputs"], e["load"], check=True)
    np.testing.assert_allclose(again["pose"], e["pose"], rtol=0, atol=1e-8)
    if options["objective"] == "target-stiffness":
        # The flag says whether the given target had to be symmetrized:
        # whether the printed stiffness is asymmetric, if only by round-off.
        K = np.array(e["stiffness"])
        assert r["target_symmetrized"] is bool(np.any(K != K.T))
        assert np.all(r["target_relative_errors"] < 1e-2)  # met at 1 %
