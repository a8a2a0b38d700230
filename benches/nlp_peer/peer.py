#!/usr/bin/env python3
"""A local NLP peer for coplan (issue 9): the same constraints and the `length` objective,
solved by IPOPT through CasADi, started from coplan's own plan and window steps.

It answers: is coplan's plan a local optimum (objective ratio coplan / NLP, the NLP started from
coplan's plan), and how does coplan's whole-process time compare with the NLP's from a cold start
(straight lines; the same window steps, faces and separating planes, which a cold NLP user would
also have to fix; model building included)? Not part of CI; run by hand:

    python3 -m venv /tmp/peer && /tmp/peer/bin/pip install casadi
    cargo build --release
    /tmp/peer/bin/python benches/nlp_peer/peer.py --seeds 5            # generated corpus
    /tmp/peer/bin/python benches/nlp_peer/peer.py --scenario scenarios/warehouse_waypoints.toml

The NLP model (what an NLP user would write):
- speed: |x[j+1] - x[j]|^2 <= (vmax dt (1 - 1e-4))^2;
- boundary: every edge halfplane shrunk by the margin (box: per axis);
- obstacles: per straight segment and obstacle, both endpoints beyond one face (the most
  separating face at the start point) by the margin: the whole segment is outside;
- waypoints, co-observations, sensors at the step coplan used, tightened as coplan tightens
  (max(r - m, r/2)); a third solve takes the scenario as written (no margin, no tightening):
  the ratio coplan / that NLP is what coplan's tightening costs;
- reachability, for every interval between consecutive observations and every forbidden zone:
  a separating hyperplane with unit normal n (a variable) such that every vertex v of the zone
  has n.v >= h(n), h the support function of the ellipse with the interval's foci and semi-major
  a + margin: h(n) = n.c + sqrt((a+m)^2 - |x2-x1|^2/4 + ((x2-x1).n)^2/4); for a halfspace zone the
  normal is the zone's own; for a point zone the focal sum itself.
- objective: the sum over agents and steps of |x[j+1] - x[j]|^2 (coplan's `length`).
"""
import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
import time
import tomllib

import casadi as ca

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
COPLAN = os.path.join(ROOT, "target", "release", "coplan")
FAMILIES = ["corridor", "lanes", "patrol", "sensors", "passage", "drones3d",
            "fixed-windows", "wide-windows"]


def window_steps(w, dt, steps):
    lo = max(0, math.ceil(w[0] / dt - 1e-9))
    hi = min(steps, math.floor(w[1] / dt + 1e-9))
    return lo, hi


def polygon_faces(poly):
    """Outward (n, d) of a convex polygon in either orientation: inside is n.x <= d."""
    area = sum(poly[i][0] * poly[(i + 1) % len(poly)][1] - poly[(i + 1) % len(poly)][0] * poly[i][1]
               for i in range(len(poly)))
    pts = poly if area > 0 else poly[::-1]
    faces = []
    for i in range(len(pts)):
        a, b = pts[i], pts[(i + 1) % len(pts)]
        e = (b[0] - a[0], b[1] - a[1])
        ln = math.hypot(*e)
        n = (e[1] / ln, -e[0] / ln)
        faces.append((n, n[0] * a[0] + n[1] * a[1]))
    return faces


def box_faces(lo, hi):
    faces = []
    for k in range(len(lo)):
        n = [0.0] * len(lo)
        n[k] = 1.0
        faces.append((tuple(n), hi[k]))
        n = [0.0] * len(lo)
        n[k] = -1.0
        faces.append((tuple(n), -lo[k]))
    return faces


def zone_vertices(z, dim):
    if "polygon" in z:
        return [list(v) for v in z["polygon"]]
    if "box" in z:
        lo, hi = z["box"]["min"], z["box"]["max"]
        out = [[]]
        for k in range(dim):
            out = [v + [c] for v in out for c in (lo[k], hi[k])]
        return out
    if "point" in z:
        return [list(z["point"])]
    return None


def add(opti, c):
    """`add(opti, c)`, skipping a constraint between fixed points (start and goal)."""
    if isinstance(c, (ca.DM, bool, float, int)) or (hasattr(c, "is_constant") and c.is_constant()):
        return
    opti.subject_to(c)


def solve(scn, plan, cold=False, as_written=False):
    t_build = time.perf_counter()
    dim = len(scn["agents"][0]["start"])
    T, N = scn["time"]["horizon"], scn["time"]["steps"]
    dt = T / N
    vmax = scn["motion"]["vmax"]
    r_obs = scn.get("sensing", {}).get("observation_radius", 1.0)
    world = scn["world"]
    if "boundary" in world:
        b = world["boundary"]
        xs = [p[0] for p in b]
        ys = [p[1] for p in b]
        size = math.hypot(max(xs) - min(xs), max(ys) - min(ys))
        bfaces = polygon_faces(b)
    else:
        lo, hi = world["boundary_box"]["min"], world["boundary_box"]["max"]
        size = math.dist(lo, hi)
        bfaces = [f for f in box_faces(lo, hi) if dim == 3 or abs(f[0][2] if len(f[0]) > 2 else 0) == 0]
    # the margin coplan tightened by: the plan says (the scenario's, or less after a retry)
    used = plan.get("solver", {}).get("security_margin")
    margin = 0.0 if as_written else (used if used is not None else scn.get("security", {}).get("margin", 2e-5 * size))
    # coplan tightens a radius r to max(r - m, r/2); as written, nothing is tightened
    tight = (lambda r: r) if as_written else (lambda r: max(r - margin, 0.5 * r))
    names = [a["name"] for a in scn["agents"]]
    idx = {n: i for i, n in enumerate(names)}
    traj = {a["name"]: a["trajectory"] for a in plan["agents"]}
    opti = ca.Opti()
    X = []
    for i, a in enumerate(scn["agents"]):
        vmax_i = a.get("vmax", vmax)
        pts = []
        for j in range(N + 1):
            if j == 0:
                pts.append(ca.DM(a["start"]))
            elif j == N:
                pts.append(ca.DM(a["goal"]))
            else:
                v = opti.variable(dim)
                if cold:  # straight line from start to goal at constant speed
                    f = j / N
                    opti.set_initial(v, [a["start"][k] + f * (a["goal"][k] - a["start"][k]) for k in range(dim)])
                else:
                    opti.set_initial(v, traj[a["name"]][j])
                pts.append(v)
        X.append(pts)
        lim = (vmax_i * dt * (1.0 if as_written else 1 - 1e-4)) ** 2
        for j in range(N):
            d = pts[j + 1] - pts[j]
            add(opti, ca.dot(d, d) <= lim)
        for j in range(1, N):
            for n, dd in bfaces:
                add(opti, ca.dot(ca.DM(list(n)[:dim]), pts[j]) <= dd - margin)
    # obstacles: one separating face per segment, chosen at the start point
    for o in world.get("obstacles", []):
        faces = polygon_faces(o["polygon"]) if "polygon" in o else box_faces(o["box"]["min"], o["box"]["max"])
        for i, a in enumerate(scn["agents"]):
            t = traj[a["name"]]
            for j in range(N):
                p, q = t[j], t[j + 1]
                sep = lambda f: min(sum(f[0][k] * p[k] for k in range(dim)) - f[1],
                                    sum(f[0][k] * q[k] for k in range(dim)) - f[1])
                n, dd = max(faces, key=sep)
                if sep((n, dd)) > 1.0 + margin:
                    continue  # far: cannot be reached by a local step that keeps the rest
                for jj in (j, j + 1):
                    if 0 < jj < N:
                        add(opti, ca.dot(ca.DM(list(n)[:dim]), X[i][jj]) >= dd + margin)
    # observations at coplan's steps
    obs_steps = {n: {0, N} for n in names}
    claimed = plan.get("observations", [])
    used = set()
    for c in scn.get("schedule", []):
        a, b = c["agents"]
        lo_, hi_ = window_steps(c["window"], dt, N)
        step = next((o["step"] for k, o in enumerate(claimed)
                     if k not in used and o["agent"] == a and o["by"] == b and lo_ <= o["step"] <= hi_), None)
        if step is None:
            step = min(range(lo_, hi_ + 1), key=lambda j: math.dist(traj[a][j], traj[b][j]))
        for k, o in enumerate(claimed):
            if k not in used and o["step"] == step and {o["agent"], o["by"]} == {a, b}:
                used.add(k)
        d = X[idx[a]][step] - X[idx[b]][step]
        lim = tight(r_obs)
        add(opti, ca.dot(d, d) <= lim ** 2)
        obs_steps[a].add(step)
        obs_steps[b].add(step)
    for k, sen in enumerate(scn.get("sensors", [])):
        lo_, hi_ = window_steps(sen["window"], dt, N)
        for a in sen.get("agents", []):
            step = min(range(lo_, hi_ + 1), key=lambda j: math.dist(traj[a][j], sen["position"]))
            d = X[idx[a]][step] - ca.DM(sen["position"])
            lim = tight(sen["radius"])
            add(opti, ca.dot(d, d) <= lim ** 2)
            obs_steps[a].add(step)
    for w in scn.get("waypoints", []):
        lo_, hi_ = window_steps(w["window"], dt, N)
        a = w["agent"]
        step = min(range(lo_, hi_ + 1), key=lambda j: math.dist(traj[a][j], w["position"]))
        rad = w.get("radius", 1e-3 * size)
        d = X[idx[a]][step] - ca.DM(w["position"])
        add(opti, ca.dot(d, d) <= tight(rad) ** 2)
    # reachability
    for i, a in enumerate(scn["agents"]):
        vmax_i = a.get("vmax", vmax)
        steps = sorted(obs_steps[a["name"]])
        for j1, j2 in zip(steps, steps[1:]):
            am = vmax_i * (j2 - j1) * dt / 2 + margin
            x1, x2 = X[i][j1], X[i][j2]
            c = (x1 + x2) / 2
            e = x2 - x1
            for z in world.get("forbidden", []):
                if "halfspace" in z:
                    nn = z["halfspace"]["normal"]
                    ln = math.sqrt(sum(v * v for v in nn))
                    n = ca.DM([v / ln for v in nn])
                    h = ca.dot(n, c) + ca.sqrt(am ** 2 - ca.dot(e, e) / 4 + ca.dot(e, n) ** 2 / 4)
                    add(opti, h <= z["halfspace"]["offset"] / ln)
                    continue
                verts = zone_vertices(z, dim)
                if len(verts) == 1:
                    p = ca.DM(verts[0])
                    add(opti, ca.norm_2(p - x1) + ca.norm_2(p - x2) >= 2 * am)
                    continue
                n = opti.variable(dim)
                t = traj[a["name"]]
                cen = [(t[j1][k] + t[j2][k]) / 2 for k in range(dim)]
                zc = [sum(v[k] for v in verts) / len(verts) for k in range(dim)]
                g = [zc[k] - cen[k] for k in range(dim)]
                gl = math.sqrt(sum(v * v for v in g)) or 1.0
                opti.set_initial(n, [v / gl for v in g])
                add(opti, ca.dot(n, n) == 1)
                h = ca.dot(n, c) + ca.sqrt(ca.fmax(am ** 2 - ca.dot(e, e) / 4 + ca.dot(e, n) ** 2 / 4, 1e-12))
                for v in verts:
                    add(opti, ca.dot(n, ca.DM(v)) >= h)
    obj = 0
    for pts in X:
        for j in range(N):
            d = pts[j + 1] - pts[j]
            obj += ca.dot(d, d)
    opti.minimize(obj)
    opti.solver("ipopt", {"print_time": False}, {"print_level": 0, "tol": 1e-8, "max_iter": 3000})
    t0 = time.perf_counter()
    try:
        sol = opti.solve()
        status, value = "solved", float(sol.value(obj))
    except RuntimeError:
        status, value = opti.stats().get("return_status", "failed"), float("nan")
    now = time.perf_counter()
    return status, value, now - t0, now - t_build


def length(plan):
    total = 0.0
    for a in plan["agents"]:
        t = a["trajectory"]
        total += sum(sum((t[j + 1][k] - t[j][k]) ** 2 for k in range(len(t[0]))) for j in range(len(t) - 1))
    return total


def run(path, label):
    with tempfile.TemporaryDirectory() as d:
        out = os.path.join(d, "plan.json")
        t0 = time.perf_counter()
        p = subprocess.run([COPLAN, "plan", path, "-o", out, "--quiet"], capture_output=True, text=True)
        t_coplan = time.perf_counter() - t0
        if p.returncode != 0:
            return {"case": label, "coplan": "exit %d" % p.returncode}
        plan = json.load(open(out))
    scn = tomllib.load(open(path, "rb"))
    if scn.get("objective", {}).get("kind", "exploration") != "length":
        return {"case": label, "coplan": "skipped (exploration objective)"}
    status, value, t_nlp, _ = solve(scn, plan)
    cold_status, cold_value, _, t_cold = solve(scn, plan, cold=True)
    # the scenario as written: no margin, no tightened radius (from coplan's plan)
    written_status, written_value, _, _ = solve(scn, plan, as_written=True)
    return {"case": label, "coplan": "secure", "coplan_objective": length(plan), "coplan_s": t_coplan,
            "nlp_status": status, "nlp_objective": value, "nlp_s": t_nlp,
            "cold_status": cold_status, "cold_objective": cold_value, "cold_s": t_cold,
            "written_status": written_status, "written_objective": written_value}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--scenario", action="append", default=[])
    ap.add_argument("--families", help="comma-separated families (default: every length family)")
    ap.add_argument("--json", help="write the rows here")
    args = ap.parse_args()
    rows = []
    cases = [(s, os.path.basename(s)) for s in args.scenario]
    tmp = tempfile.mkdtemp()
    if not args.scenario:
        for fam in (args.families.split(",") if args.families else FAMILIES):
            for seed in range(args.seeds):
                path = os.path.join(tmp, f"{fam}-{seed}.toml")
                subprocess.run([COPLAN, "generate", fam, "--seed", str(seed), "-o", path], check=True)
                cases.append((path, f"{fam}-{seed}"))
    for path, label in cases:
        row = run(path, label)
        rows.append(row)
        print(json.dumps(row), flush=True)
    if args.json:
        json.dump(rows, open(args.json, "w"), indent=1)
    by_family = {}
    for r in rows:
        if "nlp_objective" in r and r["nlp_status"] == "solved":
            fam = r["case"].rsplit("-", 1)[0]
            by_family.setdefault(fam, []).append(r)
    print("\n| family | cases both solve | median coplan/NLP objective (NLP from coplan's plan) | max | cold NLP solved | median coplan/cold-NLP objective | median cold-NLP s / coplan s |")
    print("|---|---|---|---|---|---|---|")
    for fam, rs in by_family.items():
        ratios = sorted(r["coplan_objective"] / r["nlp_objective"] for r in rs)
        cold = [r for r in rs if r["cold_status"] == "solved"]
        cratio = sorted(r["coplan_objective"] / r["cold_objective"] for r in cold) or [float("nan")]
        times = sorted(r["cold_s"] / r["coplan_s"] for r in cold) or [float("nan")]
        print(f"| {fam} | {len(rs)} | {ratios[len(ratios)//2]:.6f} | {ratios[-1]:.6f} | {len(cold)} | {cratio[len(cratio)//2]:.4f} | {times[len(times)//2]:.1f} |")
    written = sorted(r["coplan_objective"] / r["written_objective"] for r in rows
                     if r.get("written_status") == "solved" and r["written_objective"] > 0)
    if written:
        q = lambda f: written[min(len(written) - 1, int(f * len(written)))]
        print(f"\ncoplan / NLP on the scenario as written (no margin, radii untightened; the NLP from coplan's plan and steps): "
              f"{len(written)} cases, median {q(0.5):.5f}, p90 {q(0.9):.5f}, max {written[-1]:.5f}")


if __name__ == "__main__":
    sys.exit(main())
