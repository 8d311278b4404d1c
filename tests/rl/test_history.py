import numpy as np
import torch

from drlth.history import FrameHistory, stack_history, window_offsets


def test_window_offsets_hand_values():
    # T = 6: age 0 -> all slots the first frame; age 2 -> 2,2,2,2,1,0; age >= 5 -> 5..0
    assert window_offsets(np.array(0)).tolist() == [0, 0, 0, 0, 0, 0]
    assert window_offsets(np.array(2)).tolist() == [2, 2, 2, 2, 1, 0]
    assert window_offsets(np.array([7]), 3).tolist() == [[2, 1, 0]]


def test_stack_history_pads_with_first_frame():
    frames = np.arange(5)
    starts = np.array([True, False, False, True, False])
    out = stack_history(frames, starts, 3)
    assert out.tolist() == [[0, 0, 0], [0, 0, 1], [0, 1, 2], [3, 3, 3], [3, 3, 4]]


def test_frame_history_matches_reference_numpy_and_torch():
    rng = np.random.default_rng(0)
    E, N, T = 3, 20, 6
    frames = rng.integers(0, 255, (N, E, 4), dtype=np.int64)
    starts = rng.random((N, E)) < 0.2
    starts[0] = True
    ref = np.stack([stack_history(frames[:, e], starts[:, e], T) for e in range(E)], 1)
    h_np, h_t = FrameHistory(T), FrameHistory(T)
    for i in range(N):
        w_np = h_np.push(frames[i], starts[i])
        w_t = h_t.push(torch.from_numpy(frames[i]), starts[i])
        np.testing.assert_array_equal(w_np, ref[i])
        np.testing.assert_array_equal(w_t.numpy(), ref[i])


def test_peek_does_not_store():
    h = FrameHistory(3)
    h.push(np.array([[1.0], [2.0]]))
    w = h.peek(np.array([[9.0]]), np.array([1]))
    assert w.tolist() == [[[2.0], [2.0], [9.0]]]
    assert h.window[:, -1, 0].tolist() == [1.0, 2.0]
