"""Configuration of the Pfeiffer et al. (2018) baseline.

Pfeiffer et al. feed the minima of 36 lidar sectors and the goal in polar coordinates to a fully
connected network (1000-300-100, tanh) that outputs velocity commands, trained with an L1 loss on
expert (move_base) commands. Here the 72 beams give 36 sectors of 2 beams (10 deg each); the
output layer's tanh maps to [-1, 1], scaled affinely to the Husky's limits
(``config.sim.robot``): v in [-max_reverse_speed_mps, max_speed_mps], omega in
[-max_yaw_rate_radps, max_yaw_rate_radps]. The L1 loss is taken in that normalised [-1, 1]
space so that v and omega weigh alike.
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING, ClassVar

from bcnav_pipeline.policies.config_base import PolicyConfig

if TYPE_CHECKING:
    from bcnav_pipeline.config import Params


@dataclasses.dataclass
class PfeifferConfig(PolicyConfig):
    """Shapes and hyper-parameters of the Pfeiffer MLP."""

    method: ClassVar[str] = "pfeiffer"

    num_beams: int = 72
    """Lidar beams over 360 deg in the raw data."""
    num_sectors: int = 36
    """Sectors whose minimum range is an input (paper: 36); must divide ``num_beams``."""
    hidden_sizes: tuple[int, ...] = (1000, 300, 100)
    """Widths of the tanh hidden layers (paper: 1000-300-100)."""
    max_speed_mps: float = 1.0
    """Forward speed limit [m/s]; tanh = +1 maps here."""
    max_reverse_speed_mps: float = 0.0
    """Reverse speed limit [m/s] (>= 0); tanh = -1 maps to minus this."""
    max_yaw_rate_radps: float = 1.5
    """Yaw-rate limit [rad/s]; tanh = +-1 maps to +-this."""

    def __post_init__(self) -> None:
        self.hidden_sizes = tuple(int(h) for h in self.hidden_sizes)
        if self.num_beams % self.num_sectors:
            raise ValueError(f"num_sectors {self.num_sectors} must divide {self.num_beams}")
        if self.max_speed_mps + self.max_reverse_speed_mps <= 0 or self.max_yaw_rate_radps <= 0:
            raise ValueError("speed and yaw-rate limits must span a non-empty range")

    @classmethod
    def from_params(cls, params: Params) -> PfeifferConfig:
        robot = params.sim.robot
        return cls(
            num_beams=params.sim.lidar.num_beams,
            max_speed_mps=robot.max_speed_mps,
            max_reverse_speed_mps=robot.max_reverse_speed_mps,
            max_yaw_rate_radps=robot.max_yaw_rate_radps,
        )
