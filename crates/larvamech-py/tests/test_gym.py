"""The Gymnasium environment: conformance, determinism, and agreement with simulate."""

from __future__ import annotations

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")

import larvamech as lm  # noqa: E402
import larvamech.gym as lgym  # noqa: E402


def test_check_env_passes():
    from gymnasium.utils.env_checker import check_env

    check_env(lgym.CrawlEnv(max_steps=50))


def test_registered():
    env = gym.make("larvamech/Crawl-v0", max_steps=5)
    obs, _ = env.reset(seed=1)
    assert obs.shape == env.observation_space.shape == (11 + 11 + 11,)
    env.close()


def test_reset_is_deterministic():
    env = lgym.CrawlEnv()
    a, _ = env.reset(seed=7)
    b, _ = env.reset(seed=7)
    c, _ = env.reset(seed=8)
    assert a.tobytes() == b.tobytes() and a.tobytes() != c.tobytes()
    rng = np.random.default_rng(0)
    actions = rng.uniform(0, 0.1, size=(20, 11))
    runs = []
    for _ in range(2):
        env.reset(seed=7)
        runs.append([env.step(act)[:2] for act in actions])
    assert [(o.tobytes(), r) for o, r in runs[0]] == [(o.tobytes(), r) for o, r in runs[1]]


def test_observation_and_reward_are_what_the_docs_say():
    env = lgym.CrawlEnv(init_noise=0.0, work_cost=0.0)
    obs, _ = env.reset(seed=0)
    s = 11
    assert obs[s - 1] == pytest.approx(2.0)            # the head-tail link, head pushed back
    assert np.all(obs[2 * s :] == 1.0)                 # everything at rest at the start
    com0 = env.x.mean()
    _, reward, *_ = env.step(np.zeros(s))
    assert reward == pytest.approx(env.x.mean() - com0, abs=1e-15)


def test_feedback_rollout_reproduces_simulate():
    beta, steps = 0.105, 3000
    env = lgym.CrawlEnv(frame_skip=1, max_steps=steps, init_noise=0.01)
    obs, _ = env.reset(seed=3)
    policy = lgym.feedback_policy(env, beta)
    xs = []
    for _ in range(steps):
        obs, *_ = env.step(policy(obs))
        xs.append(env.x)
    x0, _ = env.initial_state
    r = lm.simulate(env.model, x0=x0, control={"kind": "feedback", "beta": beta}, t_end=steps * 1e-3,
                    record_every=1)
    assert np.array_equal(np.array(xs), r.x[1:])
    assert r.summary["movements"] > 0 and np.ptp(r.x[:, 0]) > 0
