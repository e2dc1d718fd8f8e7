"""Evaluation: rollouts of every method, the trials table, the paper's metrics and tests.

Modules (import what you need; nothing heavy is imported here):

* :mod:`~bcnav_pipeline.evaluation.metrics`: success rate, Wilson interval, modified Hausdorff
  distance, average demonstration, Welch/Bonferroni, bootstrap over seeds (numpy/scipy).
* :mod:`~bcnav_pipeline.evaluation.trials`: the trials-table schema (``TRIAL_COLUMNS``).
* :mod:`~bcnav_pipeline.evaluation.summary`: trials table -> per-method summaries and tests.
* :mod:`~bcnav_pipeline.evaluation.methods`: method names (proposed, baselines, extra rows).
* :mod:`~bcnav_pipeline.evaluation.synthetic`: synthetic trials for tests and previews.
"""
