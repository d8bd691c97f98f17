"""The figures of one training run (matplotlib only): what train.py draws.

- plot_learning_curves: episode return, episode length and loss against env steps (curves.png);
- plot_route: the learned greedy route beside the BFS optimum on the map (route.png);
- plot_values: V(s) or max_a Q(s, a) over the grid with the greedy action of every cell
  (values.png, --plot-values);
- animate_routes: a GIF of the greedy route at evaluations during training (route.gif, --animate);
- animate_episode: a GIF of the final greedy episode, one frame per step (env.episode_gif:
  episode.gif, or sea.gif on a dynamic sea, where the USV threads between moving vessels;
  --animate);
- run_figures: those of them that a run asked for, into its output directory.
draw_map draws a map into an axes, and draw_marks what moves on it (env.marks: a sea's
vessels and currents, nothing on a static map); the comparison's figures (study/figures.py)
build on them. No figure asks which kind of env it draws: each env says what it holds.

    plot_learning_curves(history, "curves.png", title="map 2, dueling")
    plot_route(env, route, "route.png")
"""

import matplotlib

matplotlib.use("Agg")  # files only, no screen needed
import matplotlib.pyplot as plt
import numpy as np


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


def draw_marks(ax, marks):
    """What moves on a map (env.marks): lanes as thin lines, vessels as squares, currents as
    arrows shaded by their probability."""
    for track in marks["tracks"]:
        ax.plot(track[:, 1], track[:, 0], color="C4", lw=1, alpha=0.5)
    cells = marks["vessels"]
    if len(cells):
        ax.plot(cells[:, 1], cells[:, 0], "s", color="C4", ms=7, label="vessel")
    if marks["currents"] is not None:
        cells, d, p = marks["currents"]
        rows, cols = cells[:, 0], cells[:, 1]
        ax.quiver(cols, rows, d[:, 1], -d[:, 0], p, cmap="Blues",
                  clim=(0, 1.2), pivot="middle", scale=2.5, scale_units="xy", width=0.004)  # fmt: skip


def plot_route(env, route, path, title="", reached=True):
    """The learned greedy route beside the BFS-optimal one, on the map."""
    fig, ax = plt.subplots(figsize=(5, 5.4))
    draw_map(ax, env, route, env.shortest_path(), reached)
    draw_marks(ax, env.marks())  # on a sea: the vessels of the route's first start phase
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.01), ncol=2, fontsize=8)
    ax.set_title(title)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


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
        draw_marks(ax, env.marks())
        moves = len(route) - 1
        state = f"{moves} moves (optimum {optimum})" if reached else f"stuck after {moves} moves"
        ax.set_title(f"{title}\nenv step {step:,}: greedy route {state}", fontsize=10)
        ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.01), ncol=2, fontsize=7)

    frames = len(snapshots) + 4  # hold the final route for a few frames
    anim = FuncAnimation(fig, draw, frames=frames, interval=600)
    anim.save(path, writer=PillowWriter(fps=2), dpi=70)
    plt.close(fig)


def animate_episode(env, agent, path, title=""):
    """A GIF of one greedy episode from S (env.episode_frames), one frame per step: the USV, the
    track so far and what moves on the map in that step's phase."""
    from matplotlib.animation import FuncAnimation, PillowWriter

    frames = env.episode_frames(agent)
    fig, ax = plt.subplots(figsize=(5, 5.4))

    def draw(i):
        ax.clear()
        last = min(i, len(frames) - 1)
        cell, phase, caption = frames[last]
        draw_map(ax, env, [f[0] for f in frames[: last + 1]], reached=True)
        draw_marks(ax, env.marks(phase))
        ax.plot(cell[1], cell[0], "o", color="C0", ms=9, mec="white", label="USV")
        ax.set_title(f"{title}\nstep {last} {caption}", fontsize=10)

    anim = FuncAnimation(fig, draw, frames=len(frames) + 4, interval=400)
    anim.save(path, writer=PillowWriter(fps=3), dpi=70)
    plt.close(fig)


def run_figures(env, agent, history, route, reached, snapshots, out, title, values=False):
    """curves.png and route.png (if there was training), values.png (if `values`), route.gif
    (12 of the snapshots and the final route) and env.episode_gif (if there are snapshots) in
    `out`; returns the paths written."""
    written = []
    if history:
        plot_learning_curves(history, out / "curves.png", title)
        plot_route(env, route, out / "route.png", title, reached)
        written += [out / "curves.png", out / "route.png"]
    if values:
        plot_values(env, agent, out / "values.png", title)
        written.append(out / "values.png")
    if snapshots:
        keep = np.unique(np.linspace(0, len(snapshots) - 1, 12).round().astype(int))
        frames = [snapshots[i] for i in keep] + [(agent.env_steps, route, reached)]
        animate_routes(env, frames, out / "route.gif", title)
        animate_episode(env, agent, out / env.episode_gif, title)
        written += [out / "route.gif", out / env.episode_gif]
    return written
