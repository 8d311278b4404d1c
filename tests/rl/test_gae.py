import numpy as np

from drlth.rl.storage import compute_gae


def slow_gae(r, v, d, last, gamma, lam):
    S, E = r.shape
    adv = np.zeros((S, E))
    for e in range(E):
        for t in range(S):
            a, disc = 0.0, 1.0
            for k in range(t, S):
                nv = last[e] if k == S - 1 else v[k + 1, e]
                delta = r[k, e] + gamma * nv * (1 - d[k, e]) - v[k, e]
                a += disc * delta
                if d[k, e]:
                    break
                disc *= gamma * lam
            adv[t, e] = a
    return adv


def test_gae_lambda_one_is_discounted_return():
    # one env, episode ends after step 2, then runs to the end and bootstraps last_value
    r = np.array([[1.0], [2.0], [3.0], [4.0]], np.float32)
    v = np.array([[0.5], [0.2], [0.1], [0.3]], np.float32)
    d = np.array([[0.0], [0.0], [1.0], [0.0]], np.float32)
    last = np.array([10.0], np.float32)
    adv, ret = compute_gae(r, v, d, last, 0.9, 1.0)
    expect = [1 + 0.9 * 2 + 0.81 * 3, 2 + 0.9 * 3, 3.0, 4 + 0.9 * 10]
    np.testing.assert_allclose(ret[:, 0], expect, rtol=1e-6)
    np.testing.assert_allclose(adv[:, 0], np.array(expect) - v[:, 0], rtol=1e-6)


def test_gae_lambda_zero_is_td_error():
    r = np.array([[1.0], [2.0]], np.float32)
    v = np.array([[0.5], [0.2]], np.float32)
    d = np.zeros((2, 1), np.float32)
    adv, _ = compute_gae(r, v, d, np.array([1.0], np.float32), 0.99, 0.0)
    np.testing.assert_allclose(adv[:, 0], [1 + 0.99 * 0.2 - 0.5, 2 + 0.99 * 1.0 - 0.2], rtol=1e-6)


def test_gae_matches_slow_reference():
    rng = np.random.default_rng(1)
    S, E = 17, 3
    r = rng.normal(size=(S, E)).astype(np.float32)
    v = rng.normal(size=(S, E)).astype(np.float32)
    d = (rng.random((S, E)) < 0.2).astype(np.float32)
    last = rng.normal(size=E).astype(np.float32)
    adv, ret = compute_gae(r, v, d, last, 0.99, 0.95)
    np.testing.assert_allclose(adv, slow_gae(r, v, d, last, 0.99, 0.95), rtol=1e-5, atol=1e-5)
    np.testing.assert_allclose(ret, adv + v, rtol=1e-6)
