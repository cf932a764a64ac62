"""Numerical tolerances of the core, defined once for the numpy reference and the compiled kernels.

- ``PSI_MAX``: a steering angle must stay below this magnitude (rad); at pi/2 the wheel's rolling
  direction is across the body and the rows of step (1) are singular (conventions §4, §8).
- ``SINGULAR``: a candidate motion whose step-(1) determinant is below this (times ``max(1, |radius|)``
  on arcs) is singular and skipped (above-cap rule 1, user guide §1).
- ``CAP_TOL``: relative slack on the cap when comparing a candidate's rates to it (rounding).
"""

from __future__ import annotations

import math

__all__ = ["PSI_MAX", "SINGULAR", "CAP_TOL"]

PSI_MAX = math.pi / 2 - 1e-3
SINGULAR = 1e-9
CAP_TOL = 1e-12
