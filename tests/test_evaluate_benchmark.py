"""The evaluation benchmark runs and prints its rate figure (not a timing assertion)."""

from bcnav_pipeline.benchmarks.evaluate import main


def test_rate_benchmark_prints_the_median_of_its_passes(capsys):
    assert main(["--only", "rate", "--trials", "1", "--worlds", "simple_train",
                 "--repeats", "2"]) == 0
    (line,) = [x for x in capsys.readouterr().out.splitlines() if x.startswith("[rate]")]
    assert "(median of 2 passes)" in line and "target >= 1,000" in line
    rate = float(line.split(" decision steps/s")[0].split()[-1].replace(",", ""))
    passes = line.split("passes: ")[1].split(" /s")[0].split(", ")
    assert rate > 0 and len(passes) == 2


def test_breakdown_benchmark_times_every_part(capsys):
    assert main(["--only", "breakdown", "--trials", "1", "--worlds", "simple_train"]) == 0
    lines = [x for x in capsys.readouterr().out.splitlines() if x.startswith("[breakdown]")]
    parts = lines[0].split("): ")[1]
    for name in ("scan", "policy", "goal map", "drive loop", "rest"):
        value = float(parts.split(f"{name} ")[1].split(",")[0].split(";")[0])
        assert value > 0, name
    assert "Python drive loop instead" in lines[1]
