"""Figures 1–5 of the paper, regenerated from our runs. The only module that imports matplotlib."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Circle, Ellipse  # noqa: E402

from papf.pipeline.scenarios import get_scenario  # noqa: E402
from papf.planning import collision_probability  # noqa: E402
from papf.planning.potentials import paper_repulsion, probability_potential  # noqa: E402

CONFIDENCE = (0.683, 0.95)  # the paper's α for the solid and dashed ellipses
SNAPSHOTS_S = (12.0, 20.0)  # Fig. 4b/4c


def save_figure(fig, path, dpi=120):
    """Lay out, write and close ``fig``; returns ``path``."""
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path


def _ellipse(ax, mean, cov, alpha, **style):
    evals, evecs = np.linalg.eigh(np.asarray(cov))
    scale = np.sqrt(-2.0 * np.log1p(-alpha))  # χ²₂ quantile, radius in σ units
    width, height = 2 * scale * np.sqrt(evals[::-1])
    angle = np.degrees(np.arctan2(evecs[1, 1], evecs[0, 1]))
    ax.add_patch(Ellipse(mean, width, height, angle=angle, fill=False, **style))


def _obstacles(ax, scenario):
    for i, obstacle in enumerate(scenario.obstacles, start=1):
        _ellipse(ax, obstacle.mean, obstacle.cov, CONFIDENCE[0], color="tab:blue", lw=1.5)
        _ellipse(ax, obstacle.mean, obstacle.cov, CONFIDENCE[1], color="tab:blue", lw=1.2, ls="--")
        ax.plot(*obstacle.mean, "b+")
        ax.annotate(f"O{i}", obstacle.mean, textcoords="offset points", xytext=(6, 6), color="tab:blue")


def potential_field(path: Path, *, mean=(5.0, 7.0), cov=((2.0, 1.0), (1.0, 4.0)), radius=10.0, eta_p=20.0):
    """Fig. 1: U_p = −η_p ln(1 − p) of one obstacle over the plane, with the repulsion of
    eq. (16) as arrows."""
    mean, cov = np.asarray(mean), np.asarray(cov)
    xs, ys = np.linspace(-15, 25, 241), np.linspace(-13, 27, 241)
    gx, gy = np.meshgrid(xs, ys)
    rel = mean - np.stack([gx, gy], axis=-1)
    q = collision_probability(rel, cov, radius, complement=True)
    potential = probability_potential(None, eta_p, q=q)
    fig, ax = plt.subplots(figsize=(6.4, 5.4))
    mesh = ax.pcolormesh(gx, gy, potential, shading="auto", cmap="viridis")
    fig.colorbar(mesh, ax=ax, label=r"$U_p = -\eta_p \ln(1-p)$")
    ax.contour(gx, gy, 1 - q, levels=[0.1, 0.5, 0.9], colors="white", linewidths=0.8)
    ax_, ay_ = np.meshgrid(np.linspace(-13, 23, 13), np.linspace(-11, 25, 13))
    points = np.stack([ax_.ravel(), ay_.ravel()], axis=-1)
    forces = np.array([
        paper_repulsion(pt, mean[None], cov[None],
                        *_p_q(mean - pt, cov, radius), eta_p)[0] for pt in points
    ])
    norm = np.hypot(forces[:, 0], forces[:, 1])
    unit = forces / np.where(norm > 0, norm, 1.0)[:, None]
    ax.quiver(points[:, 0], points[:, 1], unit[:, 0], unit[:, 1], color="white", alpha=0.8, scale=25)
    _ellipse(ax, mean, cov, CONFIDENCE[0], color="red", lw=1.2)
    ax.set(title=r"Fig. 1: $\mu_0=(5,7)$, $\Sigma_0=[2\ 1;1\ 4]$, $R_s=10$ m (white: p = 0.1, 0.5, 0.9)",
           xlabel="x [m]", ylabel="y [m]", aspect="equal")
    ax.title.set_fontsize(9)
    save_figure(fig, path)


def _p_q(rel, cov, radius):
    p = collision_probability(rel[None], cov[None], radius)
    q = collision_probability(rel[None], cov[None], radius, complement=True)
    return p, q


def paths(path: Path, runs, steps, case: str, title: str, *, snapshots=()):
    """Figs. 2 and 4: the PAPF path with heading arrows, every APF run (their spread),
    and the obstacles' 68.3 % (solid) and 95 % (dashed) ellipses."""
    scenario = get_scenario(case)
    fig, ax = plt.subplots(figsize=(6.2, 6.2))
    _obstacles(ax, scenario)
    mine = runs[runs["scenario"] == case]
    for _, run in mine[mine["planner"] == "apf"].iterrows():
        s = steps[steps["run_id"] == run["run_id"]]
        ax.plot(s["x"], s["y"], ":", color="tab:red", lw=0.8, alpha=0.45)
    ax.plot([], [], ":", color="tab:red", label=f"APF ({(mine['planner'] == 'apf').sum()} seeds)")
    for planner, style in (("papf", dict(color="tab:red", lw=2.0)), ("papf-exact", dict(color="tab:green", lw=1.2, ls="--"))):
        for _, run in mine[mine["planner"] == planner].iterrows():
            s = steps[steps["run_id"] == run["run_id"]]
            ax.plot(s["x"], s["y"], label="PAPF" if planner == "papf" else "PAPF, exact gradient (ours)", **style)
            if planner == "papf":
                every = s.iloc[::25].dropna(subset=["heading_command"])
                ax.quiver(every["x"], every["y"], np.cos(every["heading_command"]), np.sin(every["heading_command"]),
                          color="black", scale=28, width=0.004)
                for t_snap in snapshots:
                    row = s.iloc[int(np.argmin(np.abs(s["t"] - t_snap)))]
                    ax.add_patch(Circle((row["x"], row["y"]), scenario.danger_radius, fill=False, color="gray", lw=0.8))
                    ax.annotate(f"t = {t_snap:g} s", (row["x"], row["y"]), textcoords="offset points", xytext=(8, -12), fontsize=8)
    ax.plot(*scenario.start, "ks")
    ax.plot(*scenario.goal, "k*", ms=12)
    ax.set(title=title, xlabel="x [m]", ylabel="y [m]", aspect="equal", xlim=(-3, 34), ylim=(-3, 34))
    ax.legend(loc="lower right", fontsize=8)
    save_figure(fig, path)


def probability_over_time(path: Path, runs, steps, case: str, title: str):
    """Figs. 3 and 5: probability of collision p_any over time; APF as its median and
    5–95 % band over seeds."""
    mine = runs[runs["scenario"] == case]
    fig, ax = plt.subplots(figsize=(6.4, 3.6))
    apf_ids = mine.loc[mine["planner"] == "apf", "run_id"]
    series = [steps.loc[steps["run_id"] == r, "p_any"].to_numpy() for r in apf_ids]
    if series:
        length = max(len(s) for s in series)
        table = np.full((len(series), length), np.nan)
        for i, s in enumerate(series):
            table[i, : len(s)] = s
        t = np.arange(length) * 0.1
        with np.errstate(all="ignore"):
            lo, mid, hi = np.nanpercentile(table, [5, 50, 95], axis=0)
        ax.fill_between(t, lo, hi, color="tab:blue", alpha=0.25, label="APF, 5–95 % over seeds")
        ax.plot(t, mid, color="tab:blue", lw=1.0, label="APF, median")
    for planner, style in (("papf", dict(color="tab:red", lw=2.0)), ("papf-exact", dict(color="tab:green", lw=1.2, ls="--"))):
        for _, run in mine[mine["planner"] == planner].iterrows():
            s = steps[steps["run_id"] == run["run_id"]]
            ax.plot(s["t"], s["p_any"], label="PAPF" if planner == "papf" else "PAPF, exact gradient (ours)", **style)
    ax.set(title=title, xlabel="t [s]", ylabel="probability of collision", ylim=(0, 1))
    ax.legend(fontsize=8)
    save_figure(fig, path)


def paper_figures(out: Path, runs, steps) -> list[Path]:
    """Write Figs. 1–5 into ``out``; return their paths."""
    out = Path(out)
    files = [out / name for name in ("fig1_potential.png", "fig2_case1_paths.png", "fig3_case1_probability.png",
                                      "fig4_case2_paths.png", "fig5_case2_probability.png")]
    potential_field(files[0])
    paths(files[1], runs, steps, "paper-case1", "Fig. 2: case 1, PAPF and APF paths")
    probability_over_time(files[2], runs, steps, "paper-case1", "Fig. 3: case 1, probability of collision")
    paths(files[3], runs, steps, "paper-case2", "Fig. 4: case 2, PAPF and APF paths", snapshots=SNAPSHOTS_S)
    probability_over_time(files[4], runs, steps, "paper-case2", "Fig. 5: case 2, probability of collision")
    return files
