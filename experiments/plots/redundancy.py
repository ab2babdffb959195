"""Figure of `ppcm experiment redundancy`: the three input sets for one pose
(the paper's Fig. 2 a-c), their strips, platform and drives overlaid."""
import numpy as np

from plot_common import experiment_dir, plt, save, summary, table

COLOURS = {1: "tab:blue", 2: "tab:red", 3: "tab:green"}
STYLES = {1: "-", 2: "--", 3: "-."}


def main():
    d = experiment_dir()
    s = summary(d)
    sets = table(d, "redundancy_sets")
    shapes = table(d, "redundancy_shapes")
    fig, ax = plt.subplots(figsize=(7.5, 5.6))
    xs_all = [shapes["x_m"] * 1e3]
    for i, k in enumerate(sets["set_index"].astype(int)):
        c, ls = COLOURS[k], STYLES[k]
        label = (f"set {k}: {sets['set'][i]}  (K_x = {sets['stiffness_x_N_per_m'][i]:.3g} N/m, "
                 f"K_y = {sets['stiffness_y_N_per_m'][i]:.3g} N/m, order {sets['limb_order'][i]})")
        tips = []
        for strip in (1, 2, 3):
            m = (shapes["set_index"] == k) & (shapes["strip"] == strip)
            x, y = shapes["x_m"][m] * 1e3, shapes["y_m"][m] * 1e3
            ax.plot(x, y, ls, color=c, lw=1.8, label=label if strip == 1 else None)
            ax.plot(x[0], y[0], "s", color=c, ms=8, mfc="white", mew=1.8)  # the drive on the rail
            ax.annotate(str(strip), (x[0], y[0]), xytext=(0, -14), textcoords="offset points", ha="center",
                        color=c, fontsize=8)
            tips.append((x[-1], y[-1]))
        tips.sort()
        platform = tips  # the same for every set: they hold one pose
    ax.plot([t[0] for t in platform], [t[1] for t in platform], "-", color="0.2", lw=6, solid_capstyle="butt",
            label="platform (clamps of the three strips)")
    pose = s["results"]["pose"]
    ax.plot(pose[0] * 1e3, pose[1] * 1e3, "k+", ms=12, mew=2, label="platform origin (asked pose)")
    lo, hi = min(a.min() for a in xs_all) - 20, max(a.max() for a in xs_all) + 20
    ax.axhline(0, color="0.4", lw=3, zorder=0, label="rail (drives: squares, numbered by limb)")
    ax.set_xlim(lo, hi)
    ymax = max(shapes["y_m"].max() * 1e3, pose[1] * 1e3)
    ax.set_ylim(min(shapes["y_m"].min() * 1e3, 0) - 25, ymax + 0.55 * (hi - lo) * 0.5)  # room for the legend
    ax.set_aspect("equal")
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    ax.set_title(f"Three stable input sets for the pose ({pose[0] * 1e3:.0f} mm, {pose[1] * 1e3:.0f} mm, "
                 f"{pose[2]:.0f} rad), zero load, n = {s['segments']}", fontsize=10)
    ax.legend(loc="upper center", fontsize=8, framealpha=0.9)
    save(fig, d, "redundancy.png")


if __name__ == "__main__":
    main()
