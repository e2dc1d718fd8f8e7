"""The state stack's push in numpy: the reference of :func:`bcnav_pipeline.features.push_state`
(:meth:`StateStack.push`)."""

from __future__ import annotations

import numpy as np

from bcnav_pipeline.features import StackedState, State, bearing_bin


def reference_push(stack: StackedState, state: State) -> None:
    """Push ``state`` onto the stack arrays in place: every slot one back, slot 0 the state
    (float32), its bearing one-hot."""
    for arr in (stack.f_l, stack.f_c, stack.f_B, stack.f_D):
        arr[1:] = arr[:-1]  # numpy copies overlapping slices as if through a buffer
    stack.f_l[0] = np.asarray(state.lidar_m, dtype=np.float32)
    stack.f_c[0] = np.asarray(state.semantic, dtype=np.float32)
    stack.f_B[0] = 0.0
    stack.f_B[0, bearing_bin(state.bearing_rad, stack.f_B.shape[1])] = 1.0
    stack.f_D[0] = state.distance_m
