"""Figure of `ppcm experiment load-deflection`: displacement along the force
against the force, for the three redundancy sets, a force along +x and one
along -y (the paper's Fig. 6). Log scale: the sets differ by decades."""
import numpy as np

from plot_common import experiment_dir, plt, save, summary, table

COLOURS = {1: "tab:blue", 2: "tab:red", 3: "tab:green"}
MARKERS = {1: "o", 2: "s", 3: "^"}


def main():
    d = experiment_dir()
    s = summary(d)
    steps = table(d, "load_deflection")
    fine = table(d, "load_deflection_curve")
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.4), sharey=True)
    for ax, direction, title in zip(axes, ["+x", "-y"], ["force to the right (+x)", "force downwards (-y)"]):
        for k in (1, 2, 3):
            c = COLOURS[k]
            m = (fine["set_index"] == k) & (fine["direction"] == direction) & (fine["force_N"] > 0)
            f, u = fine["force_N"][m], fine["displacement_m"][m] * 1e3
            name = steps["set"][steps["set_index"] == k][0]
            ax.plot(f, u, "-", color=c, lw=1.5)
            ms = (steps["set_index"] == k) & (steps["direction"] == direction) & (steps["force_N"] > 0)
            ax.plot(steps["force_N"][ms], steps["displacement_m"][ms] * 1e3, MARKERS[k], color=c, ms=6,
                    label=f"set {k}: {name}")
            ax.plot(steps["force_N"][ms], steps["linear_displacement_m"][ms] * 1e3, ":", color=c, lw=1)
            snap = m & (fine["event"] == "snap")
            if snap.any():
                ax.plot(fine["force_N"][snap], fine["displacement_m"][snap] * 1e3, "x", color="k", ms=9, mew=2)
            unstable = m & (fine["stable"] == 0)
            if unstable.any():
                ax.plot(fine["force_N"][unstable], fine["displacement_m"][unstable] * 1e3, ".", color="k", ms=3)
        ax.set_yscale("log")
        ax.set_xlim(0, 6.2)
        ax.set_xlabel("force [N]")
        ax.set_title(title, fontsize=10)
    axes[0].set_ylabel("displacement along the force [mm] (log scale)")
    axes[0].plot([], [], ":", color="0.3", label="linear: C at zero load x force")
    axes[0].plot([], [], "x", color="k", label="snap (end of a jump)")
    axes[0].legend(fontsize=8, loc="lower right")
    fig.suptitle(f"Load-deflection of the three input sets at one pose (n = {s['segments']}, "
                 f"{s['results']['snaps']} snaps)", fontsize=10)
    save(fig, d, "load_deflection.png")


if __name__ == "__main__":
    main()
