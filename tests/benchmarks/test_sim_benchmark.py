"""The simulation benchmark runs end to end and prints one row per world and pool size."""

from bcnav_pipeline.benchmarks.sim import main


def test_sim_benchmark_prints_rates(capsys):
    assert (
        main(
            [
                "--worlds",
                "simple_train",
                "--scans",
                "20",
                "--steps",
                "200",
                "--repeats",
                "1",
                "--workers",
                "0",
            ]
        )
        == 0
    )
    rows = [line.split() for line in capsys.readouterr().out.splitlines()]
    (row,) = [r for r in rows if r[:1] == ["simple_train"]]
    rates = [float(x.replace(",", "")) for x in row[2:]]
    assert row[1] == "1" and len(rates) == 6 and min(rates) > 0  # scans/s, steps/s, totals, CPU
