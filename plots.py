"""Figures of a training run: learning curves and the learned route on the map (matplotlib only).

plot_learning_curves(history, "curves.png", title="map 2, dueling")
plot_route(env, route, "route.png")
"""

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
