"""The Mamdani fuzzy inference system that integrates traction and yaw control (paper section IV-E, Table II).

Inputs (normalised by the caller, see :meth:`MamdaniFis.normalise`):
  e   yaw-rate error gamma_err = gamma - gamma_des (eq. 45) / ``fis.yaw_rate_error_range``, clipped to [-1, 1];
      sets NL NS Z PS PL.
  s   slip ratio lambda of the motor's own wheel / ``fis.slip_ratio_range``, clipped to [0, 1] (non-braking only,
      so negative slip reads as 0); sets VS S M L VL.
Output per rear motor: the normalised corrective voltage factor V_corr in [-1, 1]; sets NL NS Z PS PL.

Inference, exactly as the paper states: triangular membership functions (a, b, c) from ``fis.*``; one rule per
(slip set, error set) cell of the motor's table; AND = min; implication = min (each consequent set clipped at its
rule's firing strength); aggregation = max over rules and sets; centroid defuzzification.

Centroid on a discretised universe: V_corr in [-1, 1] is sampled at ``fis.output_points`` equally spaced points
(default 401, step h = 0.005, every default breakpoint on the grid) and the centroid is that of the piecewise-
linear interpolant through the samples (area and first moment integrated exactly segment by segment, i.e. the
trapezoid rule for the area and Simpson-exact weights for the moment). The interpolant differs from the true
aggregated membership only in grid cells holding a kink that is not a grid point: a clipped set's plateau
corners and the crossings of neighbouring sets. A kink of slope change |D| costs at most |D| h^2 / 8 of area;
with the default sets (slopes +-2) at most 4 active sets x 2 corners x 2 + 3 crossings x 4 = 28 of slope change
occur, the centroid moves by at most max|y - c| = 2 times the area error over the aggregated area, and the
area is at least 0.1875 (some rule always fires at >= 0.5 on these partitions; NL clipped at 0.5 has that area):
|error| <= 2 x 28 h^2 / 8 / 0.1875 = 37.3 h^2 = 9.3e-4 at h = 0.005. At the set centres (one rule at strength
1, every kink on the grid) the result is exact to rounding.

Paper sign convention and Table II: the table is stabilising only if a positive yaw rate is CLOCKWISE (its row
yaw-rate error NL gives the left motor PL and the right NL, a clockwise moment, the cure for too little
clockwise yaw); the paper's differential action (R_l = R + t/2 for delta > 0) says the same: its positive
steering turns right (SAE J670). In REP 103 (counter-clockwise positive) the error sets mirror: the paper's
error label NL is our PL, NS is PS. :func:`rule_tables` therefore reverses the error columns of each motor's
printed table; the motors (physical left and right) stay. With the resolved cells below the result is the
mirror image the car's symmetry demands, left(e, s) = right(-e, s), so in REP 103 the left motor effectively
runs the paper's "Right Motor" table.

Paper gap, cells marked "N" (row S, column Z, both motors): read by ``fis.ambiguous_n_reading``, default NS:
the Z column then falls monotonically with slip (Z, NS, NS, NL, NL), which is the text's "when a high slip ratio
is detected, both correction factors are shifted more towards the negative values"; NL would cut harder at small
slip than at medium slip.

Paper erratum, right motor row VL column Z: printed NS, but the left motor's (VL, Z) is NL, and so is the right
motor's (L, Z). At zero yaw-rate error the two motors must get the same factor (otherwise a straight-line
wheelspin would yaw the car), and very large slip must cut at least as hard as large slip: the cell is NL.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from edtsc_common.scalar import clamp
from edtsc_control.params import FisParams

SIGNED_LABELS = ("NL", "NS", "Z", "PS", "PL")  # yaw-rate error and V_corr sets, index 0..4
SLIP_LABELS = ("VS", "S", "M", "L", "VL")  # slip-ratio sets, index 0..4

# Table II as printed in the paper's LaTeX: rows slip VS..VL, columns yaw-rate error NL..PL in the PAPER's sign
# convention (clockwise-positive yaw, see the module docstring), cells V_corr.
PAPER_TABLE_LEFT: tuple[tuple[str, ...], ...] = (
    ("PL", "PL", "Z", "NL", "NL"),  # VS
    ("PL", "PS", "N", "NS", "NL"),  # S
    ("PS", "Z", "NS", "NL", "NL"),  # M
    ("PS", "Z", "NL", "NS", "NL"),  # L
    ("Z", "Z", "NL", "NL", "NL"),  # VL
)
PAPER_TABLE_RIGHT: tuple[tuple[str, ...], ...] = (
    ("NL", "NL", "Z", "PL", "PL"),  # VS
    ("NL", "NS", "N", "PS", "PL"),  # S
    ("NL", "NL", "NS", "Z", "PS"),  # M
    ("NL", "NS", "NL", "Z", "PS"),  # L
    ("NL", "NL", "NS", "Z", "Z"),  # VL
)
_ERRATUM_RIGHT_VL_Z = (4, 2, "NL")  # (slip row, error column, corrected cell): printed NS, see the docstring


def resolved_paper_tables(n_reading: str = "NS") -> tuple[tuple[tuple[str, ...], ...], tuple[tuple[str, ...], ...]]:
    """Table II (left, right) in the paper's convention with the "N" cells read as ``n_reading`` and the right
    motor's (VL, Z) erratum corrected."""
    if n_reading not in ("NS", "NL"):
        raise ValueError(f"n_reading must be NS or NL, got {n_reading!r}")

    def resolve(table: tuple[tuple[str, ...], ...]) -> list[list[str]]:
        return [[n_reading if cell == "N" else cell for cell in row] for row in table]

    left = resolve(PAPER_TABLE_LEFT)
    right = resolve(PAPER_TABLE_RIGHT)
    row, column, cell = _ERRATUM_RIGHT_VL_Z
    right[row][column] = cell
    return tuple(tuple(r) for r in left), tuple(tuple(r) for r in right)


def rule_tables(n_reading: str = "NS") -> tuple[tuple[tuple[str, ...], ...], tuple[tuple[str, ...], ...]]:
    """The rule tables (left motor, right motor) in REP 103 signs: rows slip VS..VL, columns yaw-rate error
    NL..PL with gamma counter-clockwise positive. The paper's error columns reversed (module docstring)."""
    left, right = resolved_paper_tables(n_reading)
    return tuple(row[::-1] for row in left), tuple(row[::-1] for row in right)


def _table_indices(table: tuple[tuple[str, ...], ...]) -> np.ndarray:
    return np.array([[SIGNED_LABELS.index(cell) for cell in row] for row in table], dtype=np.int64)


@njit(cache=True)
def _triangle(x: float, a: float, b: float, c: float) -> float:
    """Membership of x in the triangle (a, b, c), a < b < c: 0 outside (a, c), 1 at b, linear between."""
    if x <= a or x >= c:
        return 0.0
    if x <= b:
        return (x - a) / (b - a)
    return (c - x) / (c - b)


@njit(cache=True)
def _motor(mu_error: np.ndarray, mu_slip: np.ndarray, rules: np.ndarray, output_mf: np.ndarray,
           area_weights: np.ndarray, moment_weights: np.ndarray) -> float:
    """V_corr of one motor from the input memberships (Mamdani min-min-max, centroid)."""
    strength = np.zeros(5)
    for j in range(5):  # slip set
        if mu_slip[j] <= 0.0:
            continue
        for i in range(5):  # yaw-rate error set
            w = min(mu_error[i], mu_slip[j])  # AND = min
            k = rules[j, i]
            if w > strength[k]:  # aggregation over rules with the same consequent = max
                strength[k] = w
    area = 0.0
    moment = 0.0
    for n in range(output_mf.shape[1]):
        f = 0.0
        for k in range(5):
            cut = strength[k]
            if cut > 0.0:
                value = min(output_mf[k, n], cut)  # implication = min
                if value > f:  # aggregation over sets = max
                    f = value
        area += f * area_weights[n]
        moment += f * moment_weights[n]
    if area <= 0.0:  # no rule fires (only possible with user sets that leave gaps): no correction
        return 0.0
    return moment / area


@njit(cache=True)
def _fis_pair(error: float, slip_left: float, slip_right: float, error_sets: np.ndarray, slip_sets: np.ndarray,
              rules_left: np.ndarray, rules_right: np.ndarray, output_mf: np.ndarray, area_weights: np.ndarray,
              moment_weights: np.ndarray) -> tuple[float, float]:
    """(V_corr,l, V_corr,r) for clipped normalised inputs: fuzzify, infer and defuzzify both motors."""
    mu_error = np.empty(5)
    mu_left = np.empty(5)
    mu_right = np.empty(5)
    for i in range(5):
        mu_error[i] = _triangle(error, error_sets[i, 0], error_sets[i, 1], error_sets[i, 2])
        mu_left[i] = _triangle(slip_left, slip_sets[i, 0], slip_sets[i, 1], slip_sets[i, 2])
        mu_right[i] = _triangle(slip_right, slip_sets[i, 0], slip_sets[i, 1], slip_sets[i, 2])
    left = _motor(mu_error, mu_left, rules_left, output_mf, area_weights, moment_weights)
    right = _motor(mu_error, mu_right, rules_right, output_mf, area_weights, moment_weights)
    return left, right


def centroid_weights(universe: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Weights (w_A, w_M) with area = sum w_A f and first moment = sum w_M f exact for the piecewise-linear
    interpolant of samples f on the (sorted) universe y: per segment h = y[i+1] - y[i], the area is
    h (f_i + f_i+1) / 2 and the moment h ((2 y_i + y_i+1) f_i + (y_i + 2 y_i+1) f_i+1) / 6."""
    y = np.asarray(universe, dtype=np.float64)
    h = np.diff(y)
    area = np.zeros_like(y)
    moment = np.zeros_like(y)
    area[:-1] += 0.5 * h
    area[1:] += 0.5 * h
    moment[:-1] += h * (2.0 * y[:-1] + y[1:]) / 6.0
    moment[1:] += h * (y[:-1] + 2.0 * y[1:]) / 6.0
    return area, moment


def triangle_membership(x: np.ndarray | float, abc: tuple[float, float, float]) -> np.ndarray:
    """Vectorised triangle membership (the same formula as the inference kernel), for plots and set-up."""
    a, b, c = abc
    x = np.asarray(x, dtype=np.float64)
    rising = (x - a) / (b - a)
    falling = (c - x) / (c - b)
    return np.clip(np.minimum(rising, falling), 0.0, 1.0)


class MamdaniFis:
    """Both rear motors' FIS (Table II), evaluated together by one compiled kernel (numba, cached).

    ``evaluate(e, s_left, s_right) -> (V_corr,l, V_corr,r)`` works on NORMALISED inputs (e in [-1, 1], s in
    [0, 1], clipped here) and returns the normalised correction factors in [-1, 1].
    """

    def __init__(self, params: FisParams) -> None:
        self.params = params
        self.universe = np.linspace(-1.0, 1.0, params.output_points)  # discretised V_corr universe
        self.table_left, self.table_right = rule_tables(params.ambiguous_n_reading)
        self._rules_left = _table_indices(self.table_left)
        self._rules_right = _table_indices(self.table_right)
        self._error_sets = np.array(params.yaw_rate_error_triangles, dtype=np.float64)
        self._slip_sets = np.array(params.slip_ratio_triangles, dtype=np.float64)
        self._output_mf = np.array([triangle_membership(self.universe, abc) for abc in params.correction_triangles])
        self._area_weights, self._moment_weights = centroid_weights(self.universe)
        self._error_scale = 1.0 / params.yaw_rate_error_range
        self._slip_scale = 1.0 / params.slip_ratio_range
        self.evaluate(0.0, 0.0, 0.0)  # compile (or load the cached machine code) now, not in the first control step

    def normalise(self, yaw_rate_error: float, slip_left: float, slip_right: float) -> tuple[float, float, float]:
        """Physical inputs (gamma_err [rad/s], lambda_l, lambda_r [-]) -> the clipped normalised FIS inputs."""
        e = clamp(yaw_rate_error * self._error_scale, -1.0, 1.0)
        s_left = clamp(slip_left * self._slip_scale, 0.0, 1.0)
        s_right = clamp(slip_right * self._slip_scale, 0.0, 1.0)
        return e, s_left, s_right

    def evaluate(self, error: float, slip_left: float, slip_right: float) -> tuple[float, float]:
        """(V_corr,l, V_corr,r) [-] for normalised inputs; a non-finite input is a ValueError (callers guard)."""
        if not (math.isfinite(error) and math.isfinite(slip_left) and math.isfinite(slip_right)):
            raise ValueError("MamdaniFis.evaluate: non-finite input")
        error = clamp(error, -1.0, 1.0)
        slip_left = clamp(slip_left, 0.0, 1.0)
        slip_right = clamp(slip_right, 0.0, 1.0)
        return _fis_pair(error, slip_left, slip_right, self._error_sets, self._slip_sets, self._rules_left,
                         self._rules_right, self._output_mf, self._area_weights, self._moment_weights)
