"""Left-right mirror images of training rows (training/mirror.py) and their use in fine-tuning."""

from __future__ import annotations

import math

import pytest
import torch

from bcnav_pipeline.actions import waypoint_angles_rad
from bcnav_pipeline.benchmarks.synthetic_data import control_episodes, decision_episodes
from bcnav_pipeline.config import ActionParams
from bcnav_pipeline.constants import (
    ACTION,
    FRAME_TYPE,
    FRAME_TYPES,
    OBS_BEARING_STACK,
    OBS_DISTANCE_STACK,
    OBS_GOAL,
    OBS_LIDAR,
    OBS_LIDAR_STACK,
    OBS_SEMANTIC_STACK,
    OBS_STATE,
)
from bcnav_pipeline.features import decode_bearing, encode_bearing
from bcnav_pipeline.training import LoopSettings, stack_within_episodes, table_from_frames, train_method
from bcnav_pipeline.training.checkpoint import read_checkpoint_config
from bcnav_pipeline.training.data import TrainingDataError
from bcnav_pipeline.training.mirror import (
    MIRRORED_FRAME_TYPE,
    mirror_bearing_rad,
    mirror_beams,
    mirror_columns,
    with_mirror_images,
)


def test_a_target_on_the_left_is_on_the_right_in_the_mirror():
    semantic = torch.zeros(1, 2, 72)
    semantic[0, 0, 6] = 1.0  # 30 deg left of the heading
    (mirrored,) = mirror_beams(semantic).nonzero()[:, 2].tolist()
    assert mirrored == 66  # 30 deg right (330 deg CCW)
    assert mirror_beams(torch.arange(72.0))[0] == 0  # dead ahead stays ahead
    assert mirror_beams(torch.arange(72.0))[36] == 36  # and behind stays behind


def test_bearing_bins_and_bearings_reflect_alike():
    for bearing_deg in (-170.0, -50.0, 0.0, 20.0, 110.0, 180.0):  # none on a bin edge
        b = math.radians(bearing_deg)
        bins = mirror_beams(torch.from_numpy(encode_bearing(b)))
        expected = -b if bearing_deg != 180.0 else math.pi
        assert decode_bearing(bins.numpy()) == pytest.approx(decode_bearing(encode_bearing(expected)))
        assert float(mirror_bearing_rad(torch.tensor([b]))[0]) == pytest.approx(expected)


def test_waypoint_classes_reflect_about_the_heading():
    params = ActionParams()
    angles = waypoint_angles_rad(params)
    classes = torch.arange(params.num_waypoints).reshape(-1, 1)
    mirrored = mirror_columns({ACTION: classes}, params.num_waypoints)[ACTION].reshape(-1)
    for k, m in enumerate(mirrored.tolist()):
        assert angles[m] == pytest.approx(-angles[k])


def test_mirror_of_a_decision_table_is_an_involution_and_changes_the_right_columns():
    table = table_from_frames(decision_episodes(3, 4))
    once = mirror_columns(table.columns, 9)
    twice = mirror_columns(once, 9)
    for key, values in table.columns.items():
        assert torch.equal(twice[key], values), key
    assert torch.equal(once[OBS_DISTANCE_STACK], table.columns[OBS_DISTANCE_STACK])
    assert torch.equal(once[ACTION], 8 - table.columns[ACTION])
    plus, minus = FRAME_TYPES.index("corrective_+45"), FRAME_TYPES.index("corrective_-45")
    frames = table.columns[FRAME_TYPE]
    assert torch.equal(once[FRAME_TYPE][frames == plus], torch.full_like(frames[frames == plus], minus))
    assert torch.equal(once[FRAME_TYPE][frames == 0], frames[frames == 0])
    for key in (OBS_LIDAR_STACK, OBS_SEMANTIC_STACK, OBS_BEARING_STACK):
        assert torch.equal(once[key][..., 1:], table.columns[key][..., 1:].flip(-1)), key


def test_control_rows_negate_omega_and_the_goal_bearing():
    table = table_from_frames(control_episodes(2, 5))
    once = mirror_columns(table.columns, None)
    assert torch.equal(once[ACTION][:, 0], table.columns[ACTION][:, 0])
    assert torch.equal(once[ACTION][:, 1], -table.columns[ACTION][:, 1])
    assert torch.equal(once[OBS_GOAL][:, 1], table.columns[OBS_GOAL][:, 1])
    assert torch.allclose(once[OBS_GOAL][:, 0], -table.columns[OBS_GOAL][:, 0])


def test_an_unknown_column_is_refused():
    with pytest.raises(TrainingDataError, match="no reflection known for column 'observation.state'"):
        mirror_columns({OBS_STATE: torch.zeros(2, 3)}, 9)
    with pytest.raises(TrainingDataError, match="waypoint classes expected"):
        mirror_columns({ACTION: torch.zeros(2, 1)}, 9)


def test_mirror_images_are_new_episodes_so_stacks_never_mix_them():
    table = table_from_frames(control_episodes(2, 5))
    both = with_mirror_images(table, None)
    assert len(both) == 2 * len(table)
    ids = both.episode_ids.tolist()
    assert ids[: len(table)] == table.episode_ids.tolist()
    assert set(ids[len(table):]).isdisjoint(ids[: len(table)])
    stacks = stack_within_episodes(both.columns[OBS_LIDAR], both.episode_ids, 2)
    first_image_row = len(table)
    assert torch.count_nonzero(stacks[first_image_row, 1]) == 0  # zero-initialised, not a real frame


@pytest.mark.parametrize("method", ["bc", "bojarski"])
def test_training_with_mirror_images_doubles_the_rows_and_is_recorded(method, tmp_path):
    episodes = decision_episodes(4, 6) if method == "bc" else control_episodes(3, 8)
    table = table_from_frames(episodes)
    plain = train_method(method, table, LoopSettings(epochs=1, seed=2), tmp_path / "plain")
    mirrored = train_method(method, table, LoopSettings(epochs=1, seed=2), tmp_path / "mirror", mirror=True)
    assert mirrored.train_rows == 2 * plain.train_rows
    extra = read_checkpoint_config(tmp_path / "mirror")["extra"]
    assert extra["mirrored"] is True and extra["train_rows"] == 2 * len(table)
    assert read_checkpoint_config(tmp_path / "plain")["extra"]["mirrored"] is False


def test_a_run_does_not_resume_a_checkpoint_trained_on_other_rows(tmp_path):
    table = table_from_frames(decision_episodes(3, 5))
    train_method("bc", table, LoopSettings(epochs=2, seed=1), tmp_path, checkpoint_every=1)
    again = train_method("bc", table, LoopSettings(epochs=3, seed=1), tmp_path, checkpoint_every=1, mirror=True)
    assert again.resumed_from_epoch == 0
    more = train_method("bc", table, LoopSettings(epochs=4, seed=1), tmp_path, checkpoint_every=1, mirror=True)
    assert more.resumed_from_epoch == 3


def test_mirror_swaps_left_and_right_frame_types_and_keeps_main():
    frame_types = torch.arange(len(FRAME_TYPES))
    mirrored = [FRAME_TYPES[i] for i in MIRRORED_FRAME_TYPE[frame_types].tolist()]
    assert mirrored == ["main", "corrective_-45", "corrective_+45", "lateral_right", "lateral_left"]
