"""matplotlib drawing of a plan (``Plan.plot``): the scenario's geometry, the trajectories, the
co-observations and the reachability ellipses the verifier computed for this plan."""

from __future__ import annotations

import numpy as np

_ZONE_COLOUR = "#d62728"
_OBSTACLE_COLOUR = "#7f7f7f"


def _halfspace_polygon(normal, offset, lo, hi):
    """The part of the box [lo, hi] inside {p : n·p ≥ d} (Sutherland-Hodgman on one edge)."""
    box = [(lo[0], lo[1]), (hi[0], lo[1]), (hi[0], hi[1]), (lo[0], hi[1])]
    n = np.asarray(normal[:2], dtype=float)
    inside = [float(np.dot(n, p)) - offset >= 0 for p in box]
    out = []
    for i, p in enumerate(box):
        q = box[(i + 1) % len(box)]
        if inside[i]:
            out.append(p)
        if inside[i] != inside[(i + 1) % len(box)]:
            gp, gq = float(np.dot(n, p)) - offset, float(np.dot(n, q)) - offset
            t = gp / (gp - gq)
            out.append((p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])))
    return out


def agent_colour(i: int):
    """Agent ``i``'s colour, distinct for every agent (as coplan's own figures): ``tab10`` for
    the first ten, then hues a golden angle apart at two lightnesses."""
    import colorsys

    import matplotlib.pyplot as plt

    if i < 10:
        return plt.cm.tab10(i)
    k = i - 10
    hue = ((k * 137.507764 + 15.0) % 360.0) / 360.0
    return colorsys.hls_to_rgb(hue, 0.38 if k % 2 == 0 else 0.55, 0.7)


def _draw_zone(ax, zone, lo, hi, colour, alpha, label, edge="none"):
    from matplotlib.patches import Polygon, Rectangle

    kind = zone["kind"]
    if kind == "point":
        x, y = zone["point"][:2]
        ax.plot([x], [y], marker="X", color=colour, markersize=9, linestyle="none", label=label)
    elif kind == "polygon":
        ax.add_patch(Polygon(zone["vertices"], closed=True, fc=colour, ec=edge, alpha=alpha, label=label))
    elif kind == "box":
        (x0, y0), (x1, y1) = zone["min"][:2], zone["max"][:2]
        ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, fc=colour, ec=edge, alpha=alpha, label=label))
    elif kind == "halfspace":
        pts = _halfspace_polygon(zone["normal"], zone["offset"], lo, hi)
        if len(pts) >= 3:
            ax.add_patch(Polygon(pts, closed=True, fc=colour, alpha=alpha, label=label))


def _bounds(geometry):
    b = geometry["boundary"]
    if b["kind"] == "box":
        return np.asarray(b["min"][:2], float), np.asarray(b["max"][:2], float)
    v = np.asarray(b["vertices"], float)
    return v.min(axis=0), v.max(axis=0)


def _draw_ellipses(ax, plan, colours):
    from matplotlib.patches import Ellipse

    names = plan.agents
    labelled = False
    for iv in plan.data.get("reachability", []):
        f1 = np.asarray(iv["foci"][0][:2], float)
        f2 = np.asarray(iv["foci"][1][:2], float)
        a = float(iv["semi_major"])
        c = float(np.linalg.norm(f2 - f1)) / 2
        b = float(np.sqrt(max(a * a - c * c, 0.0)))
        centre = (f1 + f2) / 2
        angle = float(np.degrees(np.arctan2(f2[1] - f1[1], f2[0] - f1[0])))
        colour = colours[names.index(iv["agent"])] if iv["agent"] in names else "k"
        ax.add_patch(
            Ellipse(
                centre, 2 * a, 2 * b, angle=angle, fill=False, ec=colour, lw=0.8, alpha=0.6,
                ls="--", label=None if labelled else "reachable between observations",
            )
        )
        labelled = True


def _draw_observations(ax, plan):
    tr = plan.trajectories
    index = {n: i for i, n in enumerate(plan.agents)}
    seen = set()
    labelled = False
    for o in plan.observations:
        a, by, j = o["agent"], o["by"], o["step"]
        if by not in index or a not in index:
            continue
        key = (min(a, by), max(a, by), j)
        if key in seen:
            continue
        seen.add(key)
        p, q = tr[index[a], j, :2], tr[index[by], j, :2]
        ax.plot(
            [p[0], q[0]], [p[1], q[1]], color="k", lw=1.0, ls=":",
            label=None if labelled else "co-observation",
        )
        labelled = True


def plot_plan(plan, ax=None, *, ellipses=True, observations=True):
    """See :meth:`coplan.Plan.plot`."""
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle

    own_figure = ax is None
    if own_figure:
        fig, ax = plt.subplots(figsize=(8.5, 7))
        fig.subplots_adjust(left=0.08, right=0.72)  # room for the legend on the right
    g = plan.scenario.geometry
    lo, hi = _bounds(g)
    pad = 0.05 * float(np.max(hi - lo))
    _draw_zone(ax, g["boundary"], lo, hi, "none", 1.0, None, edge="k")
    for k, z in enumerate(g["obstacles"]):
        _draw_zone(ax, z["zone"], lo, hi, _OBSTACLE_COLOUR, 0.6, "obstacle" if k == 0 else None)
    for k, z in enumerate(g["forbidden"]):
        _draw_zone(ax, z["zone"], lo, hi, _ZONE_COLOUR, 0.25, "forbidden zone" if k == 0 else None)
    limits = g.get("centre_limits")
    if limits:
        # with [motion] radius: where the robots' centres may go, dashed over the walls as written
        label = f"centres' limit (r = {limits['radius']:g} m)"
        for k, z in enumerate([limits["boundary"]] + [o["zone"] for o in limits["obstacles"]]):
            _draw_zone(ax, z, lo, hi, "none", 1.0, label if k == 0 else None, edge="#555")
            if ax.patches:
                ax.patches[-1].set_linestyle("--")
                ax.patches[-1].set_linewidth(0.8)
    _zone_names(ax, g)
    colours = [agent_colour(i) for i in range(len(plan.agents))]
    if ellipses:
        _draw_ellipses(ax, plan, colours)
    if observations:
        _draw_observations(ax, plan)
    for i, name in enumerate(plan.agents):
        t = plan.trajectories[i]
        ax.plot(t[:, 0], t[:, 1], "-", color=colours[i], lw=1.8, label=name)
        ax.plot(t[0, 0], t[0, 1], "o", color=colours[i])
        ax.plot(t[-1, 0], t[-1, 1], "*", color=colours[i], markersize=11)
    for w in g["waypoints"]:
        x, y = w["position"][:2]
        ax.add_patch(Circle((x, y), w["radius"], fill=False, ec="k", lw=0.8, ls="-."))
    for sensor in g["sensors"]:
        x, y = sensor["position"][:2]
        ax.plot([x], [y], "s", color="#9467bd")
        ax.annotate(sensor["name"], (x, y), textcoords="offset points", xytext=(4, 4), fontsize=8)
    ax.set_xlim(lo[0] - pad, hi[0] + pad)
    ax.set_ylim(lo[1] - pad, hi[1] + pad)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(f"{plan.scenario.name}: {plan.verdict}")
    if own_figure:
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)
    else:
        # the caller's axes (a subplot among others): the legend stays inside them
        ax.legend(loc="best", fontsize=7, framealpha=0.8)
    return ax


def _zone_names(ax, g, most=40):
    """Each obstacle's and forbidden zone's name at its centre (the first ``most``; one name per
    outline, not per convex part)."""
    seen = set()
    for kind, colour in (("obstacles", "#333"), ("forbidden", "#a63603")):
        for z in g[kind]:
            name = z["name"].split("#")[0]
            if name in seen or len(seen) >= most:
                continue
            centre = _zone_centre(z["zone"])
            if centre is None:
                continue
            seen.add(name)
            ax.annotate(name, centre, ha="center", va="center", fontsize=7, color=colour)


def _zone_centre(zone):
    if zone["kind"] == "point":
        return tuple(zone["point"][:2])
    if zone["kind"] == "polygon":
        v = np.asarray(zone["vertices"], dtype=float)[:, :2]
        return tuple(v.mean(axis=0))
    if zone["kind"] == "box":
        return tuple((np.asarray(zone["min"][:2]) + np.asarray(zone["max"][:2])) / 2)
    return None
