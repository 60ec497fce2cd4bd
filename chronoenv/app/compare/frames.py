"""One rendered episode per task: a strip of frames from the env's `render_mode="rgb_array"`.

The episode is one of a trial's (the same one every row ran), driven by that trial's
agent. The env shows the truth (its "oracle" forecast colours nodes by people and TopoNav
draws edges by the truth), so the strip shows what the agent met, not what it believed.
The episode runs twice, both times from the same seed: once to count its moments, then to
render only the chosen ones (rendering every step of a long episode would take minutes).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib import colormaps
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.cm import ScalarMappable
from matplotlib.colors import Normalize
from matplotlib.figure import Figure

from chronoenv.app.compare.specs import TrialSpec
from chronoenv.app.compare.task_envs import make_env, task_named
from chronoenv.app.compare.trial import row_belief, trial_episodes
from chronoenv.core.forecast import Forecast
from chronoenv.core.render import EDGE_COLOURS
from chronoenv.tasks.definition import ORACLE, FrameRecorder, env_world
from chronoenv.utils.atomic import atomic_path
from chronoenv.utils.checks import positive_int

__all__ = ["pick_frames", "render_episode"]


def pick_frames(count: int, most: int) -> np.ndarray:
    """Indices of at most `most` frames of `count`, evenly spaced, first and last included."""
    count, most = positive_int(count, "count"), positive_int(most, "most")
    return np.unique(np.linspace(0, count - 1, min(count, most)).round().astype(np.int64))


def render_episode(
    spec: TrialSpec,
    path: str | Path,
    forecast: Forecast | None = None,
    frames: int = 4,
    index: int = 0,
    context: str = "",
) -> Path:
    """Run episode `index` of `spec` with rendering and save up to `frames` frames of it
    side by side as a PNG at `path`; `context` is added to the title."""
    task = task_named(spec.task)
    options = task.options(spec.options)
    env = make_env(
        task, spec.world, options, spec.forecast_step, render_mode="rgb_array", predictor=ORACLE
    )
    try:
        agent = task.make_agent(
            env, row_belief(spec, task, env_world(env), forecast), spec.planner, options
        )
        episodes = trial_episodes(task, env, spec, options)
        if not 0 <= index < len(episodes):
            raise ValueError(f"index must be in 0..{len(episodes) - 1}, got {index}")
        episode = episodes[index]
        counter = FrameRecorder(keep=set())
        task.run_episode(env, agent, episode, options, counter)
        recorder = FrameRecorder(keep=set(pick_frames(counter.count, frames).tolist()))
        result = task.run_episode(env, agent, episode, options, recorder)
    finally:
        env.close()
    shown = recorder.frames
    figure = Figure(figsize=(4.2 * len(shown) + 0.8, 3.8), dpi=100, layout="constrained")
    FigureCanvasAgg(figure)
    axes = figure.subplots(1, len(shown), squeeze=False)[0]
    for ax, (k, image) in zip(axes, shown, strict=True):
        ax.imshow(image)
        ax.set_axis_off()
        ax.set_title(f"step {k}/{counter.count - 1}", fontsize=8)
    edges = ScalarMappable(Normalize(0.0, 1.0), colormaps[EDGE_COLOURS])
    figure.colorbar(edges, ax=list(axes), label="edge success probability (truth)", shrink=0.8)
    outcome = "done" if result.done else "not done"
    figure.suptitle(
        f"{spec.task}: the {spec.label} agent in episode {index + 1} of seed {spec.seed} "
        f"(cost {result.cost:.4g}, {task.cost_unit}; {outcome}{context}).\nEdges and node "
        "shading (people) show the truth the agent met, not its belief; the robot is the "
        "blue ring (a goal, where the task has one, the gold star).",
        fontsize=9,
    )
    with atomic_path(path) as temporary:
        figure.savefig(temporary, format="png")
    return Path(path)
