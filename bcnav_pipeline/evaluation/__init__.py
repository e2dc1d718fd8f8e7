"""Evaluation: rollouts of every method, the trials table, the paper's metrics and tests.

Modules (import what you need; nothing heavy is imported here):

* :mod:`~bcnav_pipeline.evaluation.metrics`: success rate, Wilson interval, modified Hausdorff
  distance, average demonstration, Welch/Bonferroni, bootstrap over seeds (numpy/scipy).
* :mod:`~bcnav_pipeline.evaluation.trials`: the trials-table schema (``TRIAL_COLUMNS``).
* :mod:`~bcnav_pipeline.evaluation.summary`: trials table -> per-method summaries and tests.
* :mod:`~bcnav_pipeline.evaluation.methods`: method names (proposed, baselines, extra rows).
* :mod:`~bcnav_pipeline.evaluation.plan`: the jobs of a run (task x method x seed x trials).
* :mod:`~bcnav_pipeline.evaluation.worker`: one job's trials in whatever process runs it.
* :mod:`~bcnav_pipeline.evaluation.rollout`, :mod:`~bcnav_pipeline.evaluation.controllers`:
  one trial of a waypoint chooser or a velocity controller.
* :mod:`~bcnav_pipeline.evaluation.episodes`: trials as LeRobot episodes.
"""
