"""The generalisation study's ``--quick`` path on one source: it tunes, fixes, and reports.

The ADL001 reference postures the candidates learn from are stood in for by reach-generator
postures (no recordings needed); the filter's shapes are those of the lock-on test, so the run
adds no compilation to the suite.
"""

from __future__ import annotations

import json

import jax
import numpy as np
import pytest

from experiments.estimation_generalisation import reaches, run
from experiments.estimation_generalisation.__main__ import main, run_cli
from experiments.estimation_generalisation.candidates import candidate_names
from kinematics import JOINT_NAMES


def _fake_fits(folder, pid, codes=(), progress=None):
    person = reaches.make_reachers(jax.random.key(0), n=1)[0]
    return {c: reaches.joint_path(jax.random.key(i), person)[0][::4]
            for i, c in enumerate(codes)}


@pytest.fixture
def quick_args(tmp_path, monkeypatch):
    """The quick run's arguments on the reach source, the ADL001 fits stood in for."""
    monkeypatch.setattr(run, "reference_postures", _fake_fits)
    monkeypatch.setattr(run, "ue_adl_dir", lambda data, participants: tmp_path)
    return ["--quick", "--sources", "reaches", "--out", str(tmp_path)]


@pytest.mark.slow
def test_quick_run_chooses_before_the_held_out_run_and_writes_both(tmp_path, quick_args):
    args = quick_args
    with pytest.raises(ValueError, match="tuning stage first"):
        main([*args, "--stage", "held-out"])
    assert main(args) == 0
    tuning = json.loads((tmp_path / "tuning.json").read_text())
    chosen = json.loads((tmp_path / "chosen.json").read_text())
    held = json.loads((tmp_path / "held_out.json").read_text())
    assert list(tuning["summary"]) == list(candidate_names())
    assert chosen["chosen"] == run.choose(tuning["summary"])
    assert list(held["summary"]) == list(dict.fromkeys(("working", chosen["chosen"])))
    assert held["chosen"] == chosen
    rec = held["summary"]["working"]["reaches"]
    assert rec["trials"] == 1 and rec["frames"] == run.QUICK["steps"]
    assert 0.0 <= rec["overall"]["median_deg"] <= rec["overall"]["upper_quartile_deg"]
    assert set(rec["sd2_coverage_pct"]) == {*JOINT_NAMES, "overall"}
    assert all(0.0 <= v <= 100.0 for v in rec["sd2_coverage_pct"].values())
    for name in ("tuning.md", "held_out.md", "tuning_deviations.png", "held_out_deviations.png"):
        assert (tmp_path / name).stat().st_size > 0
    assert "held-out sets" in (tmp_path / "held_out.md").read_text()
    assert "working: 2-sd coverage per joint" in (tmp_path / "held_out.md").read_text()


def test_sd2_coverage_counts_frames_within_two_sd_per_joint_and_pooled():
    # A plain count per frame and joint is the oracle; the boundary (exactly 2 sd) is inside.
    rng = np.random.default_rng(4)
    devs = [np.abs(rng.normal(size=(50, 10))), np.abs(rng.normal(size=(30, 10)))]
    stds = [rng.uniform(0.2, 1.5, size=(50, 10)), rng.uniform(0.2, 1.5, size=(30, 10))]
    devs[0][0, 0] = 2.0 * stds[0][0, 0]
    got = run.sd2_coverage(devs, stds)
    d, s = np.concatenate(devs), np.concatenate(stds)
    for j, name in enumerate(JOINT_NAMES):
        want = 100.0 * sum(d[i, j] <= 2 * s[i, j] for i in range(len(d))) / len(d)
        assert got[name] == pytest.approx(want, abs=1e-12)
    assert got["overall"] == pytest.approx(100.0 * np.mean(d <= 2 * s), abs=1e-12)


def test_choice_takes_the_lowest_worst_source_median_under_the_quartile_goal():
    rec = lambda m, q: {"overall": {"median_deg": m, "upper_quartile_deg": q}}
    summary = {"a": {"s": rec(3.0, 16.0), "t": rec(3.0, 9.0)},   # misses the quartile goal
               "b": {"s": rec(4.0, 9.0), "t": rec(6.0, 12.0)},
               "c": {"s": rec(5.0, 9.0), "t": rec(5.5, 12.0)}}
    assert run.choose(summary) == "c"
    assert run.choose({"a": summary["a"]}) == "a"  # nobody qualifies: the lowest worst median


def test_missing_recordings_exit_with_status_2_and_one_line(tmp_path, capsys):
    assert run_cli(["--quick", "--data", str(tmp_path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--data folder" in err[0] and "ADL001, ADL001" not in err[0]
    assert not (tmp_path / "out").exists()
    assert run_cli(["--particles", "0"]) == 1


@pytest.mark.slow
def test_calibration_fit_covers_its_tuning_data_and_keeps_the_tuning_estimates(tmp_path,
                                                                              quick_args):
    # The capture runs the default (locked on) with the tuning stage's keys: its estimates are
    # that stage's, so its shipped floor's offline 2-sd coverage is the tuning stage's (the
    # filter's own reported std); the fitted floor meets the target on the data it was fitted to.
    args = quick_args
    assert main([*args, "--calibration-fit"]) == 0
    fit = json.loads((tmp_path / "calibration_fit.json").read_text())
    rec = fit["sources"]["reaches"]
    assert rec["frames"] == run.QUICK["steps"] and rec["check"]["p95"] < 1e-3
    assert main([*args, "--stage", "tune"]) == 0
    tuning = json.loads((tmp_path / "tuning.json").read_text())
    want = tuning["summary"]["working"]["reaches"]["sd2_coverage_pct"]
    np.testing.assert_allclose(100 * np.asarray(rec["shipped_coverage"]),
                               [want[j] for j in JOINT_NAMES], atol=1e-9)
    tol = 2.0 / rec["frames"]
    got = np.asarray(fit["fit"]["coverage"])
    assert np.all((np.abs(got - fit["target"]) <= tol) | ~np.asarray(fit["fit"]["reached"]))
    assert sum(fit["fit"]["reached"]) >= 8
    assert "fitted floor" in (tmp_path / "calibration_fit.md").read_text().lower()


def test_null_space_reference_on_the_held_out_set_uses_its_people(tmp_path, quick_args,
                                                                 monkeypatch):
    # ``--null-space --stage held-out`` solves on the held-out trials toward the held-out
    # people's own habits, writes its own files and leaves the tuning sets' reference alone.
    from experiments.estimation_generalisation import null_space
    from experiments.estimation_generalisation.sources import REACH_SEEDS

    seen = []
    solve = null_space.nearest_to_rest
    monkeypatch.setattr(null_space, "nearest_to_rest",
                        lambda frames, params, rest, scale: seen.append(rest) or solve(
                            frames, params, rest, scale))
    args = [*quick_args, "--null-space"]
    assert main([*args, "--stage", "held-out"]) == 0
    rec = json.loads((tmp_path / "null_space_held_out.json").read_text())
    assert rec["split"] == "held_out" and not (tmp_path / "null_space.json").exists()
    person = reaches.make_reachers(jax.random.fold_in(jax.random.key(REACH_SEEDS["held_out"]),
                                                      0))[0]
    np.testing.assert_array_equal(seen[1], person.habit)
    stats = rec["sources"]["reaches"]
    assert 0.0 <= stats["own"]["median_deg"] <= stats["own"]["upper_quartile_deg"]
    assert "held-out sets" in (tmp_path / "null_space_held_out.md").read_text()


def test_null_space_toward_a_static_trials_own_median_is_the_truth(tmp_path):
    # A trial holding one posture: its median is that posture, and the posture nearest it that
    # reproduces its grip pose is itself (deviation 0); toward the working posture it is not.
    from experiments.estimation_generalisation import null_space
    from experiments.estimation_generalisation.rest_model import LearnedMotion
    from experiments.estimation_generalisation.sources import Trial
    from kinematics import default_params

    q = np.radians([4.0, -2.0, 3.0, 35.0, 20.0, 10.0, 95.0, 30.0, -10.0, 5.0])
    still = Trial("S1", "", np.tile(q, (30, 1)), None, default_params())
    trials = {"reaches": [still]}
    rests = null_space.rest_candidates(trials, LearnedMotion(np.zeros(10), np.ones(10)))
    assert list(rests) == ["working", "adl001_median", "reaches_median", "sources_median"]
    np.testing.assert_array_equal(rests["reaches_median"], q)
    rec = null_space.null_space_rests(tmp_path, trials, rests)["rests"]
    assert rec["reaches_median"]["reaches"]["upper_quartile_deg"] < 1e-4
    assert rec["working"]["reaches"]["median_deg"] > 1.0
    assert "worst median" in (tmp_path / "null_space_rests.md").read_text()


@pytest.mark.slow
def test_estimators_run_the_chosen_default_as_the_held_out_stage_and_calibrate_it(tmp_path,
                                                                                  quick_args):
    # ``--estimators`` needs the tuning stage's choice; its default is the held-out stage's
    # filter with the same keys (its deviations the same up to the RULA histogram's and
    # quantiles' extra outputs in the program), and its calibration is the common measures'.
    args = quick_args
    with pytest.raises(ValueError, match="tuning stage first"):
        main([*args, "--estimators"])
    assert main(args) == 0
    assert main([*args, "--estimators"]) == 0
    rec = json.loads((tmp_path / "held_out_estimators.json").read_text())
    held = json.loads((tmp_path / "held_out.json").read_text())
    src = rec["sources"]["reaches"]
    assert set(src["estimators"]) == {"default", "paper_pf", "online_ik"}
    want = held["summary"][rec["chosen"]["chosen"]]["reaches"]["overall"]
    got = src["estimators"]["default"]["overall"]
    np.testing.assert_allclose([got["median_deg"], got["upper_quartile_deg"]],
                               [want["median_deg"], want["upper_quartile_deg"]], atol=0.05)
    calib = src["calibration"]
    sd2 = held["summary"][rec["chosen"]["chosen"]]["reaches"]["sd2_coverage_pct"]
    np.testing.assert_allclose(100 * calib["per_joint"]["elbow_flexion"]["2sd"],
                               sd2["elbow_flexion"], atol=100 * 2 / run.QUICK["steps"])
    assert 0.0 <= calib["rula_90_set_hit"] <= 1.0
    assert sum(calib["reliability"]["count"]) == 7 * run.QUICK["steps"]
    assert (tmp_path / "held_out_reliability.png").stat().st_size > 0
    text = (tmp_path / "held_out_estimators.md").read_text()
    assert "Online-IK" in text and "true RULA in the 90% credible set" in text
