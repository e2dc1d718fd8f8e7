"""Configuration of the proposed BC model (paper §3.3).

Architecture choices the paper leaves open, and what we chose:

* ``kernel_size=5``: each conv unit sees 5 neighbouring 5 deg segments (25 deg), about the angle
  the Husky's 0.67 m width subtends at 1.5 m; odd so that circular padding keeps the length 72.
* circular padding: lidar and semantic vectors wrap around 360 deg (segment 71 neighbours
  segment 0), so the convolution is equivariant to the rotations used by the augmentation.
* ``pool_size=2``: halves 72 segments to 36 (10 deg each) before the dense layer, keeping the
  dense layer at ~42k weights for a few thousand training samples.
* ReLU after each convolution (the paper names no activation; Keras' usual choice).
* The temporal stack (m=2) enters the convolution as input channels.

The paper's text allows two readings this config exposes: "a single channel convolution across
their respective spatial dimensions" per feature (a lidar and a semantic branch) or one
convolution over both (``joint_channels``), and "64 hidden units in the convolutional and dense
layers" with or without a dense hidden layer (``hidden_units``). We join the channels: with
separate branches and a linear output layer, nothing can combine "a target is seen in segment i"
with "the obstacle in segment i is near" before the output, which the berth depends on; a joint
convolution can (each unit sees both in its window). The separate-branch net stays as the
ablation ``bc_separate`` (:class:`BCSeparateConfig`), so the report shows both readings.
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING, ClassVar

from bcnav_pipeline.policies.config_base import PolicyConfig

if TYPE_CHECKING:
    from bcnav_pipeline.config import Params


@dataclasses.dataclass
class BCConfig(PolicyConfig):
    """Shapes and hyper-parameters of :class:`~bcnav_pipeline.policies.bc.modeling_bc.BCModel`."""

    method: ClassVar[str] = "bc"

    stack_size: int = 2
    """Temporal stack depth m (paper: 2); conv input channels."""
    num_segments: int = 72
    """Lidar beams / semantic segments over 360 deg (paper: 72, 5 deg each)."""
    bearing_bins: int = 20
    """Bins of the goal-bearing encoding f_B (paper: 20)."""
    num_classes: int = 9
    """Waypoint classes L (paper: 9)."""
    conv_units: int = 64
    """Units of the convolution, or of each branch without joint channels (paper: 64)."""
    kernel_size: int = 5
    """Conv kernel width in segments (odd, >= 1); see the module docstring."""
    pool_size: int = 2
    """Max-pool window and stride in segments; must divide ``num_segments``."""
    dropout: float = 0.5
    """Dropout probability after pooling (paper: 0.5), in [0, 1)."""
    joint_channels: bool = True
    """One convolution over the lidar and the semantic channels together (``conv_units``
    units, each seeing both in a segment); False: one branch of ``conv_units`` per feature. See
    the module docstring."""
    hidden_units: int = 0
    """Units of a dense ReLU layer between the features and the output layer (0: none, the
    output layer reads the features directly)."""

    def frames_stacked(self) -> int:
        return self.stack_size

    def __post_init__(self) -> None:
        if self.kernel_size < 1 or self.kernel_size % 2 == 0:
            raise ValueError(f"kernel_size must be odd and >= 1, got {self.kernel_size}")
        if self.num_segments % self.pool_size:
            raise ValueError(f"pool_size {self.pool_size} must divide num_segments {self.num_segments}")
        if not 0.0 <= self.dropout < 1.0:
            raise ValueError(f"dropout must be in [0, 1), got {self.dropout}")
        if self.hidden_units < 0:
            raise ValueError(f"hidden_units must be >= 0, got {self.hidden_units}")

    @classmethod
    def from_params(cls, params: Params) -> BCConfig:
        return cls(
            stack_size=params.features.stack_size,
            num_segments=params.sim.lidar.num_beams,
            bearing_bins=params.features.bearing_bins,
            num_classes=params.actions.num_waypoints,
        )


@dataclasses.dataclass
class BCSeparateConfig(BCConfig):
    """The ablation ``bc_separate``: :class:`BCConfig` with one conv branch per feature (the
    other reading of paper §3.3), trained and evaluated like ``bc``."""

    method: ClassVar[str] = "bc_separate"

    joint_channels: bool = False
    """One branch of ``conv_units`` per feature (lidar, semantic): the ablation's point."""
