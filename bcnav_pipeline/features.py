"""State features of the BC module (paper §3.1, Fig. 1B) and their rotation for augmentation.

One state s_t is

* ``f_l``: lidar ranges, (72,) [m], beam i at ``i * 5`` deg CCW from the heading;
* ``f_c``: semantic vector, (72,), 1.0 where a target-labelled object is seen in segment i
  (same angular layout as the lidar);
* ``f_B``: goal bearing, one-hot over ``bins`` (20) bins covering 360 deg (see
  :func:`encode_bearing`);
* ``f_D``: goal distance [m], a scalar.

:class:`StateStack` stacks the m most recent states (index 0 = current), zero-initialised at the
start of an episode. :func:`roll_beams` and :func:`rotate_state` produce the features the robot
would have observed with its heading turned, for the ±45 deg corrective frames (paper §4.2.1).
Numpy (the stack push compiled with numba, :func:`push_state`), no I/O.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from bcnav_pipeline.config import FeatureParams
from bcnav_pipeline.constants import NUM_BEAMS

DEFAULT_BEARING_BINS = 20


def wrap_angle_rad(angle_rad: float | np.ndarray) -> float | np.ndarray:
    """Wrap to (-pi, pi]."""
    if isinstance(angle_rad, float):  # (np.float64 too) Python's % is np.mod's: same floats
        return math.pi - (float(-angle_rad + math.pi) % (2 * math.pi))
    wrapped = np.mod(-np.asarray(angle_rad, dtype=np.float64) + math.pi, 2 * math.pi)
    out = math.pi - wrapped
    return float(out) if np.ndim(out) == 0 else out


def goal_features(pose_xyyaw: np.ndarray, goal_xy: np.ndarray) -> tuple[float, float]:
    """Goal bearing [rad] in (-pi, pi] (CCW from the heading, 0 = dead ahead, +pi/2 = on the
    left) and Euclidean distance [m] from the robot at ``pose_xyyaw`` to ``goal_xy``."""
    dx, dy = float(goal_xy[0]) - float(pose_xyyaw[0]), float(goal_xy[1]) - float(pose_xyyaw[1])
    distance_m = math.hypot(dx, dy)
    if distance_m == 0.0:
        return 0.0, 0.0
    return wrap_angle_rad(math.atan2(dy, dx) - float(pose_xyyaw[2])), distance_m


def bearing_bin(bearing_rad: float, bins: int = DEFAULT_BEARING_BINS) -> int:
    """Index of the bin holding ``bearing_rad``: bin k is centred at ``k * 360/bins`` deg CCW
    from the heading (bin 0 centred dead ahead, bin bins/4 on the left, 3*bins/4 on the right)
    and spans ``±180/bins`` deg around its centre. A bearing exactly on a boundary goes to the
    higher (CCW) bin."""
    width_rad = 2 * math.pi / bins
    turns = (float(bearing_rad) % (2 * math.pi)) / width_rad
    return math.floor(turns + 0.5) % bins


def encode_bearing(bearing_rad: float, bins: int = DEFAULT_BEARING_BINS) -> np.ndarray:
    """One-hot bearing encoding f_B, shape (bins,), float32 (1.0 at :func:`bearing_bin`).

    With 20 bins each covers 18 deg: bin 0 = [-9, +9) deg (ahead), bin 5 = [81, 99) deg
    (left), bin 10 = behind, bin 15 = right. The inverse is :func:`decode_bearing`, exact to
    within half a bin (9 deg).
    """
    out = np.zeros(bins, dtype=np.float32)
    out[bearing_bin(bearing_rad, bins)] = 1.0
    return out


def decode_bearing(encoded: np.ndarray) -> float:
    """Inverse of :func:`encode_bearing`: the centre [rad, in (-pi, pi]] of the largest bin."""
    encoded = np.asarray(encoded)
    bins = encoded.shape[-1]
    if not np.any(encoded):
        raise ValueError("an all-zero bearing encoding (e.g. a zero-initialised stack slot) has no bearing")
    return float(wrap_angle_rad(int(np.argmax(encoded)) * 2 * math.pi / bins))


def roll_beams(vec: np.ndarray, shift_bins: int) -> np.ndarray:
    """Roll beam-indexed data along its last axis: ``out[..., i] = vec[..., i - shift_bins]``.

    Content moves to *higher* indices (CCW) for positive ``shift_bins``: what beam 0 saw,
    beam ``shift_bins`` sees. That is the view of a robot whose heading turned *clockwise* by
    ``shift_bins * 360/n`` deg. A heading turned CCW (left) by +45 deg is ``shift_bins = -9``
    with 72 beams (what was dead ahead now appears on the right, at beam 63).
    """
    return np.roll(np.asarray(vec), int(shift_bins), axis=-1)


def yaw_to_shift_bins(yaw_offset_rad: float, num_beams: int = NUM_BEAMS) -> int:
    """Beam shift for a heading change of ``yaw_offset_rad`` (CCW positive): ``-yaw / (2pi/n)``.

    Raises ValueError unless the rotation is a whole number of beams (within 1e-6 beam).
    """
    beams = -yaw_offset_rad / (2 * math.pi / num_beams)
    shift = round(beams)
    if abs(beams - shift) > 1e-6:
        raise ValueError(
            f"yaw offset {math.degrees(yaw_offset_rad):.4f} deg is not a multiple of the "
            f"{360 / num_beams:g} deg beam spacing"
        )
    return int(shift)


@dataclass(frozen=True)
class State:
    """One unstacked state s_t: raw bearing (not yet encoded) and distance."""

    lidar_m: np.ndarray  # (72,) ranges [m]
    semantic: np.ndarray  # (72,) 0/1
    bearing_rad: float  # goal bearing in (-pi, pi]
    distance_m: float  # goal distance [m]


def make_state(
    lidar_m: np.ndarray, semantic: np.ndarray, pose_xyyaw: np.ndarray, goal_xy: np.ndarray
) -> State:
    """A :class:`State` from one scan (e.g. ``Simulation.scan()``), the robot pose and the goal."""
    bearing_rad, distance_m = goal_features(pose_xyyaw, goal_xy)
    return State(
        lidar_m=np.asarray(lidar_m, dtype=np.float32),
        semantic=np.asarray(semantic, dtype=np.float32),
        bearing_rad=bearing_rad,
        distance_m=distance_m,
    )


def rotate_state(state: State, yaw_offset_rad: float) -> State:
    """The state the robot would observe with its heading turned by ``yaw_offset_rad`` (CCW
    positive) in place: beams rolled by :func:`yaw_to_shift_bins`, bearing reduced by the
    offset (wrapped), distance unchanged. +45 deg (left) rolls the beams by -9 bins."""
    shift = yaw_to_shift_bins(yaw_offset_rad, len(state.lidar_m))
    return State(
        lidar_m=roll_beams(state.lidar_m, shift),
        semantic=roll_beams(state.semantic, shift),
        bearing_rad=float(wrap_angle_rad(state.bearing_rad - yaw_offset_rad)),
        distance_m=state.distance_m,
    )


@dataclass(frozen=True)
class StackedState:
    """m stacked states, index 0 = current, 1 = previous, ... (float32)."""

    f_l: np.ndarray  # (m, 72) lidar [m]
    f_c: np.ndarray  # (m, 72) semantic
    f_B: np.ndarray  # (m, bins) one-hot bearing
    f_D: np.ndarray  # (m,) distance [m]


class StateStack:
    """Temporal stack of the m most recent states (paper §4.1), zero-initialised.

    ``push(state)`` inserts the newest state at index 0, drops the oldest and returns a copy of
    the stack. Slots not yet filled stay all-zero (including f_B, which is then not one-hot).
    """

    def __init__(
        self,
        m: int = 2,
        num_beams: int = NUM_BEAMS,
        bearing_bins: int = DEFAULT_BEARING_BINS,
    ) -> None:
        if m < 1:
            raise ValueError("stack size m must be >= 1")
        self.m = m
        self.num_beams = num_beams
        self.bearing_bins = bearing_bins
        self.reset()

    @classmethod
    def from_params(cls, params: FeatureParams, num_beams: int = NUM_BEAMS) -> StateStack:
        """A stack with ``params.stack_size`` slots and ``params.bearing_bins`` bearing bins."""
        return cls(m=params.stack_size, num_beams=num_beams, bearing_bins=params.bearing_bins)

    def reset(self) -> None:
        """Zero every slot (start of an episode)."""
        self._f_l = np.zeros((self.m, self.num_beams), dtype=np.float32)
        self._f_c = np.zeros((self.m, self.num_beams), dtype=np.float32)
        self._f_B = np.zeros((self.m, self.bearing_bins), dtype=np.float32)
        self._f_D = np.zeros(self.m, dtype=np.float32)

    def push(self, state: State, copy: bool = True) -> StackedState:
        """The stack after adding ``state``: copies, or with ``copy=False`` views of the
        stack's own buffers (valid until the next push or reset; for a caller that only reads
        them at once, such as a rollout's policy)."""
        lidar = np.asarray(state.lidar_m, dtype=np.float32)
        semantic = np.asarray(state.semantic, dtype=np.float32)
        if lidar.shape != (self.num_beams,) or semantic.shape != (self.num_beams,):
            raise ValueError(
                f"expected lidar and semantic of shape ({self.num_beams},), got "
                f"{lidar.shape} and {semantic.shape}"
            )
        push_state(self._f_l, self._f_c, self._f_B, self._f_D, lidar, semantic,
                   bearing_bin(state.bearing_rad, self.bearing_bins), float(state.distance_m))
        return self.current() if copy else self.buffers

    @property
    def buffers(self) -> StackedState:
        """The stack's own arrays (not copies): what :meth:`push` updates in place."""
        return StackedState(f_l=self._f_l, f_c=self._f_c, f_B=self._f_B, f_D=self._f_D)

    def current(self) -> StackedState:
        return StackedState(
            f_l=self._f_l.copy(), f_c=self._f_c.copy(), f_B=self._f_B.copy(), f_D=self._f_D.copy()
        )


@njit(cache=True, nogil=True)
def push_state(f_l: np.ndarray, f_c: np.ndarray, f_B: np.ndarray, f_D: np.ndarray,
               lidar_m: np.ndarray, semantic: np.ndarray, bearing_bin: int,
               distance_m: float) -> None:
    """:meth:`StateStack.push` on the stack's arrays (:attr:`StateStack.buffers`), in place:
    every slot moves one back (the oldest drops out), then slot 0 takes the state, its bearing
    one-hot at ``bearing_bin`` and its distance as float32. Compiled, so a compiled policy can
    push and choose in one call."""
    for i in range(f_l.shape[0] - 1, 0, -1):
        f_l[i] = f_l[i - 1]
        f_c[i] = f_c[i - 1]
        f_B[i] = f_B[i - 1]
        f_D[i] = f_D[i - 1]
    f_l[0] = lidar_m
    f_c[0] = semantic
    f_B[0] = 0.0
    f_B[0, bearing_bin] = 1.0
    f_D[0] = distance_m


def stack_states(
    states: list[State], m: int = 2, bearing_bins: int = DEFAULT_BEARING_BINS
) -> list[StackedState]:
    """Stacked states of a whole episode, in order (what a StateStack returns after each push)."""
    if not states:
        return []
    stack = StateStack(m=m, num_beams=len(states[0].lidar_m), bearing_bins=bearing_bins)
    return [stack.push(s) for s in states]
