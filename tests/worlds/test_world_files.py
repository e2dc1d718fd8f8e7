"""World files: a user adds a world by adding a file; malformed files name file and field."""

import pytest
import yaml

from bcnav_pipeline.worlds import WorldFileError, list_worlds, load_world, load_world_file
from bcnav_pipeline.worlds.loader import BUILTIN_DIR

GOOD = {
    "size_xy_m": [5.0, 5.0],
    "target_labels": ["blue_box"],
    "obstacles": [{"name": "box", "label": "blue_box", "center_xy_m": [2.5, 2.5], "size_xy_m": [1.0, 1.0]}],
    "tasks": {"eval_1": {"kind": "eval", "start_xy_m": [1.0, 1.0], "goal_xy_m": [4.0, 4.0]}},
    "spawn_regions": [{"min_xy_m": [0.5, 0.5], "max_xy_m": [1.5, 1.5]}],
}


def _write(tmp_path, name, data):
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def test_user_world_is_found_by_adding_a_file(tmp_path, monkeypatch):
    _write(tmp_path, "my_room", GOOD)
    monkeypatch.setenv("BCNAV_WORLDS_PATH", str(tmp_path))
    assert "my_room" in list_worlds()
    world = load_world("my_room")
    assert world.name == "my_room" and world.target_labels == ("blue_box",)


@pytest.mark.parametrize(
    "mutate, field",
    [
        (lambda d: d["obstacles"][0].pop("size_xy_m"), "obstacles.0"),
        (lambda d: d["obstacles"][0].update(center_xy_m="middle"), "obstacles.0.center_xy_m"),
        (lambda d: d["obstacles"][0].update(colour="blue"), "obstacles.0.colour"),
        (lambda d: d["tasks"]["eval_1"].update(kind="demo"), "tasks.eval_1.kind"),
        (lambda d: d.pop("target_labels"), "target_labels"),
        (lambda d: d["spawn_regions"][0].update(max_xy_m=[0.1, 0.1]), "spawn_regions.0"),
    ],
)
def test_malformed_world_names_file_and_field(tmp_path, mutate, field):
    data = yaml.safe_load(yaml.safe_dump(GOOD))
    mutate(data)
    path = _write(tmp_path, "broken", data)
    with pytest.raises(WorldFileError) as info:
        load_world_file(path)
    message = str(info.value)
    assert str(path) in message
    assert f"field {field}" in message


def test_inconsistent_world_is_rejected(tmp_path):
    data = yaml.safe_load(yaml.safe_dump(GOOD))
    data["tasks"]["eval_1"]["goal_xy_m"] = [9.0, 9.0]
    path = _write(tmp_path, "outside", data)
    with pytest.raises(WorldFileError, match=r"outside\.yaml.*lies outside the world"):
        load_world_file(path)


def test_not_yaml_and_unknown_world(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text("obstacles: [unclosed\n")
    with pytest.raises(WorldFileError, match="bad.yaml: not valid YAML"):
        load_world_file(path)
    with pytest.raises(WorldFileError, match="unknown world 'nowhere'.*simple_train"):
        load_world("nowhere")


def test_builtin_world_files_ship_with_the_package():
    names = sorted(p.stem for p in BUILTIN_DIR.glob("*.yaml"))
    assert names == ["simple_test", "simple_train", "urban_test", "urban_train"]
