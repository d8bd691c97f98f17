"""The comparison's figures (the paper's Figs. 6-9) and the ablation's, from finished runs.

- plot_maps: every map in a panel (Fig. 6), optionally with its BFS route;
- comparison_figures: fig6_maps, fig7_paths (the paper's method's routes), fig8_loss and
  fig9_reward (median across seeds with the interquartile band), and ablation.png (the
  convergence step of every seed per variant) when more than the paper's two variants ran.

    written = comparison_figures(found, envs, ["dqn", "dueling"], Path("results/compare"), 15_000)
"""

import warnings

import matplotlib.pyplot as plt
import numpy as np

from plots import draw_map, draw_marks  # plots sets matplotlib's file-only backend

COLORS = {
    "dqn": "C1",
    "dueling": "C0",
    "dqn+per": "C4",
    "dueling+uniform": "C2",
    "dueling+double": "C5",
}
LABELS = {
    "dqn": "DQN (uniform replay)",
    "dueling": "Dueling DQN + tree sampling (paper)",
    "dqn+per": "DQN + tree sampling",
    "dueling+uniform": "Dueling DQN (uniform replay)",
    "dueling+double": "paper's method + double target",
}


def _panels(n, width=4.2, height=4.0):
    ncols = min(n, 4)
    nrows = -(-n // ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(width * ncols, height * nrows), squeeze=False)
    for ax in axes.flat[n:]:
        ax.set_visible(False)
    return fig, list(axes.flat[:n])


def _on_grid(history, key, grid):
    """One run's per-episode `key` against env steps, linearly interpolated onto `grid`.

    history: a dict of per-episode arrays, as runs.read_history gives it."""
    x, y = history["env_steps"], history[key]
    ok = np.isfinite(y)
    if ok.sum() < 2:
        return np.full(grid.shape, np.nan)
    return np.interp(grid, x[ok], y[ok], left=np.nan, right=y[ok][-1])


def _median_band(curves):
    """Median and interquartile range across runs (rows), ignoring NaN."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN columns before learning starts
        q1, med, q3 = np.nanpercentile(np.asarray(curves), [25, 50, 75], axis=0)
    return med, q1, q3


def plot_maps(envs, path, title, optimal=False):
    """Every map of {label: GridWorld} in a panel (Fig. 6), with its BFS route if `optimal`."""
    fig, axes = _panels(len(envs))
    for ax, (label, env) in zip(axes, envs.items()):
        draw_map(ax, env, optimal=env.shortest_path() if optimal else None)
        small = {"fontsize": 10} if len(label) > 2 else {}  # room for file names
        text = (
            f"map {label}: {env.height}x{env.width}, BFS route {env.shortest_path_length()} moves"
        )
        draw_marks(ax, env.marks(0))
        if env.kind == "sea":
            t = env.reference().t_star_from_s[env.reference().s_phases]
            times = f"T* {t.min():.0f}-{t.max():.0f}" if np.isfinite(t).all() else "stochastic"
            text = (f"{label}: {env.height}x{env.width}, period {env.period}\n"
                    f"static BFS {env.shortest_path_length()}, {times}")  # fmt: skip
        ax.set_title(text, **small)
    axes[0].legend(loc="upper center", bbox_to_anchor=(0.5, -0.01), ncol=2, fontsize=8)
    fig.suptitle(title)
    return _save(fig, path)


def comparison_figures(found, envs, variants, out, budget):
    """fig6_maps, fig7_paths, fig8_loss, fig9_reward (and ablation with >2 variants) in `out`.

    found: {(variant, map label): [summary, ...]}, each summary with its run's "history" and
    "route" (compare.collect); envs: {map label: GridWorld}.
    """
    labels = list(envs)
    title = "the maps of this comparison, in place of the paper's Fig. 6 (black: obstacles)"
    written = [plot_maps(envs, out / "fig6_maps.png", title)]

    fig, axes = _panels(len(labels), height=4.5)
    for ax, label in zip(axes, labels):
        env, runs = envs[label], sorted(found.get(("dueling", label), []), key=lambda s: s["seed"])
        if not runs:
            draw_map(ax, env, optimal=env.shortest_path())
            ax.set_title(f"map {label}: no finished run")
            continue
        s = runs[0]
        route = [tuple(c) for c in s["route"]]
        n_opt = sum(r["greedy_path_length"] == r["optimal_path_length"] for r in runs)
        draw_map(ax, env, route, env.shortest_path(), s["reached_goal"])
        moves = f"{len(route) - 1} moves" if s["reached_goal"] else "goal not reached"
        ax.set_title(
            f"map {label}, seed {s['seed']}: {moves}, BFS {env.shortest_path_length()}\n"
            f"{n_opt}/{len(runs)} seeds end on an optimal route",
            fontsize=10,
        )
    handles, names = axes[0].get_legend_handles_labels()
    names = [
        "learned greedy route" if "route" in text and "BFS" not in text else text.split(" (")[0]
        for text in names
    ]  # the lengths are in each panel's title
    fig.legend(handles, names, loc="lower center", ncol=4, fontsize=9)
    fig.suptitle("Fig. 7: greedy route of the paper's method after training, and the BFS optimum")
    written.append(_save(fig, out / "fig7_paths.png", bottom=0.07, top=0.93))

    grid = np.linspace(0, budget, 121)[1:]
    for key, name, ylabel, title, log in (
        (
            "td_mse",
            "fig8_loss.png",
            "mean squared TD error per episode",
            "Fig. 8: training loss (unweighted)",
            True,
        ),
        (
            "return",
            "fig9_reward.png",
            "episode return (cumulative reward)",
            "Fig. 9: cumulative reward per episode",
            False,
        ),
    ):
        fig, axes = _panels(len(labels))
        for ax, label in zip(axes, labels):
            for variant in ("dqn", "dueling"):
                runs = found.get((variant, label), [])
                if not runs:
                    continue
                curves = [_on_grid(s["history"], key, grid) for s in runs]
                med, q1, q3 = _median_band(curves)
                c = COLORS[variant]
                ax.plot(
                    grid, med, color=c, lw=1.6, label=f"{LABELS[variant]}, median of {len(runs)}"
                )
                ax.fill_between(grid, q1, q3, color=c, alpha=0.2, lw=0)
            ax.set_title(f"map {label}")
            ax.set_xlabel("env steps")
            ax.set_ylabel(ylabel)
            if log and any(np.nanmax(line.get_ydata(), initial=0) > 0 for line in ax.lines):
                ax.set_yscale("log")
            if not log and ax.lines:  # the first episodes' large penalties would flatten the rest
                later = np.concatenate([line.get_ydata()[len(grid) // 10 :] for line in ax.lines])
                if np.isfinite(later).any():
                    low, high = np.nanmin(later), np.nanmax(later)
                    ax.set_ylim(low - 0.15 * (high - low) - 1, high + 0.15 * (high - low) + 1)
            ax.grid(alpha=0.3)
        axes[0].legend(fontsize=7, loc="lower right" if not log else "upper right")
        note = "; y axis from 10% of the budget on" if not log else ""
        fig.suptitle(f"{title}: median across seeds, band = interquartile range{note}")
        written.append(_save(fig, out / name))

    if len(variants) > 2:
        fig, axes = _panels(len(labels), width=4.6, height=4.2)
        for ax, label in zip(axes, labels):
            for i, variant in enumerate(variants):
                runs = found.get((variant, label), [])
                conv = np.array(
                    [
                        budget * 1.05 if s["converged_at_step"] is None else s["converged_at_step"]
                        for s in runs
                    ],
                    dtype=float,
                )
                if not runs:
                    continue
                jitter = np.linspace(-0.15, 0.15, len(conv)) if len(conv) > 1 else np.zeros(1)
                never = conv > budget
                ax.plot(
                    i + jitter[~never], conv[~never], "o", color=COLORS[variant], ms=4, alpha=0.7
                )
                ax.plot(i + jitter[never], conv[never], "x", color=COLORS[variant], ms=5)
                if never.sum() * 2 < len(conv):
                    ax.plot([i - 0.3, i + 0.3], [np.median(conv)] * 2, color="k", lw=2)
            ax.axhline(budget, color="0.6", lw=0.8, ls="--")
            ax.set_xticks(range(len(variants)))
            ax.set_xticklabels(variants, rotation=30, ha="right", fontsize=8)
            ax.set_ylabel("convergence step (env steps)")
            ax.set_title(f"map {label}")
            ax.grid(alpha=0.3, axis="y")
        fig.suptitle(
            "Convergence step per variant (dots: seeds; x above the dashed budget line: "
            "not converged; bar: median)"
        )
        written.append(_save(fig, out / "ablation.png"))
    return written


def _save(fig, path, bottom=0.0, top=1.0):
    fig.tight_layout(rect=(0, bottom, 1, top))
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path
