#!/usr/bin/env python3
"""Variable stiffness at one pose (the paper's Fig. 2 and 6 in spirit).

For one platform pose, three input sets found by `ppcm inverse`:
  stiff     max-stiffness along x,
  nearest   nearest to the home inputs,
  soft      target-stiffness towards a soft lateral target,
each solved forward again (the round trip) and printed side by side with
its lateral stiffness K_xx. The redundancy is what makes these differ:
same pose, same (zero) load, different internal loading of the strips.

Usage: variable_stiffness.py [--ppcm build/bin/ppcm] [--pose x,y,phi] [--json]
Exit 1 if a solve fails or the stiffest and softest K_xx differ by less
than the factor asked (--min-ratio, default 10).
"""
import argparse
import json
import subprocess
import sys


def run(ppcm, args):
    r = subprocess.run([ppcm] + args + ["--json"], capture_output=True, text=True)
    if r.returncode == 2:
        sys.exit(f"ppcm refused {' '.join(args)}: {r.stderr.strip()}")
    return json.loads(r.stdout)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ppcm", default="build/bin/ppcm")
    ap.add_argument("--pose", default="0,0.23,0")
    ap.add_argument("--soft-target", default="100,0,0,0,20000,0,0,0,20",
                    help="K target of the soft set (row-major, N/m, N/rad, N m/rad)")
    ap.add_argument("--min-ratio", type=float, default=10.0)
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()

    sets = {
        "stiff": ["inverse", "--pose", a.pose, "--objective", "max-stiffness", "--direction", "1,0,0"],
        "nearest": ["inverse", "--pose", a.pose],
        "soft": ["inverse", "--pose", a.pose, "--objective", "target-stiffness", "--target-stiffness", a.soft_target],
    }
    results = {name: run(a.ppcm, args) for name, args in sets.items()}
    # A target the strips cannot reach still gives the closest input set
    # (status infeasible, meets_request false): that is the softest found.
    usable = {n: r for n, r in results.items() if r.get("inputs") and r.get("stiffness")}
    if a.json:
        print(json.dumps({n: {k: r.get(k) for k in ("status", "message", "inputs", "stiffness", "pose", "pose_error",
                                                      "stable", "objective")} for n, r in results.items()}))
    else:
        names = list(results)
        print(f"pose {a.pose} (x m, y m, phi rad), no load")
        print(f"{'':28}" + "".join(f"{n:>16}" for n in names))
        print(f"{'status':28}" + "".join(f"{results[n]['status']:>16}" for n in names))
        for i, label in enumerate(["q1 [m]", "psi1 [rad]", "q2 [m]", "psi2 [rad]", "q3 [m]", "psi3 [rad]"]):
            print(f"{label:28}" + "".join(f"{results[n]['inputs'][i]:16.4f}" if results[n].get("inputs") else f"{'-':>16}"
                                          for n in names))
        for (r, c), label in [((0, 0), "K_xx [N/m]"), ((1, 1), "K_yy [N/m]"), ((2, 2), "K_phiphi [N m/rad]")]:
            print(f"{label:28}" + "".join(f"{usable[n]['stiffness'][r][c]:16.4g}" if n in usable else f"{'-':>16}"
                                          for n in names))
        print(f"{'pose error [m, rad]':28}" + "".join(
            f"{max(abs(e) for e in results[n]['pose_error']):16.2g}" if results[n].get("pose_error") else f"{'-':>16}"
            for n in names))
    if not a.json:
        for n, r in results.items():
            if r["status"] != "converged" and n in usable:
                print(f"{n}: the request itself is not met ({r['message']}); the closest stable input set is shown")
    if len(usable) < 3:
        print("a set has no stiffness (see status)", file=sys.stderr)
        return 1
    kxx = [usable[n]["stiffness"][0][0] for n in usable]
    ratio = max(kxx) / min(kxx)
    if not a.json:
        print(f"stiffest / softest K_xx = {ratio:.1f} (asked >= {a.min_ratio})")
    return 0 if ratio >= a.min_ratio else 1


if __name__ == "__main__":
    sys.exit(main())
