"""bcnav: behaviour cloning between the global and local planner (Cesar-Tondreau et al., 2021).

An offline dataset and experiment pipeline: planner demonstrations in pybullet, human
demonstrations, 2 m segmentation, +-45 deg augmentation, pretraining, fine-tuning, evaluation
and an HTML report. Stages are run with ``bcnav stage run all`` or ``dvc repro``.
"""

__version__ = "0.1.0"
