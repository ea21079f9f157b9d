"""Rollouts of the Gymnasium environment `larvamech/Crawl-v0`: a random policy and the paper's
local positive feedback, u_j = -beta * (strain rate of segment j), clamped into [0, d].

    pip install ./crates/larvamech-py gymnasium
    python examples/python/gym_rollout.py
"""

import gymnasium as gym
import numpy as np

import larvamech.gym  # noqa: F401  (registers larvamech/Crawl-v0)


def rollout(env, policy, seed):
    obs, _ = env.reset(seed=seed)
    total, progress, work, done = 0.0, 0.0, 0.0, False
    while not done:
        obs, reward, terminated, truncated, info = env.step(policy(obs))
        total += reward
        progress += info["progress"]
        work += info["muscle_work"]
        done = terminated or truncated
    return total, progress, work


env = gym.make("larvamech/Crawl-v0", max_steps=6000)  # 60 time units at frame_skip 10
segments = env.action_space.shape[0]
rng = np.random.default_rng(0)
d = float(env.action_space.high[0])


def random_policy(obs):
    return rng.uniform(0.0, d, size=segments)


def feedback_policy(obs, beta=0.105):
    return np.clip(-beta * obs[segments : 2 * segments], 0.0, d)


for name, policy in [("random", random_policy), ("feedback", feedback_policy)]:
    total, progress, work = rollout(env, policy, seed=0)
    print(f"{name:>8}: return {total:+.4f}, centre of mass moved {progress:+.4f}, muscle work {work:.4f}")
env.close()
