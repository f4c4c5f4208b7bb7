"""Depth as robots publish it: NaN and inf pixels read as no reading, wrong units refused.

The rule is one for ``GymPolicy``, the TorchRL transforms and the exported ONNX graph: a
non-finite pixel is no reading (0.0, the Kinect's), and depth that is not metres in [0, 100]
is refused with the conversion to use, where Python sees the frame.
"""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from qexplore import zoo

FRAME = (120, 160)  # the smallest frame a graph reads: fast to export and to run
#: What a pixel of a robot's depth frame holds: no reading in each of its forms, depth the
#: simulated camera sees (up to 4 m) and depth beyond its range.
PIXEL = (
    st.sampled_from([np.nan, np.inf, -np.inf, 0.0])
    | st.floats(0.0625, 4.0, width=32)
    | st.floats(4.0, 60.0, width=32)
)


@pytest.fixture(scope="module")
def policy():
    return zoo.GymPolicy("procedural")


@pytest.fixture(scope="module")
def session(tmp_path_factory):
    ort = pytest.importorskip("onnxruntime", reason="the export extra is not installed")
    path = zoo.export_onnx(
        "zoo:procedural", tmp_path_factory.mktemp("onnx") / "p.onnx", frame=FRAME
    )
    return ort.InferenceSession(str(path))


def _frame(value=1.5):
    return np.full((1, *FRAME), value, np.float32)


def test_gym_policy_reads_nan_and_inf_pixels_as_no_reading(policy):
    frame = _frame()
    unread = frame.copy()
    unread[:, :60] = np.nan
    unread[:, 60:70] = np.inf
    unread[:, 70:80] = -np.inf
    zeros = frame.copy()
    zeros[:, :80] = 0.0
    q = policy.q_values(unread)
    assert np.isfinite(q).all()
    np.testing.assert_array_equal(q, policy.q_values(zeros))
    np.testing.assert_array_equal(policy.q_values(_frame(np.nan)), policy.q_values(_frame(0.0)))


@pytest.mark.parametrize(
    "frame, cause",
    [
        (np.full((1, *FRAME), 2000, np.uint16), "floating-point depth in metres, got torch.uint16"),
        (_frame(2000.0), "values up to 2000, beyond 100 m: millimetres?"),
        (_frame(-1.5), "values down to -1.5"),
    ],
)
def test_gym_policy_refuses_depth_that_is_not_metres_and_names_the_conversion(policy, frame, cause):
    with pytest.raises(ValueError, match=cause) as refused:
        policy(frame)
    assert "DepthToMetres(scale=0.001)" in str(refused.value)


@settings(max_examples=30, deadline=None)
@given(frame=arrays(np.float32, (1, 1, *FRAME), elements=PIXEL, fill=PIXEL))
def test_onnx_and_torch_agree_on_any_robot_frame(policy, session, frame):
    command, q_onnx = session.run(["command", "q_values"], {"depth": frame})
    q_torch = policy.q_values(frame)
    assert np.isfinite(q_onnx).all() and np.isfinite(q_torch).all()
    np.testing.assert_allclose(q_onnx, q_torch, rtol=1e-5, atol=1e-4)
    top = np.sort(q_torch[0])
    if top[-1] - top[-2] > 1e-3:  # a near tie may fall either way within the tolerance
        assert int(command[0]) == int(q_torch.argmax())


def test_onnx_reads_all_nan_and_all_zero_frames_alike(policy, session):
    for value in (np.nan, np.inf, 0.0):
        frame = _frame(value)[None]
        command, q = session.run(["command", "q_values"], {"depth": frame})
        np.testing.assert_allclose(q, policy.q_values(_frame(0.0))[None], atol=1e-4)
        assert int(command[0]) == policy(_frame(0.0)[None])[0]
