#!/usr/bin/env python3
"""Fit Alder, Hoover & Young's high-density form Z = 2/alpha + C0 + C1*alpha, alpha = nu_cp/nu - 1,
to the crystal-start states of `helfand eos run --start crystal` folders, by weighted least
squares (Z - 2/alpha is linear in C0, C1; weights 1/stderr^2), over nu >= --from, and print each
state's Z beside the fit's and AHY's (C0 = 1.90 +- 0.01, C1 = 0.67 +- 0.07; JCP 49, 3688 (1968)).

usage: solid_branch_fit.py [--from NU] DIR [DIR ...]   (plain Python 3, no packages)
"""
import glob, json, math, os, sys

NU_CP = math.pi / (2 * math.sqrt(3))
args = sys.argv[1:]
nu_from = 0.78
if args[:1] == ["--from"]:
    nu_from, args = float(args[1]), args[2:]
states = []
for d in args:
    for p in sorted(glob.glob(os.path.join(d, "states", "*.json"))):
        s = json.load(open(p))
        if s.get("start") == "crystal":
            states.append(s)
states.sort(key=lambda s: (s["n"], s["nu"]))
alpha = lambda nu: NU_CP / nu - 1
fit = [s for s in states if s["nu"] >= nu_from - 1e-12]
if len(fit) < 3:
    sys.exit(f"need at least 3 crystal states at nu >= {nu_from}, got {len(fit)}")
# weighted least squares of y = Z - 2/alpha on (1, alpha)
sw = sx = sxx = sy = sxy = 0.0
for s in fit:
    a, w = alpha(s["nu"]), 1 / s["z_stderr"] ** 2
    y = s["z"] - 2 / a
    sw, sx, sxx, sy, sxy = sw + w, sx + w * a, sxx + w * a * a, sy + w * y, sxy + w * a * y
det = sw * sxx - sx * sx
c0, c1 = (sxx * sy - sx * sxy) / det, (sw * sxy - sx * sy) / det
se0, se1 = math.sqrt(sxx / det), math.sqrt(sw / det)
chi2 = sum(((s["z"] - 2 / alpha(s["nu"]) - c0 - c1 * alpha(s["nu"])) / s["z_stderr"]) ** 2 for s in fit)
dof = len(fit) - 2
birge = math.sqrt(max(chi2 / dof, 1.0)) if dof > 0 else float("nan")
print(f"fit over {len(fit)} crystal states at nu >= {nu_from} (N = {sorted({s['n'] for s in fit})}):")
print(f"  C0 = {c0:.4f} +- {se0 * birge:.4f}, C1 = {c1:.4f} +- {se1 * birge:.4f}, chi2 = {chi2:.1f} for {dof} dof"
      f" (errors x sqrt(chi2/dof) = {birge:.2f} when > 1); AHY: C0 = 1.90 +- 0.01, C1 = 0.67 +- 0.07")
print(f"{'N':>6} {'nu':>6} {'Z':>9} {'+-':>7} {'Z_fit':>9} {'ours/fit':>9} {'Z_AHY':>9} {'ours/AHY':>9}")
for s in states:
    a = alpha(s["nu"])
    zf, za = 2 / a + c0 + c1 * a, 2 / a + 1.90 + 0.67 * a
    print(f"{s['n']:>6} {s['nu']:>6.3f} {s['z']:>9.4f} {s['z_stderr']:>7.4f} {zf:>9.4f} "
          f"{100 * (s['z'] / zf - 1):>+8.2f}% {za:>9.4f} {100 * (s['z'] / za - 1):>+8.2f}%")
