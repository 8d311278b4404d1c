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


def test_all_window_forms_agree_with_the_reference():
    # shift_in (numpy, torch with a numpy or a tensor mask), the in-place buffer of the env's
    # stacks and the model's FrameCache give the reference windows, frame for frame
    from drlth.history import shift_in
    from drlth.models import FrameCache

    rng = np.random.default_rng(1)
    E, N, T = 4, 25, 6
    frames = rng.integers(0, 255, (N, E, 3), dtype=np.int64)
    starts = rng.random((N, E)) < 0.25
    starts[0] = True
    ref = np.stack([stack_history(frames[:, e], starts[:, e], T) for e in range(E)], 1)
    inplace = FrameHistory.allocate(E, T, (3,), np.int64)
    cache = FrameCache(E, history=T, dim=3)
    w_np = np.zeros((E, T, 3), np.int64)
    w_t = torch.zeros(E, T, 3, dtype=torch.int64)
    for i in range(N):
        w_np = shift_in(w_np, frames[i], starts[i])
        w_t = shift_in(w_t, torch.from_numpy(frames[i]), torch.from_numpy(starts[i]))
        inplace.push_inplace(frames[i])
        rows = np.flatnonzero(starts[i])
        inplace.restart_inplace(rows, frames[i][rows])
        fr, _ = cache.push(torch.from_numpy(frames[i]).float(), torch.zeros(E, 3), starts[i])
        for w in (w_np, w_t.numpy(), inplace.window, fr.numpy()):
            np.testing.assert_array_equal(w, ref[i])


def test_peek_can_restart_rows():
    h = FrameHistory(3)
    h.push(torch.tensor([[1.0], [2.0]]))
    w = h.peek(torch.tensor([[8.0], [9.0]]), np.array([0, 1]), np.array([False, True]))
    assert w.tolist() == [[[1.0], [1.0], [8.0]], [[9.0], [9.0], [9.0]]]
