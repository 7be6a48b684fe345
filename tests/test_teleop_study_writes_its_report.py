"""The teleoperation study's pipeline on a tiny configuration (the ideal follower, a small CEM,
the true posture): every run is summarised, the paper's claims table and every figure are
written, and results.json is valid JSON whose numbers match the runs."""

from __future__ import annotations

import json

import numpy as np

from experiments.teleop_study.report import figures, summarise, write_outputs
from experiments.teleop_study.run import StudyConfig, run_study, suggestion_timing

CFG = StudyConfig(tasks=("reach_place", "line_x"), alphas=(0.0, 0.75), methods=("cem",),
                  postures=("true",), n_people=1, n_plans=40, n_particles=64, cem_samples=64,
                  cem_iters=2, follower="ideal")


def test_tiny_study_writes_every_output(tmp_path):
    rows, walls, info = run_study(CFG)
    assert len(rows) == 2 * 2 and set(walls) == {"cem/true"}
    for r in rows:
        assert r["n_goals"] == 6 and 0 <= r["goals_reached"] <= 6
        assert 1 <= r["rula_applied_mean"] <= 7 and 1 <= r["rula_applied_max"] <= 7
        assert r["estimation_median_deg"] == 0.0  # the true posture is the belief
        assert r["suggestion_shown"] == 1.0  # and it explains every reading
        assert r["applied"].shape == r["t"].shape == (CFG.n_plans * 10,)
    timing = suggestion_timing(CFG, n=2)
    info.update(quick=True, seconds=1.0, load_average_1min=0.0)
    summary = summarise(rows, CFG, walls, timing, info)
    paths = write_outputs(summary, figures(rows, CFG, timing), tmp_path)
    names = {p.name for p in paths}
    assert {"results.json", "results.md", "comparison_boxplot.png", "rula_over_time.png",
            "completion_vs_alpha.png", "suggestion_time.png"} <= names
    data = json.loads((tmp_path / "results.json").read_text())
    assert len(data["runs"]) == 4 and data["paper_claims"]
    cell = next(c for c in data["table"] if c["alpha"] == 0.75)
    want = np.mean([r["rula_applied_mean"] for r in rows if r["alpha"] == 0.75])
    assert abs(cell["rula_applied_mean"] - want) < 1e-12
    md = (tmp_path / "results.md").read_text()
    assert "The paper's claims beside ours" in md and "| cem | true | 0.75 |" in md
