"""Cost of a step of the Gymnasium environment against the engine's control step.

    python bench/python_env.py        (in a venv with ./crates/larvamech-py and gymnasium)

Prints, from one run: environment steps per second (gymnasium's `env.step`, the default
CrawlEnv on the ring, as in BENCHMARKS.md: N = 11, frame_skip = 10, dt = 1e-3), the extension's own step call per second (no
Python environment around it), and the engine's cost of one control step (10 engine steps),
measured from the same call with frame_skip = 10000 so that the call overhead vanishes.
"""

import time

import numpy as np

import larvamech as lm
from larvamech.gym import CrawlEnv


def rate(fn, seconds=2.0):
    n, start = 0, time.perf_counter()
    while True:
        for _ in range(200):
            fn()
        n += 200
        elapsed = time.perf_counter() - start
        if elapsed >= seconds:
            return n / elapsed


env = CrawlEnv(topology="ring", max_steps=10**9)
env.reset(seed=0)
action = np.full(env.action_space.shape, 0.05)
env_rate = rate(lambda: env.step(action))

stepper = lm._larvamech.Stepper(env.model, 10, 1e-3)
x0 = [0.0] * 10 + [-2.0]
stepper.reset(x0, [0.0] * 11)
call_rate = rate(lambda: stepper.step(action))

long = lm._larvamech.Stepper(env.model, 10_000, 1e-3)
long.reset(x0, [0.0] * 11)
engine_step_s = 1.0 / rate(lambda: long.step(action)) / 10_000
control_step_s = 10 * engine_step_s

print("| measure | value |")
print("|---|---|")
print(f"| env.step (gymnasium, frame_skip = 10), steps/s | {env_rate:.0f} |")
print(f"| extension step call alone, calls/s | {call_rate:.0f} |")
print(f"| engine, one control step (10 engine steps), us | {control_step_s * 1e6:.2f} |")
print(f"| env.step cost / engine control-step cost | {1.0 / env_rate / control_step_s:.1f}x |")
