"""The navigation benchmark runs and prints its figures (not a timing assertion)."""

import re

from bcnav_pipeline.benchmarks.nav import main


def test_plan_and_ticks_benchmarks_print_positive_figures(capsys):
    main(["--only", "plan", "ticks", "--plans", "2", "--ticks", "60"])
    lines = capsys.readouterr().out.splitlines()
    fresh = [line for line in lines if line.startswith("[plan] fresh plan")]
    (ticks,) = [line for line in lines if line.startswith("[ticks]")]
    assert len(fresh) == 1 and float(re.search(r"median ([\d.]+) ms", fresh[0]).group(1)) > 0
    assert float(re.search(r": ([\d,]+) ticks/s", ticks).group(1).replace(",", "")) > 0
