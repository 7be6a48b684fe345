"""The real-data study's posture overlay (``experiments.estimation_mocap.report.skeleton_figure``)
is rendered from the MuJoCo scene, one picture per (posture source, frame), and falls back to
the stick figures where MuJoCo cannot render; a figure of the development participant alone
says so in its caption."""

from __future__ import annotations

import io

import numpy as np
import pytest

import kinematics as K
import teleop as T
from experiments.estimation_mocap import report
from experiments.estimation_mocap.run import ESTIMATORS


def _results(pid="ADL001", code="DR1", n=12):
    rng = np.random.default_rng(0)
    base = np.radians([5.0, 0, 0, 40, 10, 0, 80, 0, 0, 0])
    series = {name: base + 0.05 * rng.normal(size=(n, 10)) for name in ("reference", *ESTIMATORS)}
    series["params"] = K.params_from_height(1.75)
    return {"_series": {(pid, code): series}}


def _image(data: bytes) -> np.ndarray:
    import matplotlib.image as mpimg

    return mpimg.imread(io.BytesIO(data), format="png")


def test_the_overlay_renders_each_source_and_frame(monkeypatch):
    try:
        T.render_posture(np.zeros(10), width=16, height=16)
    except T.RenderUnavailable:
        pytest.skip("no OpenGL context for MuJoCo here (MUJOCO_GL=egl on this machine)")
    calls = []
    render = T.render_posture

    def counting(q, params, **kw):
        calls.append(np.asarray(q))
        return render(q, params, **kw)

    monkeypatch.setattr(T, "render_posture", counting)
    results = _results()
    png = report.skeleton_figure(results, list(results["_series"]))
    assert _image(png).ndim == 3
    # 4 sources x 4 frames, the reference first at each of the documented frames
    assert len(calls) == len(report.FRAMES) * (1 + len(ESTIMATORS))
    ser = results["_series"][("ADL001", "DR1")]
    k = int(round(report.FRAMES[1] * (len(ser["reference"]) - 1)))
    np.testing.assert_array_equal(calls[len(ESTIMATORS) + 1], ser["reference"][k])


def test_without_gl_the_stick_figures_are_drawn(monkeypatch, capsys):
    def unavailable(*args, **kwargs):
        raise T.RenderUnavailable("no OpenGL context (test)")

    monkeypatch.setattr(T, "render_posture", unavailable)
    results = _results()
    png = report.skeleton_figure(results, list(results["_series"]))
    assert _image(png).ndim == 3
    assert "drawing stick figures instead" in capsys.readouterr().err


def test_the_caption_says_when_only_the_development_participant_is_drawn():
    assert "development participant ADL001" in report._caption([("ADL001", "DR1")])
    assert report._caption([("ADL002", "DR1"), ("ADL003", "CR1")]) == ""
