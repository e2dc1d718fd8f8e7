"""Segmentation phases in training: one drawn phase per demonstration and epoch."""

from __future__ import annotations

from dataclasses import replace

import pytest
import torch

from bcnav_pipeline.benchmarks.synthetic_data import decision_episodes
from bcnav_pipeline.constants import RAW_EPISODE_INDEX_KEY, SEGMENT_PHASE_KEY
from bcnav_pipeline.training import LoopSettings, split_by_episode, table_from_frames, train_method
from bcnav_pipeline.training.data import PhaseChoice, TrainingDataError
from bcnav_pipeline.training.loop import epoch_batches
from bcnav_pipeline.training.mirror import with_mirror_images
from bcnav_pipeline.training.run_one import demonstration_of

# Episodes 0-2 are phases of demonstration 0, episodes 3-4 of demonstration 1.
DEMO_OF_EPISODE = [0, 0, 0, 1, 1]


@pytest.fixture(scope="module")
def phased_table():
    return table_from_frames(decision_episodes(5, 4), DEMO_OF_EPISODE)


def drawn_episodes(choice: PhaseChoice, table, seed: int) -> list[int]:
    rows = choice.rows(torch.Generator().manual_seed(seed))
    return sorted(set(table.episode_ids[rows].tolist()))


def test_no_choice_where_every_demonstration_has_one_episode():
    plain = table_from_frames(decision_episodes(3, 4))
    assert PhaseChoice.of(plain) is None
    assert PhaseChoice.of(table_from_frames(decision_episodes(3, 4), [0, 1, 2])) is None


def test_an_epoch_draws_one_whole_phase_of_every_demonstration(phased_table):
    choice = PhaseChoice.of(phased_table)
    seen = set()
    for seed in range(40):
        rows = choice.rows(torch.Generator().manual_seed(seed))
        episodes = drawn_episodes(choice, phased_table, seed)
        assert [DEMO_OF_EPISODE[e] for e in episodes] == [0, 1]
        assert len(rows) == int(torch.isin(phased_table.episode_ids, torch.tensor(episodes)).sum())
        seen.update(episodes)
    assert seen == {0, 1, 2, 3, 4}  # every phase is drawn in some epoch
    assert drawn_episodes(choice, phased_table, 7) == drawn_episodes(choice, phased_table, 7)


def test_epoch_batches_hold_the_drawn_rows_only(phased_table):
    choice = PhaseChoice.of(phased_table)
    inputs = [torch.arange(len(phased_table))]
    targets = phased_table.episode_ids
    batches, ordered = epoch_batches(inputs, targets, 3, torch.Generator().manual_seed(3), phases=choice)
    expected = set(choice.rows(torch.Generator().manual_seed(3)).tolist())
    assert sorted(torch.cat([xb[0] for xb, _ in batches]).tolist()) == sorted(expected)
    assert len(ordered) == len(expected)


def test_training_on_phases_uses_one_phase_per_demonstration_each_epoch(phased_table, tmp_path):
    result = train_method("bc", phased_table, LoopSettings(epochs=6, seed=1), tmp_path / "a")
    assert result.train_rows == len(phased_table)
    assert all(r.samples == 8 for r in result.records)  # two demonstrations of 4 rows
    again = train_method("bc", phased_table, LoopSettings(epochs=6, seed=1), tmp_path / "b")
    assert all(torch.equal(a, b) for a, b in zip(result.policy.state_dict().values(),
                                                  again.policy.state_dict().values()))


def test_mirror_images_are_demonstrations_of_their_own(phased_table):
    both = with_mirror_images(phased_table, 9)
    n = len(phased_table)
    assert torch.equal(both.demo_ids[:n], phased_table.demo_ids)
    assert set(both.demo_ids[n:].tolist()) == {2, 3}
    episodes = drawn_episodes(PhaseChoice.of(both), both, 0)
    assert sorted(int(both.demo_ids[both.episode_ids == e][0]) for e in episodes) == [0, 1, 2, 3]


def test_validation_holds_out_every_phase_of_a_demonstration(phased_table):
    train, val = split_by_episode(phased_table.demonstrations, 0.5, seed=0)
    assert set(phased_table.demo_ids[val].tolist()) in ({0}, {1})
    assert set(phased_table.demo_ids[train].tolist()).isdisjoint(phased_table.demo_ids[val].tolist())


def test_demonstrations_come_from_the_segment_stages_metadata():
    episodes = [replace(ep, metadata=replace(ep.metadata, extra={RAW_EPISODE_INDEX_KEY: raw,
                                                                 SEGMENT_PHASE_KEY: phase}))
                for ep, raw, phase in zip(_episodes(4), [0, 0, 1, 1], [0, 1, 0, 1])]
    assert demonstration_of(episodes) == [0, 0, 1, 1]
    unphased = [replace(ep, metadata=replace(ep.metadata, extra={RAW_EPISODE_INDEX_KEY: i}))
                for i, ep in enumerate(_episodes(2))]
    assert demonstration_of(unphased) is None
    orphan = [replace(ep, metadata=replace(ep.metadata, extra={SEGMENT_PHASE_KEY: 0})) for ep in _episodes(1)]
    with pytest.raises(TrainingDataError, match="episode 0: a segmentation phase needs an integer"):
        demonstration_of(orphan)


def _episodes(n: int):
    from bcnav_pipeline.data.episode import Episode, EpisodeMetadata

    meta = EpisodeMetadata("simple_train", "human_1", (0.0, 0.0, 0.0), (1.0, 0.0), None, "scripted")
    return [Episode(frames, meta) for frames in decision_episodes(n, 2)]
