"""Top-down world maps (bcnav_pipeline.viz) and the `bcnav world` commands."""

import matplotlib.image as mpimg
import numpy as np
import pytest
from matplotlib.colors import to_rgb
from typer.testing import CliRunner

from bcnav_pipeline.cli import app
from bcnav_pipeline.viz import LABEL_COLOURS, label_colour, render_world_map
from bcnav_pipeline.worlds import load_world

runner = CliRunner()


def _has_colour(image: np.ndarray, colour: str, tol: float = 0.03) -> bool:
    rgb = np.array(to_rgb(colour))
    return bool((np.abs(image[..., :3] - rgb).max(axis=-1) < tol).any())


def test_render_draws_labels_tasks_and_trajectories(tmp_path):
    world = load_world("simple_train")
    path = np.array([[5.0, 1.5], [4.0, 4.0], [3.0, 8.0], [5.0, 10.5]])
    fig = render_world_map(world, trajectories={"human": [path], "bc": [path + 0.3]})
    ax = fig.axes[0]
    legend = [t.get_text() for t in ax.get_legend().get_texts()]
    assert "blue box (avoidance target)" in legend
    assert {"wall", "brick wall", "jersey barrier", "human (1)", "bc (1)"} <= set(legend)
    task_labels = {t.get_text() for t in ax.texts}
    assert task_labels == set(world.tasks)
    assert ax.get_xlim()[1] >= 10.0 and ax.get_ylim()[1] >= 12.0
    out = tmp_path / "map.png"
    fig.savefig(out, dpi=60)
    image = mpimg.imread(out)
    assert _has_colour(image, LABEL_COLOURS["blue_box"])
    assert _has_colour(image, LABEL_COLOURS["jersey_barrier"])


def test_render_on_a_given_axes_and_plain_list_of_paths():
    from matplotlib.figure import Figure

    fig = Figure()
    ax = fig.add_subplot()
    out = render_world_map(
        load_world("urban_test"), ax=ax, trajectories=[np.zeros((3, 3))], legend=False, title="x"
    )
    assert out is fig and ax.get_title() == "x" and ax.get_legend() is None


def test_unknown_labels_get_stable_colours():
    assert label_colour("wall") == LABEL_COLOURS["wall"]
    labels = ["wall", "tree", "bench"]
    assert label_colour("tree", labels) != label_colour("bench", labels)


def test_cli_world_list():
    result = runner.invoke(app, ["world", "list"])
    assert result.exit_code == 0, result.output
    for name in ("simple_train", "simple_test", "urban_train", "urban_test"):
        assert name in result.output
    assert "10 x 12 m" in result.output and "3 human, 3 eval" in result.output


def test_cli_world_show_writes_png(tmp_path):
    out = tmp_path / "maps" / "simple_test.png"
    result = runner.invoke(app, ["world", "show", "simple_test", "--out", str(out), "--dpi", "50"])
    assert result.exit_code == 0, result.output
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "wrote" in result.output


def test_cli_world_show_unknown_world_exits_2(tmp_path):
    result = runner.invoke(app, ["world", "show", "atlantis", "--out", str(tmp_path / "a.png")])
    assert result.exit_code == 2
    assert "unknown world 'atlantis'" in result.output


@pytest.mark.slow
def test_cli_world_show_with_dataset(tmp_path):
    from data_factories import make_dataset

    root = make_dataset(
        tmp_path / "ds", kind="raw", num_episodes=3, num_frames=5, sources=("planner", "scripted")
    )
    out = tmp_path / "with_ds.png"
    result = runner.invoke(
        app, ["world", "show", "simple_train", "--out", str(out), "--dataset", str(root), "--dpi", "50"]
    )
    assert result.exit_code == 0, result.output
    assert "(3 trajectories)" in result.output and out.is_file()
    other = runner.invoke(
        app, ["world", "show", "urban_train", "--out", str(out), "--dataset", str(root), "--dpi", "50"]
    )
    assert other.exit_code == 0 and "no episodes in world urban_train" in other.output
    missing = runner.invoke(
        app, ["world", "show", "simple_train", "--dataset", str(tmp_path / "nope"), "--out", str(out)]
    )
    assert missing.exit_code == 2 and "no such dataset" in missing.output
