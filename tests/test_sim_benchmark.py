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
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith("sim benchmark: 20 scans and 200 steps")
    assert "scans/s" in out[1] and "per CPU-s" in out[1]
    row = out[2].split()
    assert row[0] == "simple_train" and row[1] == "1"
    assert float(row[2].replace(",", "")) > 0 and float(row[4].replace(",", "")) > 0
