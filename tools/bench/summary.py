"""Markdown table of bumper vs Pinocchio timings written by tools/bench/*side_by_side.sh:
OUT/bumper_R.json and OUT/pinocchio_R.json for R = 1..ROUNDS, {"median_ns": {name: ns}}.
Usage: summary.py OUT ROUNDS python|cpp  (median over rounds; ratio = bumper / Pinocchio)."""
import json, pathlib, statistics, sys

out, rounds, side = pathlib.Path(sys.argv[1]), int(sys.argv[2]), sys.argv[3]
b = [json.loads((out / f"bumper_{r}.json").read_text())["median_ns"] for r in range(1, rounds + 1)]
p = [json.loads((out / f"pinocchio_{r}.json").read_text()) for r in range(1, rounds + 1)]
ver = p[0]["pinocchio"]
p = [x["median_ns"] for x in p]
med = lambda xs, k: statistics.median(x[k] for x in xs)
rows = [("crba", "crba", "CRBA, M(q)"), ("rnea", "rnea", "RNEA"), ("nonlinear_effects", "nonlinear_effects", "nonlinear effects h = C v + g"),
        ("gravity", "gravity", "gravity g(q)"), ("coriolis_matrix", "coriolis_matrix", "Coriolis matrix C(q, v)"),
        ("jacobians", "jacobians", "joint Jacobians + 4 feet + 1 arm link frame Jacobians"),
        ("jacobians", "joint_jacobians_only", "same bumper work vs Pinocchio's computeJointJacobians alone")]
if side == "python":
    print(f"Pinocchio {ver} through its Python bindings (a Python call costs ~{med(p, 'python_call_overhead'):.0f} ns, included in its figures); "
          f"{rounds} alternating rounds, median of medians.\n")
    column = "Pinocchio (us)"
else:
    print(f"Pinocchio {ver} C++ (g++ -O3), {rounds} alternating rounds, median of medians.\n")
    column = "Pinocchio C++ (us)"
print(f"| algorithm (24-DoF anymal-kinova) | bumper (us) | {column} | bumper / Pinocchio |")
print("|---|---:|---:|---:|")
for ours, theirs, label in rows:
    bb, pp = med(b, ours), med(p, theirs)
    print(f"| {label} | {bb/1000:.2f} | {pp/1000:.2f} | {bb/pp:.2f} |")
