"""Measurement dropout (fault injection): the measured state and speed are held.

A periodic system sampled at the tracker's rate: at each sample, with probability
``rate`` (seeded, so a run is repeatable), the measurement is *not* refreshed and the
last received value is held, as a stale GPS/IMU frame would be. Outputs ``state`` and
``speed`` carry the (possibly stale) measurement; ``dropouts`` counts the held samples.
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem


class SensorDropout(LeafSystem):
    """``state`` (4) and ``speed`` (1) passed through, or held over sample periods that drop.

    Sample period k (``[k T, (k+1) T)``) drops with probability ``rate``, decided by a
    generator seeded with ``(seed, k)``: repeatable and independent of evaluation order.
    Outside dropped periods the measurement passes through unchanged (no added delay); in a
    dropped period the value of the last good sample is held.
    """

    def __init__(self, *, rate: float, period: float, seed: int = 0):
        super().__init__()
        if not 0.0 <= rate <= 1.0:
            raise ValueError(f"sensor dropout rate must be in [0, 1], got {rate}")
        self.rate, self.period, self.seed = rate, period, seed
        self._state_in = self.DeclareVectorInputPort("state_in", 4)
        self._speed_in = self.DeclareVectorInputPort("speed_in", 1)
        # [state (4), speed (1), has_sample (1), dropouts (1)] of the last good sample
        self._xd = self.DeclareDiscreteState(BasicVector(np.zeros(7)))
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._sample)
        deps = {self.xd_ticket(), self.all_input_ports_ticket(), self.time_ticket()}
        self.DeclareVectorOutputPort("state", 4, self._calc_state, prerequisites_of_calc=deps)
        self.DeclareVectorOutputPort("speed", 1, self._calc_speed, prerequisites_of_calc=deps)

    def dropped(self, k: int) -> bool:
        """Whether sample period k drops (the first sample never does)."""
        if k <= 0 or self.rate <= 0.0:
            return False
        return bool(np.random.default_rng([self.seed, k]).random() < self.rate)

    def _period_index(self, t: float) -> int:
        return int(np.floor(t / self.period + 1e-9))

    def _sample(self, context, discrete_state):
        xd = context.get_discrete_state(self._xd).get_value().copy()
        if self.dropped(self._period_index(context.get_time())):
            xd[6] += 1.0
        else:
            xd[:4] = self._state_in.Eval(context)
            xd[4] = self._speed_in.Eval(context)[0]
            xd[5] = 1.0
        discrete_state.get_mutable_vector(self._xd).SetFromVector(xd)

    def _held(self, context):
        xd = context.get_discrete_state(self._xd).get_value()
        if xd[5] < 0.5 or not self.dropped(self._period_index(context.get_time())):
            return self._state_in.Eval(context), self._speed_in.Eval(context)
        return xd[:4], xd[4:5]

    def _calc_state(self, context, output):
        output.SetFromVector(self._held(context)[0])

    def _calc_speed(self, context, output):
        output.SetFromVector(self._held(context)[1])

    def dropouts(self, context) -> int:
        """Dropped samples so far in ``context`` (this system's own context)."""
        return int(context.get_discrete_state(self._xd).get_value()[6])
