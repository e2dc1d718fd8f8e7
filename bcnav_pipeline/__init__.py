"""bcnav: behaviour cloning between the global and local planner (Cesar-Tondreau et al., 2021).

An offline dataset and experiment pipeline: planner demonstrations in pybullet, human
demonstrations, 2 m segmentation, +-45 deg augmentation, pretraining, fine-tuning, evaluation
and an HTML report. Stages are run with ``bcnav stage run all`` or ``dvc repro``.
"""

__version__ = "0.1.0"

# Before numpy, torch and numba load: pin their CPU dispatch (see bcnav_pipeline.portability).
from bcnav_pipeline.portability import apply as _apply_portable_dispatch  # noqa: E402

_apply_portable_dispatch()
