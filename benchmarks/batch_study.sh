#!/usr/bin/env bash
# `ppcm batch forward` against one `ppcm forward` process per question:
# N neighbouring questions (a sweep of psi2 under a load), both wall times
# and their ratio, and the check that both gave the same answers.
#
#   benchmarks/batch_study.sh [PPCM_BINARY (build/bin/ppcm)] [N (1000)]
#
# Rows: the processes (one per line, the same values as flags), the batch
# as it runs by default (--warm verified), the batch with every line cold
# (--warm off: what one process saves alone) and with two threads.
set -euo pipefail
ppcm=${1:-build/bin/ppcm}
n=${2:-1000}
[ -x "$ppcm" ] || { echo "batch_study.sh: no ppcm binary at $ppcm" >&2; exit 2; }
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT

/usr/bin/python3 - "$n" "$dir" <<'PY'
import json, sys
n, d = int(sys.argv[1]), sys.argv[2]
with open(d + "/sweep.jsonl", "w") as q, open(d + "/args.txt", "w") as a:
    for k in range(n):
        psi2 = -0.3 + 0.6 * k / max(1, n - 1)
        u = [-0.06, 0.3, 0.0, psi2, 0.05, -0.2]
        q.write(json.dumps({"inputs": u, "load": [1, -2, 0.05]}) + "\n")
        a.write("--inputs " + ",".join(repr(v) for v in u) + " --load 1,-2,0.05\n")
PY

now() { date +%s.%N; }
t0=$(now)
while read -r args; do
  # shellcheck disable=SC2086
  "$ppcm" forward --json $args >> "$dir/processes.jsonl" || true
done < "$dir/args.txt"
t1=$(now)
"$ppcm" batch forward --input "$dir/sweep.jsonl" > "$dir/batch.jsonl" || true
t2=$(now)
"$ppcm" batch forward --warm off --input "$dir/sweep.jsonl" > "$dir/cold.jsonl" || true
t3=$(now)
"$ppcm" batch forward --jobs 2 --input "$dir/sweep.jsonl" > "$dir/jobs2.jsonl" || true
t4=$(now)

/usr/bin/python3 - "$dir" "$n" "$t0" "$t1" "$t2" "$t3" "$t4" <<'PY'
import json, sys
d, n = sys.argv[1], int(sys.argv[2])
t = [float(x) for x in sys.argv[3:]]
def load(name):
    with open(d + "/" + name) as f:
        return [json.loads(line) for line in f if line.strip()]
ref = load("processes.jsonl")
procs = t[1] - t[0]
print(f"{n} questions: a sweep of psi2 from -0.3 to 0.3 rad at inputs (-0.06, 0.3, 0, psi2, 0.05, -0.2), load (1, -2, 0.05)")
print(f"{'run':34s} {'wall s':>9s} {'ms/line':>8s} {'speed-up':>9s} {'warm':>5s} {'converged':>9s} {'max |d pose|':>12s} {'max |dK|/|K|':>12s}")
print(f"{'ppcm forward, one process each':34s} {procs:9.3f} {1e3 * procs / n:8.3f} {1.0:9.1f} {'-':>5s} "
      f"{sum(j['status'] == 'converged' for j in ref):9d} {'-':>12s} {'-':>12s}")
ok = True
for name, label, dt in (("batch.jsonl", "ppcm batch forward", t[2] - t[1]),
                        ("cold.jsonl", "ppcm batch forward --warm off", t[3] - t[2]),
                        ("jobs2.jsonl", "ppcm batch forward --jobs 2", t[4] - t[3])):
    out = load(name)
    dp = dk = 0.0
    same = len(out) == len(ref)
    for j, r in zip(out, ref):
        same = same and j["status"] == r["status"]
        if j["pose"] is None or r["pose"] is None:
            same = same and j["pose"] == r["pose"]
            continue
        dp = max(dp, max(abs(a - b) for a, b in zip(j["pose"], r["pose"])))
        kr = max(abs(v) for row in r["stiffness"] for v in row)
        dk = max(dk, max(abs(a - b) for ra, rb in zip(j["stiffness"], r["stiffness"]) for a, b in zip(ra, rb)) / kr)
    ok = ok and same and dp <= 1e-9 and dk <= 1e-9
    print(f"{label:34s} {dt:9.3f} {1e3 * dt / n:8.3f} {procs / dt:9.1f} {sum(j.get('warm', False) for j in out):5d} "
          f"{sum(j['status'] == 'converged' for j in out):9d} {dp:12.2e} {dk:12.2e}")
print("the batch answers are the processes' (statuses, poses and stiffness to 1e-9):", "yes" if ok else "NO")
PY
