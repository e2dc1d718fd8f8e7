"""The baselines benchmark runs end to end and prints per-tick and per-scan figures."""

from bcnav_pipeline.benchmarks.baselines import main


def _figure(line: str, before: str) -> float:
    return float(line.split(before)[0].split()[-1].replace(",", ""))


def test_baselines_benchmark_prints_tick_and_scan_costs(capsys):
    assert main(["--worlds", "simple_train", "--trials", "1", "--scans", "20", "--repeats", "1"]) == 0
    out = capsys.readouterr().out.splitlines()
    rollout = [line for line in out if line.startswith("[rollout]")]
    assert [line.split()[1] for line in rollout] == ["bojarski:", "pfeiffer:"]
    assert all(_figure(line, " ms per tick") > 0 for line in rollout)
    (scan,) = [line for line in out if line.startswith("[scan] simple_train")]
    assert _figure(scan, " scans/s") > 0 and "rayTestBatch" in scan and "sensor frame" in scan
