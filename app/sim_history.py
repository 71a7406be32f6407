"""The samples of a tab's running simulation that its live plots and the 3D trace show."""

from __future__ import annotations

import threading
from dataclasses import dataclass, field

import numpy as np

__all__ = ["HISTORY_LEN", "SimHistory"]

HISTORY_LEN = 1800  # samples kept for the live plots
Vec3 = tuple[float, float, float]
Vec = tuple[float, ...]  # one entry per joint


@dataclass
class SimHistory:
    """Samples of the running simulation for the live plots (one row per display frame).

    Written by its session's update thread; read by it and, for students who follow a
    lecturer's simulation, by theirs: each method takes the lock.
    """

    t: list[float] = field(default_factory=list)
    q: list[Vec] = field(default_factory=list)
    T: list[float] = field(default_factory=list)
    V: list[float] = field(default_factory=list)
    ee: list[Vec3] = field(default_factory=list)
    appended: int = 0  # samples ever appended: changes even when the lists are full
    _lock: threading.Lock = field(default_factory=threading.Lock, repr=False, compare=False)

    def __len__(self) -> int:
        return len(self.t)

    def clear(self) -> None:
        with self._lock:
            for lst in (self.t, self.q, self.T, self.V, self.ee):
                lst.clear()

    def append(self, t: float, q: Vec, T: float, V: float, ee: Vec3) -> None:
        with self._lock:
            self.appended += 1
            self.t.append(t)
            self.q.append(q)
            self.T.append(T)
            self.V.append(V)
            self.ee.append(ee)
            if len(self.t) > HISTORY_LEN:
                for lst in (self.t, self.q, self.T, self.V, self.ee):
                    del lst[: len(lst) - HISTORY_LEN]

    def end_effector(self, last: int) -> np.ndarray:
        """The last ``last`` end-effector positions, shape (n, 3) [m]."""
        with self._lock:
            return np.array(self.ee[-last:], dtype=np.float32).reshape(-1, 3)

    def arrays(self) -> dict[str, np.ndarray]:
        with self._lock:
            n = len(self.q[0]) if self.q else 3  # the arm's joints
            return {"t": np.array(self.t), "q": np.array(self.q).reshape(-1, n),
                    "T": np.array(self.T), "V": np.array(self.V),
                    "ee": np.array(self.ee).reshape(-1, 3)}
