"""Sorting a suite's recordings into fine-tuning demonstrations and held-out references, and
checking every one of them before anything is simulated or written.

* ``human`` tasks of the suite's train world -> ``human`` (``datasets/<suite>/human_raw``);
* ``eval`` tasks of the train or the test world -> ``eval`` (``datasets/<suite>/human_eval_raw``).

A recording of another world, of an unknown task or of a human task of the test world is an
error, as is a suite left without any fine-tuning demonstration or any reference one.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from bcnav_pipeline.config import Params, SuiteParams
from bcnav_pipeline.demos.recording import Recording, RecordingError
from bcnav_pipeline.demos.validate import validate_recording
from bcnav_pipeline.worlds.loader import load_world
from bcnav_pipeline.worlds.model import WorldFileError


@dataclass
class SuiteRecordings:
    """A suite's recordings by destination, in input order."""

    human: list[Recording] = field(default_factory=list)
    eval: list[Recording] = field(default_factory=list)

    def all(self) -> list[Recording]:
        return [*self.human, *self.eval]


def sort_and_validate(
    recordings: list[Recording], suite_name: str, suite: SuiteParams, params: Params,
    required: tuple[str, ...] = ("human", "eval"),
) -> SuiteRecordings:
    """Validate every recording (:func:`validate_recording`) and sort it (module docstring).
    A destination in ``required`` left empty is an error.

    Raises :class:`RecordingError` ``"<file>: <reason>"`` for the first bad recording.
    """
    out = SuiteRecordings()
    for rec in recordings:
        if rec.world not in (suite.train_world, suite.test_world):
            raise RecordingError(
                f"{rec.origin}: world {rec.world!r} is not part of suite {suite_name!r} "
                f"({suite.train_world}, {suite.test_world})"
            )
        try:
            world = load_world(rec.world, robot=params.sim.robot)
        except WorldFileError as exc:
            raise RecordingError(f"{rec.origin}: {exc}") from None
        validate_recording(
            rec, world,
            max_speed_mps=params.ingest.max_speed_mps,
            max_jump_m=params.ingest.max_jump_m,
            displacement_m=params.segment.displacement_m,
        )
        kind = world.tasks[rec.task_id].kind
        if kind == "human":
            if rec.world != suite.train_world:
                raise RecordingError(
                    f"{rec.origin}: task {rec.task_id!r} is a human task of the test world "
                    f"{rec.world!r}; demonstrations for fine-tuning belong to the train world "
                    f"{suite.train_world!r}"
                )
            out.human.append(rec)
        else:
            out.eval.append(rec)
    if "human" in required and not out.human:
        raise RecordingError(
            f"suite {suite_name!r}: no demonstration of a human task of {suite.train_world!r}"
        )
    if "eval" in required and not out.eval:
        raise RecordingError(
            f"suite {suite_name!r}: no held-out reference demonstration of an eval task of "
            f"{suite.train_world!r} or {suite.test_world!r}"
        )
    return out
