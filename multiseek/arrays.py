"""The array types of the package's signatures, written once, and the sums over an axis
that the step's summaries share.

``Floats`` is what a function accepts (any float dtype, converted inside); ``FloatArray``
is a float64 array, as most functions return. Units and frames are the
functions' own (metres, radians east of north, ``[north, east]``).
"""

from __future__ import annotations

from typing import TypeAlias, cast

import numpy as np
from numpy.typing import NDArray

#: an input array of any float dtype (float32 particles, float64 poses)
Floats: TypeAlias = NDArray[np.floating]
#: a float64 array
FloatArray: TypeAlias = NDArray[np.float64]


def sum_last(x: Floats) -> Floats:
    """The sums over the last axis, ``np.add.reduce(x, axis=-1)``. Where that axis has one
    entry the sum is the entry plus 0.0 (what the reduction adds it to): one addition in
    place of the reduction's call, which costs microseconds at B = 1; the same numbers."""
    if x.shape[-1] == 1:
        return x[..., 0] + 0.0
    return cast("Floats", np.add.reduce(x, axis=-1))


def mean_last(x: Floats) -> Floats:
    """The means over the last axis as sum / count (what ``np.mean`` computes), the sum by
    ``sum_last``; a count of one divides nothing (``s / 1`` is ``s``)."""
    total = sum_last(x)
    return total if x.shape[-1] == 1 else cast("Floats", total / x.shape[-1])


__all__ = ["FloatArray", "Floats", "mean_last", "sum_last"]
