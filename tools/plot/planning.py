#!/usr/bin/python3
"""Planning figures from the JSON that `cropsim figures` and `cropsim plan` write.

  planning.py fig4 DATA.json OUT.png      heuristic paths to several goals (paper Figure 4)
  planning.py fig5 DATA.json OUT.png      navigation potential: surface + contour with path (Figure 5)
  planning.py fig6 DATA.json OUT.png      navigation-function paths, one stem obstacle (Figure 6)
  planning.py topview DATA.json OUT.png   top view of a `cropsim plan` scene and path

Run with /usr/bin/python3 (it has matplotlib). Axes are in metres.
"""
import json
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Circle  # noqa: E402

STEM = "#1b7a1b"
PLANT = "#7ccf7c"


def _goal_figure(d, title, heuristic):
    fig, ax = plt.subplots(figsize=(7.2, 6.4))
    sx, sy = d["stem"]["center"]
    if heuristic:
        ax.add_patch(Circle((sx, sy), d["entry_radius_m"], fill=False, color=STEM, lw=1.5,
                            ls="--", label=f"entry circle $r_e$ = {d['entry_radius_m']:.2f} m"))
    else:
        ax.add_patch(Circle((sx, sy), d["obstacle_radius_m"], color=PLANT, alpha=0.6,
                            label=f"stem obstacle, r = {d['obstacle_radius_m']:.3f} m"))
    colours = plt.cm.viridis(np.linspace(0, 0.9, len(d["paths"])))
    for i, (p, c) in enumerate(zip(d["paths"], colours)):
        if not p:
            continue
        p = np.asarray(p)
        ax.plot(p[:, 0], p[:, 1], color=c, lw=1.6, label="paths" if i == 0 else None)
    g = np.asarray(d["goals"])
    ax.plot(g[:, 0], g[:, 1], "D", color="red", ms=7, label="goals (fruit centres)")
    ax.plot([sx], [sy], "o", color=STEM, ms=8, label="stem centre")
    ax.plot([d["start"][0]], [d["start"][1]], "D", color="green", mec="black", ms=8, label="start")
    ax.set_aspect("equal")
    if "view" in d:  # the same limits for Figures 4 and 6
        ax.set_xlim(d["view"][0], d["view"][1])
        ax.set_ylim(d["view"][2], d["view"][3])
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(loc="upper left", fontsize=8)
    return fig


def fig4(d, out):
    title = (f"Heuristic planner: paths to several goals\n($r_e$ = {d['entry_radius_m']} m, "
             f"$s_a$ = {d['s_a']}, $s_e$ = {d['s_e']}, L = 1 m)")
    _goal_figure(d, title, True).savefig(out, dpi=130, bbox_inches="tight")


def fig6(d, out):
    title = f"Navigation-function planner: paths to the same goals\n(one stem obstacle, $\\kappa$ = {d['kappa']})"
    _goal_figure(d, title, False).savefig(out, dpi=130, bbox_inches="tight")


def fig5(d, out):
    x = np.asarray(d["grid"]["x"])
    y = np.asarray(d["grid"]["y"])
    phi = np.asarray(d["grid"]["phi"])
    X, Y = np.meshgrid(x, y)
    path = np.asarray(d["path"])
    fig = plt.figure(figsize=(13, 5.8))
    ax3 = fig.add_subplot(1, 2, 1, projection="3d")
    b = d["bound"]
    outside = (X - b["center"][0]) ** 2 + (Y - b["center"][1]) ** 2 > b["radius"] ** 2
    ax3.plot_surface(X, Y, np.where(outside, np.nan, phi), cmap="viridis", rstride=2, cstride=2,
                     linewidth=0, antialiased=True, vmin=0, vmax=1)
    ax3.set_xlabel("x [m]")
    ax3.set_ylabel("y [m]")
    ax3.set_zlabel(r"$\varphi$")
    ax3.set_title(f"Navigation potential $\\varphi(x)$ ($\\kappa$ = {d['kappa']})")
    ax3.view_init(elev=35, azim=-120)
    ax = fig.add_subplot(1, 2, 2)
    # φ crowds towards 1 near the obstacles: add levels geometrically close to 1 to show them.
    levels = np.unique(np.concatenate([np.linspace(0.02, 0.9, 15), 1 - np.geomspace(0.08, 1e-4, 10)]))
    cs = ax.contour(X, Y, phi, levels=levels, cmap="viridis", linewidths=0.8)
    fig.colorbar(cs, ax=ax, label=r"$\varphi$")
    ax.add_patch(Circle(tuple(b["center"]), b["radius"], fill=False, color="black", lw=1.0, label="bounding sphere"))
    for i, o in enumerate(d["obstacles"]):
        ax.add_patch(Circle(tuple(o["center"]), o["radius"], fill=False, color="green", lw=2,
                            label="obstacles" if i == 0 else None))
    ax.plot(path[:, 0], path[:, 1], "k-", lw=1.8, label=f"steepest-descent path ({d['status']})")
    ax.plot([d["start"][0]], [d["start"][1]], "D", color="green", mec="black", ms=9, label="start")
    ax.plot([d["goal"][0]], [d["goal"][1]], "D", color="red", ms=9, label="goal")
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title("Contour plot with obstacles and path")
    ax.legend(loc="lower right", fontsize=8)
    fig.suptitle("Navigation function on a 2-D sphere world with three obstacles")
    fig.savefig(out, dpi=120, bbox_inches="tight")


def topview(d, out):
    s = d["scene"]
    fig, ax = plt.subplots(figsize=(8, 7))
    sx, sy = s["stem"]["center"]
    if d["planner"] == "heuristic":
        ax.add_patch(Circle((sx, sy), d["entry_radius_m"], fill=False, color=STEM, ls="--",
                            label=f"entry circle $r_e$ = {d['entry_radius_m']:.2f} m"))
    if "navfn_stem_radius_m" in d:
        ax.add_patch(Circle((sx, sy), d["navfn_stem_radius_m"], color=PLANT, alpha=0.5, label="navfn stem obstacle"))
    for i, o in enumerate(s["obstacles"]):
        ax.add_patch(Circle(tuple(o["center"]), max(o["radius"], 0.004), color="olive", alpha=0.7,
                            label="other stems / fruits (at fruit height)" if i == 0 else None))
    fx, fy = s["fruit"]["center"][:2]
    ax.add_patch(Circle((fx, fy), s["fruit"]["radius"], color="red", alpha=0.25, label="target fruit"))
    ax.plot([sx], [sy], "o", color=STEM, ms=8, label="stem centre")
    for k, snap in enumerate(d.get("arm_snapshots", [])):
        p = np.asarray(snap["points"])
        ax.plot(p[:, 0], p[:, 1], "-o", color="0.55", ms=2.5, lw=2, alpha=0.35 + 0.1 * k,
                label="arm (frame origins)" if k == 0 else None)
    if "descent_iterates" in d:
        it = np.asarray(d["descent_iterates"])
        ax.plot(it[:, 0], it[:, 1], ".", color="0.3", ms=2, label="descent iterates")
    if "planar_path" in d:
        p = np.asarray(d["planar_path"])
        ax.plot(p[:, 0], p[:, 1], "-", color="red", lw=2, label="TCP path")
    ax.plot([s["start"][0]], [s["start"][1]], "D", color="green", mec="black", ms=8, label="start")
    ax.plot([fx], [fy], "D", color="red", ms=8, label="goal")
    ax.plot([0], [0], "s", color="black", ms=8, label="robot base")
    m = d["metrics"]
    feas = d["feasibility"]
    ax.set_title(f"{d['planner']} planner on {d['scene_file'].split('/')[-1]}: {d['status']}, "
                 f"{'feasible' if feas['feasible'] else 'infeasible'}\n"
                 f"length {m['path_length_m']:.3f} m, duration {m['duration_s']:.2f} s, "
                 f"min stem distance before grasp {m['min_stem_distance_before_grasp_m']:.3f} m", fontsize=10)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m] (robot base frame)")
    ax.set_ylabel("y [m]")
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=7)
    fig.savefig(out, dpi=130, bbox_inches="tight")


def main():
    if len(sys.argv) != 4 or sys.argv[1] not in ("fig4", "fig5", "fig6", "topview"):
        sys.exit(__doc__)
    with open(sys.argv[2]) as f:
        d = json.load(f)
    globals()[sys.argv[1]](d, sys.argv[3])


if __name__ == "__main__":
    main()
