"""Figures of a training run: learning curves and the learned route on the map (matplotlib only).

plot_learning_curves(history, "curves.png", title="map 2, dueling")
plot_route(env, route, "route.png")
"""

import warnings

import matplotlib

matplotlib.use("Agg")  # files only, no screen needed
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def _smooth(y, window):
    """Moving average that ignores NaN (episodes without a learning step)."""
    y = np.asarray(y, dtype=np.float64)
    ok = np.isfinite(y)
    kernel = np.ones(window)
    num = np.convolve(np.where(ok, y, 0.0), kernel, mode="same")
    den = np.convolve(ok.astype(float), kernel, mode="same")
    with np.errstate(invalid="ignore", divide="ignore"):
        return num / den


def plot_learning_curves(history, path, title=""):
    """Episode return, episode length and loss against env steps; history is a list of dicts."""
    steps = np.array([h["env_steps"] for h in history])
    window = max(1, len(history) // 50)
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.6))
    panels = [
        ("return", "episode return"),
        ("length", "episode length (moves)"),
        ("loss", "mean loss"),
    ]
    for ax, (key, label) in zip(axes, panels):
        y = np.array([np.nan if h[key] is None else h[key] for h in history], dtype=float)
        ax.plot(steps, y, color="0.8", lw=0.6, label="per episode")
        ax.plot(steps, _smooth(y, window), color="C0", lw=1.5, label=f"mean of {window}")
        ax.set_xlabel("env steps")
        ax.set_ylabel(label)
        if key == "loss":
            ax.set_yscale("log")
        ax.grid(alpha=0.3)
    axes[0].legend(loc="lower right", fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def draw_map(ax, env, route=None, optimal=None, reached=True):
    """Obstacles in black, start and target point marked, routes as lines over the grid."""
    ax.imshow(env.grid, cmap="Greys", vmin=0, vmax=1.3, origin="upper")
    learned = "learned route ({} moves)" if reached else "greedy route, stuck after {} moves"
    for cells, style, label in (
        (optimal, dict(color="C2", lw=5, alpha=0.45), "BFS optimum ({} moves)"),
        (route, dict(color="C0", lw=2), learned),
    ):
        if cells:
            rows, cols = zip(*cells)
            ax.plot(cols, rows, label=label.format(len(cells) - 1), **style)
    ax.plot(env.start[1], env.start[0], "o", color="C1", ms=10, label="start")
    ax.plot(env.goal[1], env.goal[0], "*", color="C3", ms=15, label="target point")
    ax.set_xticks(np.arange(-0.5, env.width, 1), minor=True)
    ax.set_yticks(np.arange(-0.5, env.height, 1), minor=True)
    ax.grid(which="minor", color="0.85", lw=0.5)
    ax.tick_params(which="both", length=0, labelbottom=False, labelleft=False)


def plot_route(env, route, path, title="", reached=True):
    """The learned greedy route beside the BFS-optimal one, on the map."""
    fig, ax = plt.subplots(figsize=(5, 5.4))
    draw_map(ax, env, route, env.shortest_path(), reached)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.01), ncol=2, fontsize=8)
    ax.set_title(title)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


# ------------------------------------------------------------------------- the comparison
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
        ax.set_title(
            f"map {label}: {env.height}x{env.width}, BFS route {env.shortest_path_length()} moves",
            **small,
        )
    axes[0].legend(loc="upper center", bbox_to_anchor=(0.5, -0.01), ncol=2, fontsize=8)
    fig.suptitle(title)
    return _save(fig, path)


def comparison_figures(found, envs, variants, out, budget):
    """fig6_maps, fig7_paths, fig8_loss, fig9_reward (and ablation with >2 variants) in `out`.

    found: {(variant, map label): [summary, ...]}, each summary with its run's "history" and
    "route" (compare.collect); envs: {map label: GridWorld}.
    """
    labels = list(envs)
    written = [plot_maps(envs, out / "fig6_maps.png", "Fig. 6: the maps (black: obstacles)")]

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


# ------------------------------------------------------------------------- what was learned
ARROWS = {0: (0, 1), 1: (0, -1), 2: (-1, 0), 3: (1, 0)}  # action -> (right, up) on screen


def plot_values(env, agent, path, title=""):
    """V(s) (dueling) or max_a Q(s, a) (plain) over the grid, with the greedy action as arrows.

    One batched forward pass over every open cell gives Q(s, .). For the dueling network
    V(s) = mean_a Q(s, a), because Q = V + A - mean_a A (Wang et al. 2016 Eq. 9): the heatmap is
    the value stream itself, read from the same pass. Returns the (H, W) values drawn (NaN on
    obstacles).
    """
    rows, cols = env.free_cells()
    q = agent.q_values(env.encode(rows, cols))  # (n_cells, n_actions), one forward pass
    value = q.mean(axis=1) if agent.dueling else q.max(axis=1)
    grid = np.full(env.grid.shape, np.nan)
    grid[rows, cols] = value
    fig, ax = plt.subplots(figsize=(6.2, 5.4))
    cmap = plt.get_cmap("viridis").with_extremes(bad="black")  # obstacles
    im = ax.imshow(grid, cmap=cmap, origin="upper")
    fig.colorbar(im, ax=ax, label="V(s)" if agent.dueling else "max_a Q(s, a)", shrink=0.85)
    greedy = np.argmax(q, axis=1)
    u = np.array([ARROWS[a][0] for a in greedy], dtype=float)
    v = np.array([ARROWS[a][1] for a in greedy], dtype=float)
    away = [(r, c) != env.goal for r, c in zip(rows, cols)]  # no arrow on the target point
    ax.quiver(
        cols[away],
        rows[away],
        u[away],
        v[away],
        color="white",
        pivot="middle",
        scale=1.6,
        scale_units="xy",
        width=0.006,
    )
    ax.plot(env.start[1], env.start[0], "o", mfc="none", mec="C1", mew=2.5, ms=16, label="start")
    ax.plot(env.goal[1], env.goal[0], "*", color="C3", ms=18, label="target point")
    ax.set_xticks([])
    ax.set_yticks([])
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.01), ncol=2, fontsize=8)
    kind = "V(s) of the dueling network" if agent.dueling else "max_a Q(s, a)"
    ax.set_title(f"{title}\n{kind}; arrows: greedy action" if title else kind)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return grid


def animate_routes(env, snapshots, path, title=""):
    """A GIF of the greedy route at checkpoints during training: snapshots of (step, route,
    reached), one frame each (the last frame is held longer)."""
    from matplotlib.animation import FuncAnimation, PillowWriter

    fig, ax = plt.subplots(figsize=(5, 5.4))
    optimum = env.shortest_path_length()

    def draw(i):
        ax.clear()
        step, route, reached = snapshots[min(i, len(snapshots) - 1)]
        draw_map(ax, env, route, env.shortest_path(), reached)
        moves = len(route) - 1
        state = f"{moves} moves (optimum {optimum})" if reached else f"stuck after {moves} moves"
        ax.set_title(f"{title}\nenv step {step:,}: greedy route {state}", fontsize=10)
        ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.01), ncol=2, fontsize=7)

    frames = len(snapshots) + 4  # hold the final route for a few frames
    anim = FuncAnimation(fig, draw, frames=frames, interval=600)
    anim.save(path, writer=PillowWriter(fps=2), dpi=70)
    plt.close(fig)
