"""The `ppcm` tool the module is compared with (PPCM_BINARY, set by ctest)."""
import json
import os
import subprocess

import numpy as np

PPCM_BINARY = os.environ.get("PPCM_BINARY", "ppcm")


WHOLE_NUMBERS = {"segments", "steps"}


def flag_text(value, whole=False):
    """A value as the module writes it for the CLI's parser: numbers as
    Python floats (repr), but an int as its digits for a whole-number option."""
    if isinstance(value, str):
        return value
    if whole and isinstance(value, int) and not isinstance(value, bool):
        return str(value)
    return ",".join(repr(float(v)) for v in np.ravel(value))


def cli_args(command, **options):
    """`ppcm <command>` flags for the module's keyword options (True: a bare flag)."""
    args = [command]
    for name, value in options.items():
        flag = "--" + name.replace("_", "-")
        if value is True:
            args.append(flag)
        elif value is not None and value is not False:
            args += [flag, flag_text(value, whole=name in WHOLE_NUMBERS)]
    return args


def run(command, **options):
    """(exit status, stdout, stderr) of `ppcm <command> ... --json`."""
    r = subprocess.run([PPCM_BINARY] + cli_args(command, **options) + ["--json"],
                       capture_output=True, text=True, timeout=600)
    return r.returncode, r.stdout, r.stderr


def answer(command, **options):
    """The JSON answer of an exit-0 run."""
    status, out, err = run(command, **options)
    assert status == 0, err
    return json.loads(out)


def refusal(command, **options):
    """The exit-2 line without its "ppcm: " prefix."""
    status, out, err = run(command, **options)
    assert status == 2, (status, out, err)
    line = err.strip()
    assert line.startswith("ppcm: ") and "\n" not in line, line
    return line[len("ppcm: "):]


WALL_CLOCK = {"solve_time_s", "time_s", "inverse_time_s", "sampling_time_s"}  # differ between any two runs


def assert_same(module_value, cli_value, where="answer"):
    """A module answer (dicts, numpy arrays) equals the CLI's (json.loads):
    the same keys in the same order, numbers to 1e-12 (relative above 1)."""
    if isinstance(cli_value, dict):
        assert isinstance(module_value, dict), where
        assert list(module_value) == list(cli_value), where
        for key in cli_value:
            if key not in WALL_CLOCK:
                assert_same(module_value[key], cli_value[key], f"{where}.{key}")
    elif isinstance(cli_value, list) and cli_value and all(isinstance(v, dict) for v in cli_value):
        assert isinstance(module_value, list) and len(module_value) == len(cli_value), where
        for k, (m, c) in enumerate(zip(module_value, cli_value)):
            assert_same(m, c, f"{where}[{k}]")
    elif isinstance(cli_value, list) and cli_value:
        assert isinstance(module_value, np.ndarray), f"{where}: {type(module_value).__name__}, not an array"
        expected = np.array(cli_value, dtype=float)
        assert module_value.shape == expected.shape, where
        assert np.all(np.abs(module_value - expected) <= 1e-12 * np.maximum(1.0, np.abs(expected))), where
    elif isinstance(cli_value, float):
        assert isinstance(module_value, float), where
        assert abs(module_value - cli_value) <= 1e-12 * max(1.0, abs(cli_value)), where
    else:  # str, int, bool, None, []
        assert type(module_value) is type(cli_value) and module_value == cli_value, where
