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
    # The library's default body: the rigid link, so 10 segments of 11 nodes.
    assert env.unwrapped.model.topology == lm.Model().topology == "rigid"
    assert obs.shape == env.observation_space.shape == (10 + 10 + 11,)
    assert env.action_space.shape == (10,)
    env.close()
    ring = gym.make("larvamech/Crawl-v0", topology="ring", max_steps=5)
    assert ring.observation_space.shape == (11 + 11 + 11,)
    ring.close()


def test_reset_is_deterministic():
    env = lgym.CrawlEnv()
    a, _ = env.reset(seed=7)
    b, _ = env.reset(seed=7)
    c, _ = env.reset(seed=8)
    assert a.tobytes() == b.tobytes() and a.tobytes() != c.tobytes()
    rng = np.random.default_rng(0)
    actions = rng.uniform(0, 0.1, size=(20, env.action_space.shape[0]))
    runs = []
    for _ in range(2):
        env.reset(seed=7)
        runs.append([env.step(act)[:2] for act in actions])
    assert [(o.tobytes(), r) for o, r in runs[0]] == [(o.tobytes(), r) for o, r in runs[1]]


@pytest.mark.parametrize("topology, s, head", [("rigid", 10, 9), ("ring", 11, 9)])
def test_observation_and_reward_are_what_the_docs_say(topology, s, head):
    env = lgym.CrawlEnv(topology=topology, init_noise=0.0, work_cost=0.0)
    obs, _ = env.reset(seed=0)
    assert len(env._segments) == s
    # Strain = x_head - x_tail of each segment: the head node pushed back 2 compresses the
    # head segment (nodes 9-10) by 2; the ring's link segment (tail 10, head 0) is stretched.
    assert env._segments[head].tolist() == [9, 10]
    assert obs[head] == pytest.approx(-2.0)
    if topology == "ring":
        assert obs[s - 1] == pytest.approx(2.0)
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
