"""The evaluation benchmark runs and prints its figures (not a timing assertion)."""

import re

from bcnav_pipeline.benchmarks.evaluate import main


def _rates(line: str) -> list[float]:
    """The ``<number> decision steps/s`` figures of a printed line."""
    return [float(x.replace(",", "")) for x in re.findall(r"([\d,.]+) decision steps/s", line)]


def test_rate_benchmark_prints_the_median_of_its_passes(capsys):
    assert main(["--only", "rate", "--trials", "1", "--worlds", "simple_train",
                 "--repeats", "2"]) == 0
    (line,) = [x for x in capsys.readouterr().out.splitlines() if x.startswith("[rate]")]
    rate = _rates(line)[0]  # (the figure, then the target)
    passes = [float(x.replace(",", "")) for x in line.split("passes: ")[1].split(" /s")[0].split(", ")]
    # the passes print rounded to whole steps/s, the median to one decimal
    assert rate > 0 and len(passes) == 2 and min(passes) - 0.5 <= rate <= max(passes) + 0.5


def test_breakdown_benchmark_times_every_part(capsys):
    assert main(["--only", "breakdown", "--trials", "1", "--worlds", "simple_train"]) == 0
    lines = [x for x in capsys.readouterr().out.splitlines() if x.startswith("[breakdown]")]
    parts = lines[0].split("): ")[1]
    for name in ("scan", "policy", "goal map", "drive loop", "rest"):
        value = float(parts.split(f"{name} ")[1].split(",")[0].split(";")[0])
        assert value > 0, name
    assert len(lines) == 2 and _rates(lines[1]) and min(_rates(lines[1])) > 0


def test_paper_benchmark_times_every_default_row(capsys):
    from bcnav_pipeline.config import Params

    assert main(["--only", "paper", "--trials", "1", "--worlds", "simple_train"]) == 0
    lines = [x for x in capsys.readouterr().out.splitlines() if x.startswith("[paper]")]
    timed = {x.split()[1].rstrip(":"): float(x.split()[2]) for x in lines[:-1]}
    assert list(timed) == list(Params().evaluate.methods)  # human_route included: it has a route
    assert min(timed.values()) > 0 and "projected" in lines[-1]
