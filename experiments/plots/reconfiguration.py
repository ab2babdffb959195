"""Figures of the reconfiguration experiment (the seed paper's Fig. 7).

reconfiguration_frames.png: one panel per key configuration of the plan
(the start and each step's end): the strips, the platform, the rail and the
drives, labelled with limb order, bending and phi.
reconfiguration_inputs.png: the six inputs and the stability margin along
the planned path against the path coordinate, step boundaries marked.
"""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from plot_common import experiment_dir, np, plt, save, summary, table  # noqa: E402

COLORS = ["tab:blue", "tab:orange", "tab:green"]


def bending_text(b):
    return ",".join("+1" if v > 0 else "-1" if v < 0 else "0" for v in b)


def frames_figure(d, s):
    w = table(d, "reconfiguration_waypoints")
    sh = table(d, "reconfiguration_shapes")
    keys = [i for i in range(len(w["frame"])) if w["kind"][i] in ("start", "target")]
    model = s.get("model", {})
    limits = model.get("limits", {}).get("prismatic", [-0.2, 0.2]) if isinstance(model, dict) else [-0.2, 0.2]
    if not (isinstance(limits, list) and len(limits) == 2):
        limits = [-0.2, 0.2]
    n = len(keys)
    fig, axes = plt.subplots(1, n, figsize=(3.2 * n, 3.9), sharey=True, squeeze=False)
    axes = axes[0]
    for ax, i in zip(axes, keys):
        frame = int(w["frame"][i])
        ax.plot(limits, [0, 0], color="0.3", lw=3, solid_capstyle="butt", zorder=1)
        tips = []
        for limb in (1, 2, 3):
            sel = (sh["frame"] == frame) & (sh["limb"] == limb)
            order = np.argsort(sh["node"][sel])
            x, y = sh["x_m"][sel][order], sh["y_m"][sel][order]
            b = int(w[f"bending{limb}"][i])
            ax.plot(x, y, color=COLORS[limb - 1], lw=1.8, label=f"strip {limb} ({'+1' if b > 0 else '-1' if b < 0 else '0'})")
            ax.plot(x[0], y[0], "s", color=COLORS[limb - 1], ms=8, mec="k", zorder=3)
            ax.annotate(str(limb), (x[0], y[0]), xytext=(0, -13), textcoords="offset points", ha="center", fontsize=8)
            tips.append((x[-1], y[-1]))
        tips = np.array(tips)
        ax.plot(tips[:, 0], tips[:, 1], color="k", lw=4, solid_capstyle="round", zorder=4)
        ax.plot(w["x_m"][i], w["y_m"][i], "o", color="w", mec="k", ms=5, zorder=5)
        bend = [int(w[f"bending{k}"][i]) for k in (1, 2, 3)]
        title = "start" if w["kind"][i] == "start" else f"after step {int(w['step'][i])}"
        ax.set_title(f"{title}\norder {w['limb_order'][i]}, bending {bending_text(bend)}\n"
                     f"phi = {w['phi_rad'][i]:+.2f} rad", fontsize=9)
        ax.set_aspect("equal")
        ax.set_xlim(limits[0] - 0.02, limits[1] + 0.02)
        ax.set_ylim(-0.03, 0.30)
        ax.set_xlabel("x [m]")
        ax.legend(loc="upper left", fontsize=6.5, framealpha=0.8)
    axes[0].set_ylabel("y [m]")
    fig.suptitle("Reconfiguration: strips, platform (black), rail and drives (squares); "
                 "bending per strip in the legend", fontsize=10)
    save(fig, d, "reconfiguration_frames.png")


def inputs_figure(d, s):
    p = table(d, "reconfiguration_path")
    c = p["path_coordinate"]
    steps = p["step"].astype(int)
    fig, (aq, ap, am) = plt.subplots(3, 1, figsize=(9, 8), sharex=True)
    for limb in (1, 2, 3):
        aq.plot(c, p[f"q{limb}_m"], color=COLORS[limb - 1], label=f"q{limb}")
        ap.plot(c, p[f"psi{limb}_rad"], color=COLORS[limb - 1], label=f"psi{limb}")
    am.plot(c, p["stability_margin_Nm_per_rad"], color="k", label="stability margin")
    am.plot(c, p["phi_rad"], color="tab:purple", ls="--", label="platform phi [rad]")
    am.axhline(0, color="r", lw=0.8)
    # Step boundaries, and where the limb order changes.
    starts = [c[np.argmax(steps == k)] for k in sorted(set(steps))]
    for ax in (aq, ap, am):
        for x0 in starts[1:]:
            ax.axvline(x0, color="0.4", ls=":", lw=1.2)
    order = p["limb_order"]
    for k in range(1, len(order)):
        if order[k] != order[k - 1]:
            aq.axvline(c[k], color="tab:red", lw=0.6, alpha=0.6)
            aq.text(c[k], 0.03, " " + order[k], transform=aq.get_xaxis_transform(), fontsize=7, color="tab:red",
                    rotation=90, va="bottom")
    ends = list(starts[1:]) + [c[-1]]
    for k, (a, b) in enumerate(zip(starts, ends)):
        aq.text((a + b) / 2, 1.02, f"step {k + 1}", transform=aq.get_xaxis_transform(), ha="center", fontsize=9)
    aq.set_ylabel("q [m]")
    ap.set_ylabel("psi [rad]")
    am.set_ylabel("margin [N m/rad]; phi [rad]")
    am.set_xlabel("path coordinate: arclength in the inputs (q in strip lengths, psi in rad)")
    aq.legend(loc="upper right", fontsize=8, ncol=3)
    ap.legend(loc="best", fontsize=8, ncol=3)
    am.legend(loc="lower left", fontsize=8)
    aq.set_title("Inputs along the planned path (dotted: step boundaries; red: limb-order changes)", fontsize=10,
                 pad=16)
    save(fig, d, "reconfiguration_inputs.png")


def main():
    d = experiment_dir()
    s = summary(d)
    frames_figure(d, s)
    inputs_figure(d, s)


if __name__ == "__main__":
    main()
