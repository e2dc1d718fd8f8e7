"""Worlds are validated at load: task starts and goals and spawn regions lie inside the world and
in free space for the robot footprint; duplicates, NaN/inf and degenerate sizes are rejected.
Every error is one line naming the file, the item and the problem."""

import copy
import math

import pytest
import yaml
from typer.testing import CliRunner

from bcnav_pipeline.cli import app
from bcnav_pipeline.config import RobotParams
from bcnav_pipeline.worlds import WorldFileError, load_world, load_world_file

runner = CliRunner()


def _wall(name, center, size):
    return {"name": name, "label": "wall", "center_xy_m": list(center), "size_xy_m": list(size)}


# An 8 x 6 m room: walls 0.2 m thick (free space 0.2..7.8 x 0.2..5.8), a 1 m box in the middle.
ROOM = {
    "size_xy_m": [8.0, 6.0],
    "target_labels": ["blue_box"],
    "obstacles": [
        _wall("wall_s", (4.0, 0.1), (8.0, 0.2)),
        _wall("wall_n", (4.0, 5.9), (8.0, 0.2)),
        _wall("wall_w", (0.1, 3.0), (0.2, 6.0)),
        _wall("wall_e", (7.9, 3.0), (0.2, 6.0)),
        {"name": "box", "label": "blue_box", "center_xy_m": [4.0, 3.0], "size_xy_m": [1.0, 1.0]},
        {"name": "post", "label": "post", "shape": "cylinder", "center_xy_m": [6.0, 1.5], "radius_m": 0.2},
    ],
    "tasks": {
        "human_1": {"kind": "human", "start_xy_m": [1.5, 3.0], "goal_xy_m": [6.5, 3.0]},
        "eval_1": {"kind": "eval", "start_xy_m": [1.5, 1.5], "start_yaw_rad": 0.5, "goal_xy_m": [6.5, 4.5]},
    },
    "spawn_regions": [{"min_xy_m": [1.0, 1.0], "max_xy_m": [2.5, 5.0]}],
}


def _world(mutate=None):
    data = copy.deepcopy(ROOM)
    if mutate is not None:
        mutate(data)
    return data


def _write(folder, name, data):
    path = folder / f"{name}.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def _error(path, robot=None):
    with pytest.raises(WorldFileError) as info:
        load_world_file(path, robot)
    message = str(info.value)
    assert message.startswith(f"{path}: ") and "\n" not in message
    return message


def test_the_room_loads(tmp_path):
    world = load_world_file(_write(tmp_path, "room", _world()))
    assert set(world.tasks) == {"human_1", "eval_1"} and len(world.obstacles) == 6


def _set_task(task_id, **fields):
    return lambda d: d["tasks"][task_id].update(fields)


def _set_obstacle(index, **fields):
    return lambda d: d["obstacles"][index].update(fields)


def _set_region(index, **fields):
    return lambda d: d["spawn_regions"][index].update(fields)


NAN, INF = float("nan"), float("inf")


@pytest.mark.parametrize(
    "mutate, expected",
    [
        # the centre inside the box
        (_set_task("eval_1", start_xy_m=[4.2, 3.1]),
         "task 'eval_1': start (4.2, 3.1) at yaw 0.500 rad: the 0.99 x 0.67 m robot footprint "
         "stands inside obstacle 'box'"),
        # centre free, 0.3 m from the post's edge, but the footprint (0.335 m half-width) overlaps it
        (_set_task("human_1", start_xy_m=[6.0, 2.0], start_yaw_rad=0.0),
         "task 'human_1': start (6, 2) at yaw 0.000 rad: the 0.99 x 0.67 m robot footprint overlaps "
         "obstacle 'post' (centre 0.30 m from it)"),
        # facing the east wall from 0.4 m: the half-length 0.495 m reaches into it
        (_set_task("human_1", start_xy_m=[7.4, 3.0], start_yaw_rad=0.0),
         "overlaps obstacle 'wall_e' (centre 0.40 m from it)"),
        # 0.3 m from the east wall: no heading fits (the footprint's half-width is 0.335 m)
        (_set_task("eval_1", goal_xy_m=[7.5, 4.5]),
         "task 'eval_1': goal (7.5, 4.5): the 0.99 x 0.67 m robot footprint fits at no heading "
         "(nearest obstacle 'wall_e', 0.30 m from the point)"),
        (_set_task("eval_1", goal_xy_m=[4.0, 3.0]), "the point lies inside obstacle 'box'"),
    ],
)
def test_task_footprint_must_be_free(tmp_path, mutate, expected):
    message = _error(_write(tmp_path, "room", _world(mutate)))
    assert expected in message


def test_heading_rules_start_at_its_yaw_goal_at_any(tmp_path):
    """0.4 m from a wall: a start parallel to it fits, a goal fits (at some heading), a start
    facing the wall does not."""
    along_wall = _set_task("human_1", start_xy_m=[7.4, 3.0], start_yaw_rad=math.pi / 2,
                           goal_xy_m=[7.4, 1.0])
    world = load_world_file(_write(tmp_path, "room", _world(along_wall)))
    assert world.tasks["human_1"].goal_xy_m == (7.4, 1.0)
    facing = _set_task("human_1", start_xy_m=[7.4, 3.0], start_yaw_rad=0.0)
    assert "task 'human_1': start" in _error(_write(tmp_path, "room", _world(facing)))


def test_task_outside_the_world(tmp_path):
    def near_edge(d):  # no walls; the centre inside the world, the footprint (half-length 0.495 m) not
        del d["obstacles"][:4]
        d["tasks"]["human_1"]["start_xy_m"] = [0.3, 3.0]

    message = _error(_write(tmp_path, "open", _world(near_edge)))
    assert "task 'human_1': start (0.3, 3) at yaw 0.000 rad: the 0.99 x 0.67 m robot footprint " \
           "reaches 0.20 m beyond the world's edge" in message
    message = _error(_write(tmp_path, "room", _world(_set_task("eval_1", start_xy_m=[9.0, 1.0]))))
    assert "task 'eval_1': start_xy_m (9.0, 1.0) lies outside the world (0..8 x 0..6 m)" in message


@pytest.mark.parametrize(
    "region, expected",
    [
        ({"min_xy_m": [6.0, 1.0], "max_xy_m": [8.5, 5.0]},
         "spawn_regions[1] (6, 1)-(8.5, 5): reaches outside the world (0..8 x 0..6 m)"),
        ({"min_xy_m": [-1.0, 1.0], "max_xy_m": [1.0, 2.0]},
         "spawn_regions[1] (-1, 1)-(1, 2): reaches outside"),
        # inside the box: fully blocked
        ({"min_xy_m": [3.8, 2.8], "max_xy_m": [4.2, 3.2]},
         "spawn_regions[1] (3.8, 2.8)-(4.2, 3.2): only 0% of it has the 0.60 m clearance the robot "
         "needs at every heading; at least 50% must"),
        # over the box with a thin free margin: mostly blocked
        ({"min_xy_m": [3.0, 2.0], "max_xy_m": [5.0, 4.0]}, "spawn_regions[1] (3, 2)-(5, 4): only "),
    ],
)
def test_spawn_region_inside_and_mostly_free(tmp_path, region, expected):
    data = _world(lambda d: d["spawn_regions"].append(region))
    assert expected in _error(_write(tmp_path, "room", data))


def test_spawn_region_may_border_an_obstacle(tmp_path):
    """Draws that land too close to an obstacle are rejected by the sampler, so a region that is
    mostly free is fine even where it touches one."""
    region = {"min_xy_m": [4.6, 1.0], "max_xy_m": [7.5, 5.0]}  # overlaps the box edge and the post
    data = _world(lambda d: d["spawn_regions"].append(region))
    world = load_world_file(_write(tmp_path, "room", data))
    assert len(world.spawn_regions) == 2


def test_duplicate_names(tmp_path):
    data = _world(lambda d: d["obstacles"].append(
        {"name": "box", "label": "crate", "center_xy_m": [2.0, 4.5], "size_xy_m": [0.5, 0.5]}))
    message = _error(_write(tmp_path, "room", data))
    assert "obstacle 'box': duplicate name (obstacles.4 and obstacles.6)" in message
    path = _write(tmp_path, "room", _world())
    text = path.read_text().replace("  eval_1:", "  human_1:")
    path.write_text(text)
    first, second = [i + 1 for i, line in enumerate(text.splitlines()) if line.startswith("  human_1:")]
    assert f"task 'human_1': duplicate task name (lines {first} and {second})" in _error(path)


@pytest.mark.parametrize(
    "mutate, expected",
    [
        (_set_obstacle(4, center_xy_m=[NAN, 3.0]),
         "obstacle 'box': field obstacles.4.center_xy_m.0: Input should be a finite number"),
        (_set_obstacle(5, radius_m=INF), "obstacle 'post': field obstacles.5.radius_m"),
        (_set_task("eval_1", start_yaw_rad=-INF),
         "field tasks.eval_1.start_yaw_rad: Input should be a finite number"),
        (_set_task("human_1", goal_xy_m=[6.5, NAN]), "field tasks.human_1.goal_xy_m.1"),
        (_set_region(0, max_xy_m=[INF, 5.0]), "field spawn_regions.0.max_xy_m.0"),
        (lambda d: d.update(size_xy_m=[8.0, NAN]), "field size_xy_m.1"),
    ],
)
def test_non_finite_numbers(tmp_path, mutate, expected):
    assert expected in _error(_write(tmp_path, "room", _world(mutate)))


@pytest.mark.parametrize(
    "mutate, expected",
    [
        (lambda d: d.update(size_xy_m=[0.0, 6.0]), "size_xy_m (0.0, 6.0) must be positive"),
        (_set_obstacle(4, size_xy_m=[1.0, 0.0]), "obstacle 'box': size_xy_m must be positive"),
        (_set_obstacle(5, radius_m=0.0), "obstacle 'post': field obstacles.5.radius_m"),
        (_set_obstacle(4, height_m=0.0), "obstacle 'box': field obstacles.4.height_m"),
        (_set_region(0, max_xy_m=[1.0, 5.0]), "field spawn_regions.0: spawn region max_xy_m"),
    ],
)
def test_degenerate_sizes(tmp_path, mutate, expected):
    assert expected in _error(_write(tmp_path, "room", _world(mutate)))


def test_footprint_comes_from_the_robot(tmp_path, monkeypatch):
    """The default RobotParams unless the caller passes a robot; the cache keeps them apart."""
    monkeypatch.setenv("BCNAV_WORLDS_PATH", str(tmp_path))
    _write(tmp_path, "room", _world())
    assert load_world("room").name == "room"
    long_robot = RobotParams(length_m=3.0, width_m=0.67)
    with pytest.raises(WorldFileError, match=r"room\.yaml: .*the 3 x 0\.67 m robot footprint"):
        load_world("room", robot=long_robot)
    assert load_world("room", robot=RobotParams()) is load_world("room")


def test_cli_world_show_bad_world_exits_2_and_writes_nothing(tmp_path, monkeypatch):
    worlds = tmp_path / "worlds"
    worlds.mkdir()
    path = _write(worlds, "bad_room", _world(_set_task("eval_1", start_xy_m=[4.2, 3.1])))
    monkeypatch.setenv("BCNAV_WORLDS_PATH", str(worlds))
    out = tmp_path / "bad_room.png"
    out.write_bytes(b"an earlier map")
    result = runner.invoke(app, ["world", "show", "bad_room", "--out", str(out)])
    assert result.exit_code == 2
    lines = result.output.strip().splitlines()
    assert lines == [f"error: {path}: task 'eval_1': start (4.2, 3.1) at yaw 0.500 rad: the 0.99 x 0.67 m "
                     "robot footprint stands inside obstacle 'box'"]
    assert out.read_bytes() == b"an earlier map"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad_room.png", "worlds"]


def test_cli_world_list_names_the_broken_world(tmp_path, monkeypatch):
    path = _write(tmp_path, "bad_room", _world(_set_task("eval_1", goal_xy_m=[7.5, 4.5])))
    monkeypatch.setenv("BCNAV_WORLDS_PATH", str(tmp_path))
    result = runner.invoke(app, ["world", "list"])
    assert result.exit_code == 2
    assert "simple_train" in result.output and "urban_test" in result.output
    assert f"error: {path}: task 'eval_1': goal (7.5, 4.5)" in result.output
