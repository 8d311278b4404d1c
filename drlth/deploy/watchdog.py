"""The watchdog of the Navigator: stale, missing or invalid inputs, exceptions, a stalled loop.

It keeps, per source, the stamp of the newest valid message and any standing fault; a
fault clears when the source delivers valid data again. :meth:`Watchdog.check` lists what
is wrong at time ``now``; the Navigator sends zero while the list is not empty. It has
no clock of its own: time comes in with every call (a simulated clock in the tests).
"""

from __future__ import annotations

import math

from drlth.deploy.config import Timeouts
from drlth.deploy.safety import TIME_EPS


class Watchdog:
    """Freshness and faults of the inputs, and the gaps of the control loop.

    :param timeouts: largest age of each source and of the loop [s].
    :param required: the sources that must be present and fresh (``fpv``, ``bev``,
        ``scan``, ``odom``; ``goal`` only needs to be present).
    """

    def __init__(self, timeouts: Timeouts, required: tuple[str, ...]) -> None:
        self.timeouts = timeouts
        self.required = required
        self.reset()

    def reset(self) -> None:
        """Forget every stamp, fault and tick."""
        self.stamps: dict[str, float] = {}
        self.faults: dict[str, str] = {}
        self.last_tick = -math.inf

    def timeout(self, source: str) -> float:
        """The age limit of ``source`` [s] (``inf`` for one without a timeout, the goal)."""
        return getattr(self.timeouts, f"{source}_s", math.inf)

    def seen(self, source: str, stamp: float) -> None:
        """A valid message of ``source`` taken at ``stamp``; clears the source's fault."""
        self.stamps[source] = stamp
        self.faults.pop(source, None)

    def fault(self, source: str, reason: str) -> None:
        """A standing fault of ``source`` (invalid data, an exception) until it clears."""
        self.faults[source] = reason

    def clear(self, source: str) -> None:
        """Clear the fault of ``source`` (e.g. the policy ran without an exception)."""
        self.faults.pop(source, None)

    def tick(self, now: float) -> float:
        """Record a control tick at ``now``; returns the gap since the previous one [s]."""
        gap = now - self.last_tick
        self.last_tick = now
        return gap

    def check(self, now: float) -> list[str]:
        """What is wrong at ``now`` (empty when all is well)."""
        reasons = [f"{s}: {r}" for s, r in self.faults.items()]
        for source in self.required:
            if source not in self.stamps:
                if source not in self.faults:
                    reasons.append(f"{source}: no data yet")
                continue
            age = now - self.stamps[source]
            if age > self.timeout(source) + TIME_EPS:
                reasons.append(f"{source}: stale ({age:.3f} s > {self.timeout(source):.3f} s)")
        return reasons
