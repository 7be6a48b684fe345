"""``dula reproduce``: each study runs as its own program, a failure is reported and the others
still run, REPORT.md carries every study's status, figures and the paper's numbers beside ours,
and a bad ``--only`` is one line with exit status 2. The studies themselves are replaced by a
stand-in that writes a results.json, so this checks the command, not the studies."""

from __future__ import annotations

import json
import sys
import threading

from dula_jax.cli import main
from dula_jax.cli import reproduce as R

RESULTS = {
    "estimation_study": {"summary": {"particle_filter_rest": {"overall": {
        "median_deg": 4.8, "upper_quartile_deg": 8.5}}}},
    "estimation_generalisation": {"chosen": {"chosen": "working"}, "summary": {"working": {
        "reaches": {"overall": {"median_deg": 6.9, "upper_quartile_deg": 12.7}}}}},
    "teleop_study": {"paper_claims": [{"claim": "correction lowers RULA", "paper": "lower",
                                       "ours": "3.10 -> 2.20"}]},
}


def fake_run(cmd, cwd, env, tag=None):
    """Stand-in for a study: writes its results under --out; the posture study fails."""
    name = cmd[2].split(".")[-1]
    out = cmd[cmd.index("--out") + 1]
    if name == "posture_study":
        return 1, "posture_study: error: something broke"
    import pathlib

    folder = pathlib.Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "results.json").write_text(json.dumps(RESULTS.get(name, {})))
    (folder / "results.md").write_text(f"# {name}\n\nheadline\n\n## Trials\n\nleft out\n")
    (folder / "figure.png").write_bytes(b"\x89PNG")
    return 0, ""


def test_report_lists_every_study_and_the_paper_numbers(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(R, "_run_teeing_stderr", fake_run)
    status = main(["reproduce", "--quick", "--out", str(tmp_path)])
    assert status == 1  # the posture study failed; the others ran
    report = (tmp_path / "REPORT.md").read_text()
    for name, _, _ in R.STUDIES:
        assert f"| {name} |" in report
    assert "failed (exit 1): posture_study: error: something broke" in report
    assert "reaches (held out, the defaults a user gets)" in report
    assert "6.9 deg / 12.7 deg" in report
    assert "4.8 deg / 8.5 deg" in report and "3.10 -> 2.20" in report
    assert "![figure](teleop_study/figure.png)" in report
    assert "headline" in report and "left out" not in report


def test_unknown_study_is_one_line(capsys):
    assert main(["reproduce", "--only", "nonsense"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--only" in err[0] and "nonsense" in err[0]


def test_jobs_run_the_longest_first_and_report_in_study_order(tmp_path, monkeypatch, capsys):
    started = []
    # The first two studies wait for each other: they must run at the same time (two jobs), and
    # a third cannot start before one of them ends.
    both_running = threading.Barrier(2, timeout=30)

    def recording_run(cmd, cwd, env, tag=None):
        started.append((cmd[2].split(".")[-1], tag))
        if tag is not None and len(started) <= 2:
            both_running.wait()
        return fake_run(cmd, cwd, env, tag)

    monkeypatch.setattr(R, "_run_teeing_stderr", recording_run)
    assert main(["reproduce", "--quick", "--jobs", "2", "--out", str(tmp_path)]) == 1
    names = [s[0] for s in R.STUDIES]
    # Two lanes: the first two started are the two longest; each line is tagged with its study.
    by_length = sorted(names, key=lambda n: -R.QUICK_SECONDS[n])
    assert {n for n, _ in started[:2]} == set(by_length[:2])
    assert sorted(started) == sorted((n, n) for n in names)
    report = (tmp_path / "REPORT.md").read_text()
    rows = [ln.split("|")[1].strip() for ln in report.splitlines() if ln.startswith("| ")
            and ln.split("|")[1].strip() in names]
    assert rows == names
    # One at a time (the default without --quick): no tags, the studies' order.
    started.clear()
    assert main(["reproduce", "--out", str(tmp_path / "full")]) == 1
    assert started == [(n, None) for n in names]


def test_a_studys_stderr_is_tagged_line_by_line_with_a_progress_bar_once(capfd):
    script = ("import sys\n"
              "for i in range(3): sys.stderr.write(f'\\rstep {i}/3'); sys.stderr.flush()\n"
              "sys.stderr.write('\\nsecond line \\u00e9\\n\\nboom: the last line\\n')\n"
              "sys.exit(3)\n")
    code, last = R._run_teeing_stderr([sys.executable, "-c", script], ".", None, tag="demo")
    assert (code, last) == (3, "boom: the last line")
    err = capfd.readouterr().err.splitlines()
    assert err == ["[demo] step 2/3", "[demo] second line \u00e9", "[demo] boom: the last line"]
    # Untagged, the bytes pass through as they come (the progress bar stays live).
    code, last = R._run_teeing_stderr([sys.executable, "-c", script], ".", None)
    assert (code, last) == (3, "boom: the last line")
    assert capfd.readouterr().err.startswith("\rstep 0/3\rstep 1/3\rstep 2/3\nsecond line")


def test_jobs_below_one_is_one_line(capsys):
    for bad in ("0", "-1", "two"):
        assert main(["reproduce", "--jobs", bad]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "--jobs" in err[0] and bad in err[0]
