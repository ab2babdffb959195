"""Figure of `ppcm experiment convergence`: the cantilever's tip errors
against the number of segments n, log-log, one colour per alpha = P L^2/EI.

Solid lines: the error against the Romberg-extrapolated reference (every
alpha, every quantity). Dotted lines with crosses: the error against the
published table (where it is tabulated), which levels off at the table's
rounding (the grey band, half a unit of its 5th decimal). The dashed black
line has slope -2. Writes convergence.png."""
import numpy as np

from plot_common import experiment_dir, plt, save, summary, table


def main():
    d = experiment_dir()
    s = summary(d)
    r = s["results"]
    t = table(d, "convergence")
    L = r["strip_length_m"]
    rounding = r["table_rounding"]
    alphas = sorted(set(t["alpha"]))
    colours = plt.cm.viridis(np.linspace(0, 0.85, len(alphas)))
    panels = [("deflection", "m", L), ("shortening", "m", L), ("tip_angle", "rad", 1.0)]
    fig, axes = plt.subplots(1, 3, figsize=(15, 5))
    for ax, (q, unit, scale) in zip(axes, panels):
        col_ref, col_tab = f"{q}_error_ref_{unit}", f"{q}_error_table_{unit}"
        for a, c in zip(alphas, colours):
            m = t["alpha"] == a
            n = t["segments"][m]
            e_ref = np.abs(t[col_ref][m])
            e_tab = np.abs(t[col_tab][m])
            fit = n <= n.max() / 2
            order = r["per_alpha"][alphas.index(a)][q]["order_vs_reference"]
            ax.loglog(n[fit], e_ref[fit], "o-", color=c, label=f"alpha {a:g}, vs reference (order {order:.3f})")
            ax.loglog(n[~fit], e_ref[~fit], "o", color=c, mfc="none")
            if np.isfinite(e_tab).any():
                ax.loglog(n, e_tab, "x:", color=c, label=f"alpha {a:g}, vs published table")
        n_all = np.array(sorted(set(t["segments"])))
        e0 = np.nanmax(np.abs(t[col_ref][t["segments"] == n_all[0]]))
        ax.loglog(n_all, 1.5 * e0 * (n_all / n_all[0]) ** -2.0, "k--", lw=1, label="slope -2")
        ax.axhspan(1e-30, rounding * scale, color="grey", alpha=0.15, label="published table rounding (5e-6 L or rad)")
        finite = np.abs(np.concatenate([t[col_ref], t[col_tab]]))
        finite = finite[np.isfinite(finite) & (finite > 0)]
        ax.set_ylim(finite.min() / 3, finite.max() * 3)
        ax.set_xlabel("segments n")
        ax.set_ylabel(f"|error| of the {({'tip_angle': 'tip angle'}).get(q, 'tip ' + q)} [{unit}]")
        ax.set_title({"tip_angle": "tip angle"}.get(q, f"tip {q}"), fontsize=10)
        ax.grid(True, which="both", alpha=0.3)
    axes[2].legend(fontsize=6.5, loc="lower left")
    fig.suptitle(f"Cantilever under a dead tip load (L = {L:g} m): discretisation error; reference = {r['reference']} "
                 f"(open circles: part of the reference, not fitted)", fontsize=10)
    save(fig, d, "convergence.png")


if __name__ == "__main__":
    main()
