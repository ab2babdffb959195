"""Bad input raises ValueError with the CLI's exit-2 line (without "ppcm: ");
a solve without an answer returns the CLI's dict, or raises with check=True."""
import json

import numpy as np
import pytest

import cli
import ppcm

HOME = [-0.04, 0, 0, 0, 0.04, 0]

REFUSED = [
    ("forward", dict(inputs=[-0.04, 0, 0, 0, 0.04])),               # five values
    ("forward", dict(inputs=[-0.04, 0, 0, 0, 0.04, 0, 1])),         # seven
    ("forward", dict(inputs=[-0.04, float("nan"), 0, 0, 0.04, 0])),
    ("forward", dict(inputs=[-0.04, 0, 0, 0, 0.04, float("inf")])),
    ("forward", dict(inputs=[0.5, 0, 0, 0, 0.04, 0])),               # beyond the prismatic limit
    ("forward", dict(inputs=HOME, solver="newtonn")),
    ("forward", dict(inputs=HOME, load=[1, 2])),
    ("forward", dict(inputs=HOME, bending=[1, 0, 1])),
    ("forward", dict(inputs=HOME, guess_pose=[0, 0.2], guess="x.json")),
    ("forward", dict(inputs=HOME, guess="/nonexistent/answer.json")),
    ("forward", dict(inputs=HOME, segments=0)),
    ("forward", dict(inputs=HOME, segments=20.5)),
    ("forward", dict(inputs=HOME, model="/nonexistent/model.json")),
    ("inverse", dict(pose=[0, 0.24, 0], objective="max-stiffness")),
    ("inverse", dict(pose=[0, 0.24, 0], objective="fastest")),
    ("inverse", dict(pose=[0, 0.24, 0], objective="target-stiffness", target_stiffness=np.arange(9.0))),
    ("inverse", dict(pose=[0, 0.24, 0], solver="ipopt2")),
    ("inverse", dict(pose=[0, 0.24, 0], search="everywhere")),
    ("modes", dict(inputs=HOME, time_limit=-1)),
    ("path", dict(inputs=HOME)),
    ("path", dict(inputs=HOME, to_load=[0, -1, 0], steps=0)),
    ("stiffness_range", dict(pose=[0, 0.2, 0], direction=[0, 0, 0])),
]


@pytest.mark.parametrize("command, options", REFUSED, ids=lambda v: v if isinstance(v, str) else None)
def test_refused_as_the_cli_refuses(command, options):
    expected = cli.refusal(command.replace("_", "-"), **options)
    with pytest.raises(ValueError) as raised:
        getattr(ppcm, command)(**options)
    assert str(raised.value) == expected


def test_messages_name_the_value():
    """The messages themselves, so that the comparison above cannot pass on two empty lines."""
    with pytest.raises(ValueError, match=r"^--inputs takes 6 comma-separated values \(got 5 in '-0.04,0.0,0.0,0.0,0.04'\)$"):
        ppcm.forward([-0.04, 0, 0, 0, 0.04])
    with pytest.raises(ValueError, match=r"^--inputs: 'nan' is not a finite number$"):
        ppcm.forward(np.array([-0.04, np.nan, 0, 0, 0.04, 0]))
    with pytest.raises(ValueError, match=r"^--solver: .*newtonn.*newton-dense"):
        ppcm.forward(HOME, solver="newtonn")


def bad_models():
    base = ppcm.model()
    negative_length = json.loads(json.dumps(base, default=lambda a: a.tolist()))
    negative_length["links"]["length"] = -0.2
    no_drive = dict(base)
    del no_drive["drive"]
    zero_rail = json.loads(json.dumps(base, default=lambda a: a.tolist()))
    zero_rail["rails"][1]["direction"] = [0.0, 0.0]
    return [negative_length, no_drive, zero_rail, {"links": "steel"}]


@pytest.mark.parametrize("model", bad_models(), ids=["negative length", "no drive", "zero rail", "links a str"])
def test_bad_model_dict_as_bad_model_file(model, tmp_path):
    """A dict is refused as the same JSON in a file is, less the file's name."""
    path = tmp_path / "model.json"
    path.write_text(json.dumps(model, default=lambda a: a.tolist()))
    file_message = cli.refusal("forward", inputs=HOME, model=str(path))
    prefix = f"invalid model: model file '{path}': "
    assert file_message.startswith(prefix), file_message
    with pytest.raises(ValueError) as raised:
        ppcm.forward(HOME, model=model)
    assert str(raised.value) == "invalid model: " + file_message[len(prefix):]
    with pytest.raises(ValueError) as raised:
        ppcm.model(model)
    assert str(raised.value) == "invalid model: " + file_message[len(prefix):]


def test_negative_length_message():
    model = ppcm.model()
    model["links"]["length"] = -0.2
    with pytest.raises(ValueError, match=r"^invalid model: links.*length.*-0.2"):
        ppcm.forward(HOME, model=model)


@pytest.mark.parametrize("options, match", [
    (dict(model=5), "^model: expected None, a dict or the path"),
    (dict(guess=[1, 2]), "^guess: expected a path or an answer dict"),
    (dict(solver=1), "^solver: expected a str"),
    (dict(load=["a", "b", "c"]), "^load: expected numbers"),
    (dict(model={"links": object()}), r"^model\.links: cannot be written as JSON"),
])
def test_wrong_types(options, match):
    with pytest.raises(TypeError, match=match):
        ppcm.forward(HOME, **options)


# No stable equilibrium with this bending: the CLI's exit 1, status infeasible.
NO_SUCH_BENDING = dict(inputs=[-0.04, -0.3, 0, 0, 0.04, 0.3], bending=[1, 1, 1])


def test_unanswered_returns_the_cli_dict():
    status, out, _ = cli.run("forward", **NO_SUCH_BENDING)
    assert status == 1
    expected = json.loads(out)
    assert expected["status"] == "infeasible"
    result = ppcm.forward(**NO_SUCH_BENDING)
    cli.assert_same(result, expected)
    assert result["pose"] is None and result["stiffness"] is None


def test_check_raises_solve_error():
    with pytest.raises(ppcm.SolveError, match="^infeasible: no stable equilibrium with bending") as raised:
        ppcm.forward(**NO_SUCH_BENDING, check=True)
    assert isinstance(raised.value, RuntimeError)
    assert raised.value.result["status"] == "infeasible"
    assert ppcm.forward(HOME, check=True)["status"] == "converged"  # no error when answered


def test_time_limit_answers_time_limit():
    """Without the CLI's hard stop: the answer the solvers give at their deadline."""
    r = ppcm.path([-0.05, 0.1, 0, 0, 0.05, -0.1], to_load=[0.45, -9, 0], time_limit=0.001)
    assert r["status"] == "time_limit" and "time limit" in r["message"]
    assert r["end"]["pose"] is None or r["events"][-1]["type"] == "limit"  # no start, or cut short
    with pytest.raises(ppcm.SolveError, match="^time_limit: "):
        ppcm.path([-0.05, 0.1, 0, 0, 0.05, -0.1], to_load=[0.45, -9, 0], time_limit=0.001, check=True)
