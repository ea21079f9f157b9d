"""The exceptions of larvamech."""

from __future__ import annotations


class ConfigError(ValueError):
    """A config, model or call argument that cannot be used.

    The message is the command line's (``larvamech run`` prints the same text), naming the
    field, the value and what is allowed; ``field`` is the config path of the offending value
    (``"damping.zeta"``, ``"drive[0].omega"``, ``"initial.x[3]"``), or ``None`` when no single
    value is at fault.
    """

    def __init__(self, message: str, field: str | None = None) -> None:
        super().__init__(message)
        self.field = field

    def __reduce__(self):  # keep `field` across processes (Dask workers)
        return (type(self), (str(self), self.field))


class DivergenceError(ArithmeticError):
    """A run whose state stopped being finite.

    ``time`` is the time of the last finite state, ``node`` the first node that became
    non-finite and ``quantity`` ``"x"`` or ``"v"``. ``result`` is the :class:`SimulationResult`
    up to the last finite state.
    """

    def __init__(self, message: str, time: float, node: int, quantity: str, result=None) -> None:
        super().__init__(message)
        self.time = time
        self.node = node
        self.quantity = quantity
        self.result = result

    def __reduce__(self):
        return (type(self), (str(self), self.time, self.node, self.quantity, self.result))
