"""What the figure scripts of `ppcm experiment` share: reading an
experiment's directory (summary.json and its tidy CSV tables) and saving a
figure. Debian's matplotlib, Agg backend (no display needed)."""
import csv
import json
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

plt.rcParams.update({"font.size": 10, "axes.grid": True, "grid.alpha": 0.3, "figure.dpi": 110})


def experiment_dir():
    """The directory given on the command line (the experiment's own)."""
    if len(sys.argv) != 2 or not os.path.isdir(sys.argv[1]):
        sys.exit(f"usage: {os.path.basename(sys.argv[0])} EXPERIMENT_DIR (got {sys.argv[1:]})")
    return sys.argv[1]


def summary(directory):
    with open(os.path.join(directory, "summary.json")) as f:
        return json.load(f)


def table(directory, name):
    """A CSV table as a dict column -> numpy array (floats where every
    non-empty cell is a number, empty cells NaN; strings otherwise)."""
    with open(os.path.join(directory, name + ".csv"), newline="") as f:
        rows = list(csv.reader(f))
    header, body = rows[0], rows[1:]
    out = {}
    for c, name_ in enumerate(header):
        cells = [r[c] for r in body]
        try:
            out[name_] = np.array([float(x) if x != "" else np.nan for x in cells])
        except ValueError:
            out[name_] = np.array(cells, dtype=object)
    return out


def save(fig, directory, filename):
    fig.tight_layout()
    fig.savefig(os.path.join(directory, filename))
    plt.close(fig)
