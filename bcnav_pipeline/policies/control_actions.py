"""Affine map between physical (v [m/s], omega [rad/s]) and the normalised [-1, 1] box."""

from __future__ import annotations

import torch


def action_box(
    max_speed_mps: float, max_reverse_speed_mps: float, max_yaw_rate_radps: float
) -> tuple[torch.Tensor, torch.Tensor]:
    """Centre and half-width of the (v, omega) box, each ``(2,)``."""
    centre = torch.tensor([(max_speed_mps - max_reverse_speed_mps) / 2.0, 0.0])
    half = torch.tensor([(max_speed_mps + max_reverse_speed_mps) / 2.0, max_yaw_rate_radps])
    return centre, half


def to_unit_box(action: torch.Tensor, centre: torch.Tensor, half: torch.Tensor) -> torch.Tensor:
    """Physical (v, omega) -> [-1, 1]^2, clipped (commands beyond the limits saturate)."""
    return ((action.to(torch.float32) - centre) / half).clamp(-1.0, 1.0)


def from_unit_box(unit: torch.Tensor, centre: torch.Tensor, half: torch.Tensor) -> torch.Tensor:
    return unit * half + centre


def control_metrics(
    predicted_mps_radps: torch.Tensor, target_mps_radps: torch.Tensor
) -> dict[str, torch.Tensor]:
    """Mean absolute errors of v [m/s] and omega [rad/s]."""
    error = (predicted_mps_radps - target_mps_radps).abs().mean(dim=0)
    return {"mae_v_mps": error[0], "mae_omega_radps": error[1]}
