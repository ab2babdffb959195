"""Figures of the workspace experiment: the measure of the reachable
orientations over the grid of positions, per limb order (workspace_orders.png)
and for their union, with its gain over the best single order and the
reachable phi per order at the centre (workspace_union.png).

Reads summary.json (results.grid: the whole grid) and workspace.csv /
workspace_poses.csv. A shard's directory (or a merge of shards) works too:
the positions it does not hold are left blank."""
import os

import numpy as np

from plot_common import experiment_dir, plt, save, summary, table

ORDERS = ["1-2-3", "1-3-2", "2-1-3", "2-3-1", "3-1-2", "3-2-1"]


def grid_maps(t, xs, ys, name, column):
    """column of the rows of order `name` as an (ny, nx) array in deg, NaN where absent."""
    m = np.full((len(ys), len(xs)), np.nan)
    sel = t["order"] == name
    for p, v in zip(t["point"][sel], t[column][sel]):
        p = int(p)
        m[p // len(xs), p % len(xs)] = np.degrees(v)
    return m


def edges(v):
    """Cell edges around grid values (in mm)."""
    v = np.asarray(v) * 1e3
    if len(v) == 1:
        return np.array([v[0] - 1, v[0] + 1])
    mid = 0.5 * (v[1:] + v[:-1])
    return np.concatenate([[2 * v[0] - mid[0]], mid, [2 * v[-1] - mid[-1]]])


def heat(ax, xs, ys, m, vmin, vmax, cmap="viridis"):
    im = ax.pcolormesh(edges(xs), edges(ys), np.ma.masked_invalid(m), vmin=vmin, vmax=vmax, cmap=cmap,
                       shading="flat")
    for iy in range(len(ys)):
        for ix in range(len(xs)):
            if np.isfinite(m[iy, ix]):
                ax.text(xs[ix] * 1e3, ys[iy] * 1e3, f"{m[iy, ix]:.0f}", ha="center", va="center", fontsize=6,
                        color="w" if m[iy, ix] < 0.6 * vmax else "k")
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    ax.set_aspect("equal")
    ax.grid(False)
    return im


def main():
    d = experiment_dir()
    s = summary(d)
    g = s["results"]["grid"]
    xs, ys, phis = np.array(g["x_m"]), np.array(g["y_m"]), np.array(g["phi_rad"])
    t = table(d, "workspace")
    shard = f" (shard {s['shard'][0]}/{s['shard'][1]})" if "shard" in s else ""
    span = np.degrees(phis[-1] - phis[0]) + np.degrees(g["dphi_rad"])

    maps = {o: grid_maps(t, xs, ys, o, "measure_rad") for o in ORDERS + ["union"]}
    vmax = max(np.nanmax(maps["union"]) if np.isfinite(maps["union"]).any() else 1.0, 1.0)

    fig, axes = plt.subplots(2, 3, figsize=(12, 7.2), sharex=True, sharey=True)
    for ax, o in zip(axes.flat, ORDERS):
        im = heat(ax, xs, ys, maps[o], 0, vmax)
        ax.set_title(f"order {o}: sum {np.nansum(maps[o]):.0f} deg")
    fig.colorbar(im, ax=axes, shrink=0.85, label="reachable orientation measure [deg]")
    fig.suptitle(f"Stable orientations within the limits, per limb order (zero load, phi grid "
                 f"{np.degrees(phis[0]):.0f}..{np.degrees(phis[-1]):.0f} deg by {np.degrees(g['dphi_rad']):.0f} deg)"
                 + shard)
    fig.savefig(os.path.join(d, "workspace_orders.png"))
    plt.close(fig)

    best = np.nanmax(np.stack([maps[o] for o in ORDERS]), axis=0)
    gain = maps["union"] - best
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.8), gridspec_kw={"width_ratios": [1, 1, 1.1]})
    im = heat(axes[0], xs, ys, maps["union"], 0, vmax)
    fig.colorbar(im, ax=axes[0], shrink=0.8, label="measure [deg]")
    axes[0].set_title(f"union of the 6 orders: sum {np.nansum(maps['union']):.0f} deg")
    gmax = max(np.nanmax(gain) if np.isfinite(gain).any() else 1.0, 1.0)
    im = heat(axes[1], xs, ys, gain, 0, gmax, cmap="magma")
    fig.colorbar(im, ax=axes[1], shrink=0.8, label="union - best single order [deg]")
    axes[1].set_title(f"gain over the best order: sum {np.nansum(gain):.0f} deg")

    # The reachable phi per order at the centre position (or the first held).
    ax = axes[2]
    tp = table(d, "workspace_poses")
    centre = (len(ys) // 2) * len(xs) + len(xs) // 2
    held = sorted(set(int(p) for p in tp["point"]))
    p0 = centre if centre in held else held[0]
    dphi = np.degrees(g["dphi_rad"])
    union = np.zeros(len(phis), dtype=bool)
    for row, o in enumerate(ORDERS):
        sel = (tp["point"] == p0) & (tp["order"] == o)
        ph, r = np.degrees(tp["phi_rad"][sel]), tp["reached"][sel] > 0
        ax.broken_barh([(v - dphi / 2, dphi) for v in ph[r]], (row - 0.35, 0.7), color=f"C{row}")
        for v in ph[r]:
            union[np.argmin(np.abs(np.degrees(phis) - v))] = True
    ax.broken_barh([(v - dphi / 2, dphi) for v in np.degrees(phis)[union]], (6 - 0.35, 0.7), color="k")
    ax.set_yticks(range(7))
    ax.set_yticklabels(ORDERS + ["union"])
    ax.set_xlim(np.degrees(phis[0]) - dphi, np.degrees(phis[-1]) + dphi)
    ax.set_ylim(-0.7, 6.7)
    ax.set_xlabel("platform orientation phi [deg]")
    ax.set_ylabel("limb order")
    ax.set_title(f"reachable phi at (x, y) = ({xs[p0 % len(xs)] * 1e3:.0f}, {ys[p0 // len(xs)] * 1e3:.0f}) mm")
    fig.suptitle(f"Orientation workspace of the reconfigurable 3-PRFlex (scanned span {span:.0f} deg)" + shard)
    save(fig, d, "workspace_union.png")


if __name__ == "__main__":
    main()
