"""The array types of the package's signatures, written once.

``Floats`` is what a function accepts (any float dtype, converted inside); ``FloatArray``
is a float64 array, as most functions return. Units and frames are the
functions' own (metres, radians east of north, ``[north, east]``).
"""

from __future__ import annotations

from typing import TypeAlias

import numpy as np
from numpy.typing import NDArray

#: an input array of any float dtype (float32 particles, float64 poses)
Floats: TypeAlias = NDArray[np.floating]
#: a float64 array
FloatArray: TypeAlias = NDArray[np.float64]

__all__ = ["FloatArray", "Floats"]
