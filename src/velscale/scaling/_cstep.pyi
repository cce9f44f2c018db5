# Stub of the optional C extension built from _cstep.c (the C call path of VelocityScaler.step).
from typing import Any

import numpy as np
from numpy.typing import NDArray

ABI: int

def bind(address: int, record: type[tuple[Any, ...]], /) -> None: ...
def step(ws: NDArray[np.float64], c: object, t: object, faults: int, /) -> Any: ...
