"""Figure of `ppcm experiment variable-stiffness`: the attainable stiffness
at one pose over the stable actuations, one colour per limb order.

Left: K_yy against K_xx (diagonal entries of K = C^-1), log axes. Right: the
stiffness along x and y, 1/C_xx and 1/C_yy (the other directions free),
which stiffness_range's extremes bound. The extremes (round-tripped) and the
max-stiffness inverse along x are marked on both panels.
Writes variable_stiffness.png into the experiment's directory."""
import numpy as np

from plot_common import experiment_dir, plt, save, summary, table

MARKERS = {
    "least_x": ("<", "least along x"),
    "greatest_x": (">", "greatest along x"),
    "least_y": ("v", "least along y"),
    "greatest_y": ("^", "greatest along y"),
    "max_stiffness_inverse_x": ("*", "max-stiffness inverse, x"),
}


def main():
    d = experiment_dir()
    s = summary(d)
    t = table(d, "variable_stiffness")
    r = s["results"]
    kind = t["kind"]
    is_sample = kind == "sample"
    orders = sorted(set(t["limb_order"][is_sample]))
    fig, axes = plt.subplots(1, 2, figsize=(12, 5.4))
    panels = [("K_xx_N_per_m", "K_yy_N_per_m", "K_xx [N/m]", "K_yy [N/m]", "diagonal entries of K = C$^{-1}$"),
              ("stiffness_x_N_per_m", "stiffness_y_N_per_m", "stiffness along x, 1/C_xx [N/m]",
               "stiffness along y, 1/C_yy [N/m]", "stiffness along x and y (other directions free)")]
    colours = plt.cm.tab10(np.linspace(0, 1, 10))
    for ax, (cx, cy, lx, ly, title) in zip(axes, panels):
        for i, order in enumerate(orders):
            m = is_sample & (t["limb_order"] == order)
            ax.scatter(t[cx][m], t[cy][m], s=10, alpha=0.6, color=colours[i % 10],
                       label=f"order {order} ({m.sum()})")
        for k, (marker, label) in MARKERS.items():
            m = kind == k
            if m.any():
                ax.scatter(t[cx][m], t[cy][m], marker=marker, s=150, facecolor="none" if k != "max_stiffness_inverse_x"
                           else "gold", edgecolor="black", linewidth=1.4, zorder=5, label=label)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel(lx)
        ax.set_ylabel(ly)
        ax.set_title(title, fontsize=10)
        ax.grid(True, which="both", alpha=0.3)
    axes[1].axvspan(r["stiffness_x_N_per_m"]["least"], r["stiffness_x_N_per_m"]["greatest"], color="grey", alpha=0.07)
    axes[0].legend(title="limb order (stable samples)", fontsize=7, title_fontsize=8, loc="best", markerscale=0.6)
    p = r["pose"]
    fig.suptitle(f"Attainable stiffness at pose ({p[0]:g} m, {p[1]:g} m, {p[2]:g} rad), no load, n = {s['segments']}: "
                 f"{r['stable_samples']} stable samples; along x {r['stiffness_x_N_per_m']['ratio']:.0f}x, "
                 f"along y {r['stiffness_y_N_per_m']['ratio']:.0f}x", fontsize=10)
    save(fig, d, "variable_stiffness.png")


if __name__ == "__main__":
    main()
