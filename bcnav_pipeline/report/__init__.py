"""The HTML report (paper Fig. 3-4, tables, provenance) and ``metrics.json``.

* :func:`bcnav_pipeline.report.build.build_report`: in-memory inputs -> page, metrics, figures.
* :mod:`~bcnav_pipeline.report.loaders`: reading those inputs from a project folder.
* :mod:`~bcnav_pipeline.report.figures`, :mod:`~bcnav_pipeline.report.html`: the parts.
"""
