"""Configuration of the Bojarski et al. (2016) PilotNet baseline, adapted to 1-D inputs.

PilotNet maps a 66x200 camera image through a normalisation layer, five convolutions
(24, 36, 48 channels with 5x5 kernels and stride 2; 64, 64 channels with 3x3 kernels and
stride 1) and dense layers 100-50-10 to one steering value, trained with MSE on the human's
commands. Our adaptation:

* the "image" is the perception vector around the robot: input channels are the lidar stack
  (m, standardised) and the semantic stack (m), i.e. ``2m x 72``; the stack holds the current and
  previous control frames (zero at an episode's start), as the paper's temporal stack does;
* the convolutions are 1-D with the same channel counts, kernel widths (5, 5, 5, 3, 3) and
  strides (2, 2, 2, 1, 1), no padding (as PilotNet): 72 -> 34 -> 15 -> 6 -> 4 -> 2 positions,
  so the flattened vector has 64 x 2 = 128 features (PilotNet: 1164);
* the vectors are rolled by half a turn so that dead ahead lies at the centre and the beams
  behind the robot at both ends (an image is centred on the road ahead, too);
* ReLU activations (PilotNet names none);
* no goal input (end-to-end, perception only, as in the paper's comparison);
* output: 2 values, (v, omega) in the normalised [-1, 1] box of the Husky's limits; trained with
  MSE as PilotNet; at run time clipped to the box and mapped to m/s and rad/s.
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING, ClassVar

from bcnav_pipeline.policies.config_base import PolicyConfig

if TYPE_CHECKING:
    from bcnav_pipeline.config import Params


@dataclasses.dataclass
class BojarskiConfig(PolicyConfig):
    """Shapes and hyper-parameters of the 1-D PilotNet."""

    method: ClassVar[str] = "bojarski"

    stack_size: int = 2
    """Control frames stacked per input (current + previous); conv channels = 2 x this."""
    num_segments: int = 72
    """Lidar beams / semantic segments over 360 deg."""
    conv_channels: tuple[int, ...] = (24, 36, 48, 64, 64)
    """Output channels of the five convolutions (PilotNet)."""
    kernel_sizes: tuple[int, ...] = (5, 5, 5, 3, 3)
    """Kernel widths in segments (PilotNet's 5x5 and 3x3, made 1-D)."""
    strides: tuple[int, ...] = (2, 2, 2, 1, 1)
    """Strides in segments (PilotNet)."""
    dense_sizes: tuple[int, ...] = (100, 50, 10)
    """Hidden dense widths (PilotNet)."""
    max_speed_mps: float = 1.0
    """Forward speed limit [m/s] of the output box."""
    max_reverse_speed_mps: float = 0.0
    """Reverse speed limit [m/s] (>= 0) of the output box."""
    max_yaw_rate_radps: float = 1.5
    """Yaw-rate limit [rad/s] of the output box."""

    def frames_stacked(self) -> int:
        return self.stack_size

    def __post_init__(self) -> None:
        self.conv_channels = tuple(int(v) for v in self.conv_channels)
        self.kernel_sizes = tuple(int(v) for v in self.kernel_sizes)
        self.strides = tuple(int(v) for v in self.strides)
        self.dense_sizes = tuple(int(v) for v in self.dense_sizes)
        if not len(self.conv_channels) == len(self.kernel_sizes) == len(self.strides):
            raise ValueError("conv_channels, kernel_sizes and strides must have equal lengths")
        if self.conv_length() < 1:
            raise ValueError(f"{self.num_segments} segments are too few for the convolutions")

    def conv_length(self) -> int:
        """Positions left after the unpadded convolutions (72 -> 2 for PilotNet's layers)."""
        length = self.num_segments
        for kernel, stride in zip(self.kernel_sizes, self.strides):
            length = (length - kernel) // stride + 1
        return length

    @classmethod
    def from_params(cls, params: Params) -> BojarskiConfig:
        robot = params.sim.robot
        return cls(
            stack_size=params.features.stack_size,
            num_segments=params.sim.lidar.num_beams,
            max_speed_mps=robot.max_speed_mps,
            max_reverse_speed_mps=robot.max_reverse_speed_mps,
            max_yaw_rate_radps=robot.max_yaw_rate_radps,
        )
