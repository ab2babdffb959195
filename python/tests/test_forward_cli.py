"""ppcm.forward (and modes) against `ppcm forward --json`: the same keys in
the same order, the same values to 1e-12, vectors and matrices as arrays."""
import json

import numpy as np
import pytest

import cli
import ppcm

BENT = dict(inputs=[-0.06, 0.3, 0, 0.1, 0.05, -0.2], load=[1, -2, 0.05])

CASES = [
    BENT,
    dict(inputs=[-0.05, 0.1, 0, 0, 0.05, -0.1], load=[0.2, -3, 0]),
    dict(inputs=[-0.04, -0.3, 0, 0, 0.04, 0.3], bending=[-1, 1, 1]),
    dict(BENT, segments=8, axial_compliance=True, solver="newton-dense"),
    dict(inputs=[-0.04, 0.2, 0, 0.1, 0.04, 0.0], guess_pose=[0.0, 0.24, 0.0]),
    # every digit of a double must reach the solver
    dict(inputs=np.array(BENT["inputs"]) + np.pi * 1e-4, load=np.array(BENT["load"]) / 3),
]


@pytest.mark.parametrize("case", CASES, ids=lambda c: cli.flag_text(c["inputs"]))
def test_forward_matches_cli(case):
    expected = cli.answer("forward", **case)
    assert expected["status"] == "converged"
    cli.assert_same(ppcm.forward(**case), expected)


def test_inputs_as_cli_text():
    """A str goes to the CLI's parser as it is."""
    cli.assert_same(ppcm.forward("-0.06,0.3,0,0.1,0.05,-0.2", "1,-2,0.05"), cli.answer("forward", **BENT))


def test_model_dict_matches_model_file(tmp_path):
    """A dict model is read as the same model in a file is read."""
    model = ppcm.model()
    model["links"]["length"] = 0.23  # one strip for all three limbs in the default model
    path = tmp_path / "model.json"
    path.write_text(json.dumps(model, default=lambda a: a.tolist()))
    expected = cli.answer("forward", model=str(path), **BENT)
    cli.assert_same(ppcm.forward(**BENT, model=model), expected)
    cli.assert_same(ppcm.forward(**BENT, model=path), expected)  # a PathLike
    assert not np.allclose(ppcm.forward(**BENT)["pose"], expected["pose"])  # the model did change


def test_default_model_matches_cli():
    cli.assert_same(ppcm.model(), cli.answer("model"))
    assert ppcm.model(segments=7, axial_compliance=True)["discretization"] == {"segments": 7, "axial_compliance": True}


def test_guess_dict_matches_guess_file(tmp_path):
    """guess=answer restarts from its state as --guess FILE does."""
    start = ppcm.forward(**BENT)
    path = tmp_path / "start.json"
    path.write_text(json.dumps(start, default=lambda a: a.tolist()))
    moved = dict(inputs=[-0.06, 0.32, 0, 0.1, 0.05, -0.2], load=BENT["load"])
    expected = cli.answer("forward", guess=str(path), **moved)
    assert expected["continuation_steps"] == 0  # restarted, not continued from home
    cli.assert_same(ppcm.forward(**moved, guess=start), expected)


def test_modes_match_cli():
    case = dict(inputs=[-0.04, -0.3, 0, 0, 0.04, 0.3])
    expected = cli.answer("modes", **case)
    assert len(expected["modes"]) > 1
    cli.assert_same(ppcm.modes(**case), expected)
