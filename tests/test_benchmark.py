"""benchmarks/speed.py runs (tiny sizes) and writes every measurement; its targets are not
asserted here: timings belong to the benchmark, the tests stay deterministic."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


@pytest.mark.slow
def test_benchmark_quick_run_writes_its_results(tmp_path):
    out = tmp_path / "results.json"
    proc = subprocess.run(
        [sys.executable, str(ROOT / "benchmarks" / "speed.py"), "--quick", "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=240,
    )
    assert proc.returncode == 0, proc.stderr
    results = json.loads(out.read_text())
    assert set(results["sumtree_find_update_64"]) == {"1024", "16384"}
    replay = results["per_sample_update_64"]
    assert replay["ours"] > 0 and replay["reference"] > 0 and replay["speedup"] > 0
    assert set(results["learn"]) == {
        "dqn_float32",
        "dueling_float32",
        "dqn_float64",
        "dueling_float64",
    }
    assert all(r["learn"] > 0 and r["bare"] > 0 for r in results["learn"].values())
    assert results["env_steps_per_s"]["alone"] > 0
    assert results["sea_step"]["sea"] > 0 and results["sea_step"]["static"] > 0
    assert results["sea_learn"]["default_256x256"] > 0 and results["sea_learn"]["hidden_128x128"] > 0
    assert results["double_target_learn"]["double"] > 0 and results["double_target_learn"]["plain"] > 0
    assert set(results["memory"]) == {"3000", "30000"}
    assert "PER sample(64) + update_priorities" in proc.stdout


def test_reference_sum_tree_agrees_with_ours():
    """The benchmark's per-sample reference must compute the same thing, or the ratio is void."""
    sys.path.insert(0, str(ROOT / "benchmarks"))
    import numpy as np
    from reference import ReferenceSumTree

    from sumtree import SumTree

    rng = np.random.default_rng(3)
    p = rng.random(1024) + 0.01  # a power of two: the reference's leaves are then in order
    ours, ref = SumTree(1024), ReferenceSumTree(1024)
    ours.update(np.arange(1024), p)
    for i, pi in enumerate(p):
        ref.update(i, pi)
    values = rng.random(500) * ours.total * 0.999
    assert np.array_equal(ours.find(values), [ref.find(v) for v in values])
    assert np.isclose(ref.tree[0], ours.total)
