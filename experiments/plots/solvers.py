"""Figure of `ppcm experiment solvers`: per forward backend, the success
rate and the agreement with newton (left), and the median and 90th
percentile time of a solve relative to newton's median on the same samples
(right, log axis). Writes solvers.png."""
import numpy as np

from plot_common import experiment_dir, plt, save, summary, table


def main():
    d = experiment_dir()
    s = summary(d)
    t = table(d, "solvers")
    names = list(t["backend"])
    x = np.arange(len(names))
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(14, 5))
    w = 0.38
    a1.bar(x - w / 2, 100 * t["success_rate"], w, label="converged (stable equilibrium)")
    a1.bar(x + w / 2, 100 * np.nan_to_num(t["agreement_rate"]), w, label="same equilibrium as newton (where both converged)")
    labels = [f"{n}\n({int(k)} samples)" for n, k in zip(names, t["samples"])]
    a1.set_xticks(x, labels, fontsize=7, rotation=35, ha="right")
    a1.set_ylabel("share of the samples [%]")
    lo = min(100 * np.nanmin(t["success_rate"]), 100 * np.nanmin(np.nan_to_num(t["agreement_rate"], nan=1.0)))
    a1.set_ylim(max(0, lo - 10), 101)
    a1.legend(fontsize=8, loc="lower left")
    a1.set_title("success and agreement with newton", fontsize=10)
    ratio = t["time_ratio_to_newton"]
    p90 = t["p90_time_s"] / t["newton_median_time_s"]
    a2.bar(x, ratio, 0.6, color="tab:green", label="median time / newton's median")
    a2.scatter(x, p90, marker="_", s=300, color="black", label="90th percentile / newton's median")
    for i in range(len(names)):
        a2.text(x[i], ratio[i] * 1.1, f"{ratio[i]:.3g}x\n{1e3 * t['median_time_s'][i]:.3g} ms", ha="center",
                va="bottom", fontsize=7)
    a2.set_yscale("log")
    a2.set_ylim(0.3, max(np.nanmax(p90), np.nanmax(ratio)) * 6)
    a2.set_xticks(x, labels, fontsize=7, rotation=35, ha="right")
    a2.set_ylabel("time of a solve / newton's median time [1]")
    a2.legend(fontsize=8, loc="upper left")
    a2.set_title("time relative to newton, same samples, same run", fontsize=10)
    r = s["results"]
    fig.suptitle(f"Forward backends, n = {s['segments']}, {r['samples']} seeded random inputs within the limits "
                 f"(continuation from straight), {s['jobs']} thread(s) for the thread-safe ones", fontsize=10)
    save(fig, d, "solvers.png")


if __name__ == "__main__":
    main()
