#!/usr/bin/env python3
"""Turn ppcm's benchmark output into tables, a plot and a floors check.

  report.py table BENCH.json              markdown: time per backend/start/n, ratio to newton
  report.py plot BENCH.json OUT.png [ANALYSIS.json]
                                          log-log time against n (needs matplotlib); with the
                                          analysis benchmarks' JSON a second panel for them
  report.py check BENCH.json STUDY.json FLOORS.json
                                          exit 1 when a ratio, a growth exponent or a success
                                          rate is beyond its floor

BENCH.json is Google Benchmark's --benchmark_out (format json) of
ppcm_forward_benchmarks; ANALYSIS.json the same of ppcm_analysis_benchmarks;
STUDY.json the --json of ppcm_convergence_study.
Ratios compare runs of the same file only: the machine is shared and noisy,
so absolute times from different runs mean little.
"""
import json
import sys
from collections import defaultdict


def load_runs(path):
    """{(backend, start): {n: row}} from the benchmark JSON. With repetitions,
    a row is the median of the repetitions' times, and its converged and
    same_equilibrium counters are the smallest over them (every repetition
    must have converged to the same equilibrium)."""
    with open(path) as f:
        data = json.load(f)
    reps = defaultdict(list)
    for b in data["benchmarks"]:
        if b.get("run_type", "iteration") != "iteration":
            continue
        _, backend, start, n = b["run_name" if "run_name" in b else "name"].split("/")[:4]
        reps[(backend, start, int(n))].append(b)
    runs = defaultdict(dict)
    for (backend, start, n), rows in reps.items():
        row = dict(rows[0])
        times = sorted(r["real_time"] for r in rows)
        row["real_time"] = times[len(times) // 2]
        row["repetitions"] = len(rows)
        for counter in ("converged", "same_equilibrium"):
            if counter in rows[0]:
                row[counter] = min(r.get(counter, 0) for r in rows)
        runs[(backend, start)][n] = row
    return data.get("context", {}), runs


def seconds(row):
    scale = {"ns": 1e-9, "us": 1e-6, "ms": 1e-3, "s": 1.0}[row.get("time_unit", "ns")]
    return row["real_time"] * scale


def growth_exponent(rows, lo, hi):
    """Least-squares slope of log(time) against log(n) over lo <= n <= hi,
    and the n it used."""
    import math
    ns = sorted(n for n in rows if lo <= n <= hi)
    if len(ns) < 2:
        return None, ns
    xs = [math.log(n) for n in ns]
    ys = [math.log(seconds(rows[n])) for n in ns]
    mx, my = sum(xs) / len(xs), sum(ys) / len(ys)
    slope = sum((x - mx) * (y - my) for x, y in zip(xs, ys)) / sum((x - mx) ** 2 for x in xs)
    return slope, ns


def ratio(runs, backend, start, n, reference="newton-dense"):
    """How many times faster than the reference (> 1: faster)."""
    ref = runs.get((reference, start), {}).get(n)
    row = runs.get((backend, start), {}).get(n)
    if ref is None or row is None:
        return None
    return seconds(ref) / seconds(row)


def table(path):
    context, runs = load_runs(path)
    ns = sorted({n for rows in runs.values() for n in rows})
    out = ["Times per solve; in brackets how many times newton's time in the same run "
           "(\"other\" = converged to another equilibrium, FAILED = did not converge).", "",
           "| backend | start | " + " | ".join(f"n = {n}" for n in ns) + " |",
           "|---|---|" + "---|" * len(ns)]
    for (backend, start) in sorted(runs):
        cells = []
        for n in ns:
            row = runs[(backend, start)].get(n)
            if row is None:
                cells.append("")
                continue
            t = seconds(row)
            text = f"{t * 1e3:.3g} ms" if t >= 1e-3 else f"{t * 1e6:.3g} us"
            r = ratio(runs, "newton", start, n, backend)  # newton's speed-up over this row
            if r is not None and backend != "newton":
                text += f" ({r:.3g}x)"
            if not row.get("same_equilibrium", 0):
                text += " FAILED" if not row.get("converged", 0) else " other"
            cells.append(text)
        out.append(f"| {backend} | {start} | " + " | ".join(cells) + " |")
    growth = []
    for (backend, start) in sorted(runs):
        slope, used = growth_exponent(runs[(backend, start)], 20, 640)
        if slope is not None and len(used) >= 3:
            growth.append(f"{backend} ({start}) n^{slope:.2f} over n = {used[0]}..{used[-1]}")
    if growth:
        out += ["", "Growth (least squares on log time against log n): " + "; ".join(growth) + "."]
    cpu = context.get("num_cpus"), context.get("mhz_per_cpu")
    out += ["", f"Machine: {cpu[0]} CPUs at {cpu[1]} MHz; {context.get('date', '')}."]
    print("\n".join(out))


def analysis_runs(path):
    """{kind: {n: seconds}} from ppcm_analysis_benchmarks' JSON: kind is
    the benchmark's name without the BM_ prefix (AnalysisStructured, ...)."""
    with open(path) as f:
        data = json.load(f)
    out = defaultdict(dict)
    for b in data["benchmarks"]:
        if b.get("run_type", "iteration") != "iteration":
            continue
        name, _, n = b["name"].partition("/")
        if not n:
            continue
        out[name.removeprefix("BM_")][int(n.split("/")[0])] = seconds(b)
    return out


def plot(path, png, analysis_path=None):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    _, runs = load_runs(path)
    panels = 2 if analysis_path else 1
    fig, axes = plt.subplots(1, panels, figsize=(7 * panels, 5.2), squeeze=False)
    ax = axes[0][0]
    for (backend, start), rows in sorted(runs.items()):
        if start != "warm":
            continue
        ns = sorted(rows)
        style = "o-" if backend == "newton" else ".-"
        ax.loglog(ns, [seconds(rows[n]) for n in ns], style, label=backend, lw=2.5 if backend == "newton" else 1.2)
    ns = sorted({n for rows in runs.values() for n in rows})
    ax.loglog(ns, [1e-6 * n for n in ns], "k:", label="~ n")
    ax.loglog(ns, [1e-8 * n ** 3 for n in ns], "k--", label="~ n^3")
    ax.set_xlabel("segments per strip n")
    ax.set_ylabel("time per forward solve [s] (warm start, 3 iterations)")
    ax.set_title("forward solve, every backend")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8, ncol=2)
    if analysis_path:
        ax = axes[0][1]
        labels = {"AnalysisStructured": "analysis, O(n) (chain_hessian)",
                  "AnalysisDense": "analysis, dense reference",
                  "ComplianceJacobianStructured": "C and dC/dy, O(n) (compliance_sensitivity)",
                  "ComplianceJacobianDense": "C and dC/dy, dense reference",
                  "ForwardWarmAndAnalysis": "warm newton solve + analysis"}
        for kind, rows in sorted(analysis_runs(analysis_path).items()):
            ns = sorted(rows)
            ax.loglog(ns, [rows[n] for n in ns], "o-", label=labels.get(kind, kind))
        ns = [20, 5120]
        ax.loglog(ns, [5e-7 * n for n in ns], "k:", label="~ n")
        ax.set_xlabel("segments per strip n")
        ax.set_ylabel("time per call [s]")
        ax.set_title("stiffness, compliance and stability analysis")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(png, dpi=120)


def check(bench_path, study_path, floors_path):
    _, runs = load_runs(bench_path)
    with open(floors_path) as f:
        floors = json.load(f)
    with open(study_path) as f:
        study = json.load(f)
    failures = []
    for floor in floors["speedups"]:
        against = floor.get("against", "newton-dense")
        r = ratio(runs, floor["backend"], floor["start"], floor["n"], against)
        label = f"{floor['backend']} vs {against} at n = {floor['n']} ({floor['start']})"
        rows = [runs.get((b, floor["start"]), {}).get(floor["n"]) for b in (floor["backend"], against)]
        bad = [b for b, row in zip((floor["backend"], against), rows)
               if row is not None and not (row.get("converged") == 1 and row.get("same_equilibrium") == 1)]
        if r is None:
            failures.append(f"{label}: not measured")
        elif bad:
            failures.append(f"{label}: {', '.join(bad)} did not converge to the same equilibrium in every repetition")
        elif min(row.get("repetitions", 1) for row in rows) < floors.get("repetitions", 1):
            failures.append(f"{label}: fewer than {floors['repetitions']} repetitions")
        elif r < floor["min"]:
            failures.append(f"{label}: {r:.3g}x, floor {floor['min']}x")
        else:
            print(f"ok   {label}: {r:.3g}x (floor {floor['min']}x)")
    for floor in floors.get("growth", []):
        rows = runs.get((floor["backend"], floor["start"]), {})
        slope, used = growth_exponent(rows, floor["from"], floor["to"])
        label = f"growth of {floor['backend']} ({floor['start']}) over n = {floor['from']}..{floor['to']}"
        bad = [n for n in used if not (rows[n].get("converged") == 1 and rows[n].get("same_equilibrium") == 1)]
        if slope is None or used[0] != floor["from"] or used[-1] != floor["to"]:
            failures.append(f"{label}: not measured at both ends (have n = {used})")
        elif bad:
            failures.append(f"{label}: did not converge to the same equilibrium at n = {bad}")
        elif slope > floor["max_exponent"]:
            failures.append(f"{label}: n^{slope:.2f}, floor n^{floor['max_exponent']}")
        else:
            print(f"ok   {label}: n^{slope:.2f} (floor n^{floor['max_exponent']})")
    rates = {row["backend"]: row for row in study["results"]}
    for key, what in (("success_rates", "success rate"), ("agreement_with_newton", "agreement with newton")):
        column = "success_rate" if key == "success_rates" else key
        for backend, minimum in floors.get(key, {}).items():
            row = rates.get(backend)
            if row is None:
                failures.append(f"{what} of {backend}: not measured")
            elif row[column] < minimum:
                failures.append(f"{what} of {backend}: {row[column]:.3f}, floor {minimum}")
            else:
                print(f"ok   {what} of {backend}: {row[column]:.3f} (floor {minimum})")
    for f in failures:
        print("FAIL " + f)
    return 1 if failures else 0


if __name__ == "__main__":
    if len(sys.argv) >= 3 and sys.argv[1] == "table":
        table(sys.argv[2])
    elif len(sys.argv) >= 4 and sys.argv[1] == "plot":
        plot(sys.argv[2], sys.argv[3], sys.argv[4] if len(sys.argv) >= 5 else None)
    elif len(sys.argv) >= 5 and sys.argv[1] == "check":
        sys.exit(check(sys.argv[2], sys.argv[3], sys.argv[4]))
    else:
        print(__doc__)
        sys.exit(2)
