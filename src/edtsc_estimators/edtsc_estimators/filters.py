"""The first-order low-pass omega/(s + omega) in discrete time: the paper's Q-filter (eq. 12) and F(s) (eq. 30);
and a pure delay of whole control steps (:class:`DelayLine`).

Discretisation: Tustin (bilinear transform, s = (2/T)(z - 1)/(z + 1), no pre-warping):

    y_k = a y_{k-1} + b (u_k + u_{k-1}),   a = (2 - omega T)/(2 + omega T),   b = omega T/(2 + omega T)

Why Tustin and not ZOH: the filtered signals (motor current and speed, yaw rate, lateral acceleration) are
samples of continuous signals, not piecewise-constant ones. Tustin has unit DC gain and follows a ramp with
exactly the continuous filter's lag 1/omega (a + 2b = 1 and the ramp's steady offset is 1/omega), so the
disturbance observer's J_n omega_c omega cancellation (torque_observer.py) is exact at constant acceleration;
the ZOH equivalent would add half a sample of delay. The price, a frequency warping of omega to
(2/T) atan(omega T / 2), is 1.6 % at omega T = 0.5 (omega = 100 rad/s, T = 5 ms).
"""

from __future__ import annotations

from collections import deque


def tustin_lowpass_coefficients(cutoff: float, dt: float) -> tuple[float, float]:
    """(a, b) of the Tustin first-order low-pass above; cutoff [rad/s], dt [s]."""
    wt = cutoff * dt
    return (2.0 - wt) / (2.0 + wt), wt / (2.0 + wt)


class FirstOrderLowPass:
    """omega/(s + omega), Tustin-discretised. State: the last output y_{k-1} and input u_{k-1} (same unit as u).

    Unprimed (after construction or ``reset()``), the first ``update(u)`` starts from the steady state at u
    (output u, no start-up transient). ``reset(value)`` instead sets the past input and output to ``value``,
    e.g. 0 for a step response from rest.
    """

    __slots__ = ("_a", "_b", "_cutoff", "_dt", "_primed", "_u", "_y")

    def __init__(self, *, cutoff: float, dt: float):
        self._cutoff, self._dt = cutoff, dt
        self._a, self._b = tustin_lowpass_coefficients(cutoff, dt)
        self._y = 0.0
        self._u = 0.0
        self._primed = False

    def reset(self, value: float | None = None) -> None:
        if value is None:
            self._primed = False
            self._y = self._u = 0.0
        else:
            self._primed = True
            self._y = self._u = float(value)

    @property
    def output(self) -> float:
        return self._y

    def set_dt(self, dt: float) -> None:
        """The next update's step dt [s] (a measured, jittered period): Tustin's coefficients for that step, the
        state kept. The trapezoidal rule over the step's own width, so a jittered sequence integrates as the
        continuous filter does (to the rule's second-order error)."""
        if dt != self._dt:
            self._dt = dt
            self._a, self._b = tustin_lowpass_coefficients(self._cutoff, dt)

    def update(self, u: float) -> float:
        if not self._primed:
            self._primed = True
            self._y = self._u = u
            return u
        y = self._a * self._y + self._b * (u + self._u)
        self._y = y
        self._u = u
        return y


class DelayLine:
    """z^-n: ``push(u_k)`` returns u_{k-n}; before n values have been pushed, the oldest one there is (a signal held
    at its first value before the start). n = 0 returns u_k. Used for the steering command, which the car's
    measurements answer to one control step late (lateral/estimator.py, torque_observer.py)."""

    __slots__ = ("_history", "_steps")

    def __init__(self, steps: int):
        if steps < 0:
            raise ValueError(f"DelayLine: steps must be >= 0, got {steps!r}")
        self._steps = steps
        self._history: deque[float] = deque()

    def reset(self) -> None:
        self._history.clear()

    def push(self, value: float) -> float:
        history = self._history
        history.append(value)
        if len(history) > self._steps:
            return history.popleft()
        return history[0]
