"""A Gymnasium environment of the crawling larva: ``larvamech.gym.CrawlEnv``, registered as
``"larvamech/Crawl-v0"`` when this module is imported (``gymnasium.make("larvamech.gym:larvamech/Crawl-v0")``
imports it for you).

Each step holds the action — one muscle tension per segment, in ``[0, d]`` — for ``frame_skip``
engine steps of ``dt`` (zero-order hold; the same engine and friction law as
:func:`larvamech.simulate`).

Observation (``float64``, length ``2 S + N`` for ``S`` segments and ``N`` nodes):
segment strains ``s_j = x_head - x_tail``, strain rates ``ṡ_j = v_head - v_tail``, then ``1.0``
for every node at rest (stuck: velocity exactly 0) and ``0.0`` for every node sliding.

Reward per step: the forward progress of the centre of mass over the step minus
``work_cost × |W|``, where ``W`` is the muscle work of the step (the ledger's ``muscle_work``,
``∫ (B u)ᵀ ẋ dt``). The episode is truncated after ``max_steps`` steps and terminated if the
state stops being finite.

The body is :class:`larvamech.Model`'s: ``topology=None`` (the default) is the library's default
body, the rigid head–tail link of the paper's text (``N - 1`` segments); ``"ring"`` adds the link
as a segment with its own muscle (``N`` segments), as in the paper's circulant Eq. 3.

``reset(seed=s)`` is deterministic: the body starts in the Fig. 4A pose (head segment
compressed by ``compression``) plus displacements drawn uniformly from
``±init_noise`` with the environment's seeded generator.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from . import _larvamech
from ._larvamech import Model

ENV_ID = "larvamech/Crawl-v0"


class CrawlEnv(gym.Env):
    """The larva as a Gymnasium environment (see the module documentation)."""

    metadata = {"render_modes": []}

    def __init__(
        self,
        nodes: int = 11,
        topology: str | None = None,
        zeta: float = 0.0,
        gamma: float = 0.9,
        gamma_fb: float = 0.9,
        gamma_ks: float = 0.1,
        d: float = 0.1,
        dt: float = 1e-3,
        frame_skip: int = 10,
        max_steps: int = 2000,
        work_cost: float = 0.1,
        compression: float = 2.0,
        init_noise: float = 0.01,
        scheme: str = "symplectic",
    ) -> None:
        super().__init__()
        if not np.isfinite(d):
            raise _larvamech_error(f"d = {d} is not allowed: the action space needs a finite muscle limit", "control.d")
        self.model = Model(nodes=nodes, topology=topology, zeta=zeta, gamma=gamma,
                           gamma_fb=gamma_fb, gamma_ks=gamma_ks, d=d)
        self._stepper = _larvamech.Stepper(self.model, frame_skip, dt, scheme)
        self._segments = np.array(self.model.segments, dtype=np.int64).reshape(-1, 2)
        self.max_steps = int(max_steps)
        self.work_cost = float(work_cost)
        self.compression = float(compression)
        self.init_noise = float(init_noise)
        n, s = self.model.nodes, len(self._segments)
        self.action_space = spaces.Box(low=0.0, high=d, shape=(s,), dtype=np.float64)
        low = np.concatenate([np.full(2 * s, -np.inf), np.zeros(n)])
        high = np.concatenate([np.full(2 * s, np.inf), np.ones(n)])
        self.observation_space = spaces.Box(low=low, high=high, dtype=np.float64)
        self._steps = 0
        self.initial_state: tuple[np.ndarray, np.ndarray] | None = None

    def _initial_x(self) -> np.ndarray:
        n = self.model.nodes
        x = np.zeros(n)
        x[n - 1] = -self.compression
        if self.init_noise > 0.0:
            x = x + self.np_random.uniform(-self.init_noise, self.init_noise, size=n)
        for i in self.model.pinned:
            x[i] = 0.0
        return x

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        x = self._initial_x()
        v = np.zeros(self.model.nodes)
        self._stepper.reset(x.tolist(), v.tolist())
        self.initial_state = (x, v)
        self._steps = 0
        return self._stepper.observe(), {"t": 0.0}

    def step(self, action):
        a = np.asarray(action, dtype=np.float64)
        progress, work, diverged = self._stepper.step(a)
        self._steps += 1
        reward = progress - self.work_cost * abs(work)
        obs = self._stepper.observe()
        if diverged:
            obs = np.nan_to_num(obs)
        info = {"t": self._stepper.time, "progress": progress, "muscle_work": work}
        return obs, float(reward), bool(diverged), self._steps >= self.max_steps, info

    @property
    def x(self) -> np.ndarray:
        """Displacements now."""
        return self._stepper.x

    @property
    def v(self) -> np.ndarray:
        """Velocities now."""
        return self._stepper.v


def _larvamech_error(message: str, field: str):
    from ._errors import ConfigError

    return ConfigError(message, field)


def feedback_policy(env: CrawlEnv, beta: float = 0.105):
    """The paper's local positive feedback as a policy: ``u_j = -β ṡ_j`` from the observed
    strain rates (the environment clamps it into ``[0, d]``), as ``control="feedback"`` does in
    :func:`larvamech.simulate`."""
    s = len(env._segments)

    def policy(obs: np.ndarray) -> np.ndarray:
        return -beta * obs[s : 2 * s]

    return policy


if ENV_ID not in gym.registry:
    gym.register(id=ENV_ID, entry_point=CrawlEnv)
