#!/usr/bin/env python3
"""The attainable stiffness at one pose: the (K_xx, K_yy) region per limb order.

Runs `ppcm stiffness-range --pose P --samples --json`: every stable
equilibrium of the sampled redundancy at the pose (all working modes), with
its Cartesian stiffness from the analysis. Plots K_yy against K_xx (log
axes), one colour per limb order, and marks the least and greatest K_xx and
K_yy the range reports. Writes stiffness_region.csv and stiffness_region.png
under --out.

The stiffness along x reported by the range is 1 / C_xx (the force per unit
displacement when the other directions are free); the plot shows the
diagonal entries K_xx, K_yy of K = C^-1 (displacement along x with the others
held), which are at least as large.

Usage: stiffness_region.py [--ppcm build/bin/ppcm] [--pose x,y,phi]
                           [--load fx,fy,mz] [--out DIR]
Exit 1 if the range does not answer or fewer than 10 stable samples exist.
"""
import argparse
import csv
import json
import os
import subprocess
import sys


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ppcm", default="build/bin/ppcm")
    ap.add_argument("--pose", default="0,0.2,0")
    ap.add_argument("--load", default="0,0,0")
    ap.add_argument("--out", default="build/experiments/stiffness_region")
    a = ap.parse_args()
    os.makedirs(a.out, exist_ok=True)

    r = subprocess.run([a.ppcm, "stiffness-range", "--pose", a.pose, "--load", a.load, "--samples", "--json"],
                       capture_output=True, text=True)
    if r.returncode == 2:
        sys.exit(f"ppcm refused the range: {r.stderr.strip()}")
    j = json.loads(r.stdout)
    samples = j.get("samples", [])
    print(f"stiffness-range: {j['status']}: {j['message']}; {len(samples)} stable samples")
    if j["status"] != "converged" or len(samples) < 10:
        return 1

    csv_path = os.path.join(a.out, "stiffness_region.csv")
    with open(csv_path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["limb_order", "bending", "q1_m", "psi1_rad", "q2_m", "psi2_rad", "q3_m", "psi3_rad",
                    "K_xx_N_per_m", "K_yy_N_per_m", "K_phiphi_Nm_per_rad"])
        for s in samples:
            K = s["stiffness"]
            w.writerow([s["limb_order"], "".join("+" if b > 0 else "-" for b in s["bending"])] + s["inputs"]
                       + [K[0][0], K[1][1], K[2][2]])

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    orders = sorted({s["limb_order"] for s in samples})
    fig, ax = plt.subplots(figsize=(7, 5.5))
    for order in orders:
        pts = [s["stiffness"] for s in samples if s["limb_order"] == order]
        ax.scatter([K[0][0] for K in pts], [K[1][1] for K in pts], s=14, alpha=0.7, label=f"order {order} ({len(pts)})")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("K_xx [N/m]")
    ax.set_ylabel("K_yy [N/m]")
    ax.set_title(f"Attainable stiffness at pose ({a.pose}) [m, m, rad], load ({a.load}) [N, N, N m]\n"
                 f"stable equilibria of the sampled redundancy, every working mode", fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(title="limb order (samples)", fontsize=8)
    fig.tight_layout()
    png_path = os.path.join(a.out, "stiffness_region.png")
    fig.savefig(png_path, dpi=120)
    x, y = j["directions"][0], j["directions"][1]
    print(f"1/C_xx range {x['min']:.4g} .. {x['max']:.4g} N/m, 1/C_yy range {y['min']:.4g} .. {y['max']:.4g} N/m")
    print(f"wrote {csv_path}\nwrote {png_path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
