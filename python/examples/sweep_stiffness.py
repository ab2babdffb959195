#!/usr/bin/env python3
"""Lateral and vertical stiffness along a sweep of one input.

Sweeps the first revolute input psi1 at fixed other inputs, solves the
forward equilibrium at each value with ppcm.forward, and plots K_xx and
K_yy of the platform against psi1 into a PNG.

Each step restarts from the previous equilibrium (guess=), so that the
curve follows one branch; where that restart fails, the forward solve from
home (the CLI's default) is tried. Values without a stable equilibrium, or
where K is undefined (C singular), are left out of the curves.

Usage: sweep_stiffness.py OUT.png [--from -0.4] [--to 0.8] [--steps 61]
(with PYTHONPATH holding the built module, e.g. build/python/module).
"""
import argparse

import matplotlib

matplotlib.use("Agg")  # files only, no display
import matplotlib.pyplot as plt
import numpy as np

import ppcm

# (q1, psi1, q2, psi2, q3, psi3) [m, rad]: the README's bent configuration.
FIXED_INPUTS = np.array([-0.06, 0.3, 0.0, 0.1, 0.05, -0.2])
INPUT_NAMES = ("$q_1$", r"$\psi_1$", "$q_2$", r"$\psi_2$", "$q_3$", r"$\psi_3$")
SWEPT = 1  # psi1
LOAD = np.array([0.0, -1.0, 0.0])  # [N, N, N m]: a 100 g payload


def stiffness_along(values):
    """K (3x3, NaN where there is none) and the branch restarts, per value."""
    stiffness = np.full((len(values), 3, 3), np.nan)
    previous = None
    for k, value in enumerate(values):
        inputs = FIXED_INPUTS.copy()
        inputs[SWEPT] = value
        answer = ppcm.forward(inputs, LOAD, guess=previous) if previous else None
        if answer is None or answer["status"] != "converged":
            answer = ppcm.forward(inputs, LOAD)
        if answer["status"] != "converged":  # no stable equilibrium: a gap
            previous = None
            continue
        previous = answer
        if answer["stiffness"] is not None:
            stiffness[k] = answer["stiffness"]
    return stiffness


def plot(values, stiffness, path):
    fig, (ax_x, ax_y) = plt.subplots(2, 1, sharex=True, figsize=(6.4, 5.6), constrained_layout=True)
    ax_x.plot(values, stiffness[:, 0, 0], "o-", ms=3, color="tab:blue")
    ax_x.set_ylabel(r"$K_{xx}$ [N/m]")
    ax_y.plot(values, stiffness[:, 1, 1] / 1e3, "o-", ms=3, color="tab:red")
    ax_y.set_ylabel(r"$K_{yy}$ [kN/m]")
    ax_y.set_xlabel(f"revolute input {INPUT_NAMES[SWEPT]} [rad]")
    fixed = ", ".join(f"{INPUT_NAMES[i]} = {v:g} {'m' if i % 2 == 0 else 'rad'}"
                      for i, v in enumerate(FIXED_INPUTS) if i != SWEPT)
    load = ", ".join(f"{name} = {v:g} {unit}" for name, v, unit in zip(("fx", "fy", "mz"), LOAD, ("N", "N", "N m")))
    fig.suptitle(f"Platform stiffness along {INPUT_NAMES[SWEPT]}\n{fixed}\nload {load}", fontsize=10)
    for ax in (ax_x, ax_y):
        ax.grid(True, alpha=0.3)
    fig.savefig(path, dpi=120)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("png", help="the PNG to write")
    ap.add_argument("--from", dest="start", type=float, default=-0.4, help="first psi1 [rad]")
    ap.add_argument("--to", dest="stop", type=float, default=0.8, help="last psi1 [rad]")
    ap.add_argument("--steps", type=int, default=61)
    a = ap.parse_args()
    values = np.linspace(a.start, a.stop, a.steps)
    stiffness = stiffness_along(values)
    found = np.isfinite(stiffness[:, 0, 0])
    if not found.any():
        raise SystemExit("no stable equilibrium along the sweep")
    plot(values, stiffness, a.png)
    print(f"{found.sum()} of {len(values)} values with a stiffness; "
          f"K_xx {np.nanmin(stiffness[:, 0, 0]):.4g} .. {np.nanmax(stiffness[:, 0, 0]):.4g} N/m; wrote {a.png}")


if __name__ == "__main__":
    main()
