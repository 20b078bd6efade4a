"""Two small dense inverses of the hierarchy, from the compiled core (``controller/core/linalg.c``).

The hierarchy needs only inverses of symmetric positive-definite matrices (M and the task inertias'
inverses) and of a unit lower-triangular one (eq. 14-15). A matrix that is not positive definite
raises ``np.linalg.LinAlgError``, as numpy does.
"""

from __future__ import annotations

from .ccontroller import spd_inverse, unit_lower_inverse

__all__ = ["spd_inverse", "unit_lower_inverse"]
