import os
from typing import Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

Rgb = Union[float, Sequence[float]]

def phong(
    wo: Sequence[float], n: float, rho_d: Rgb, rho_s: Rgb, u: npt.ArrayLike
) -> Tuple[npt.NDArray[np.float32], npt.NDArray[np.float32]]: ...
def env(
    map_path: Union[str, os.PathLike[str]],
    u: npt.ArrayLike,
    *,
    mapping: Optional[str] = None,
    filter: Optional[str] = None,
) -> Tuple[npt.NDArray[np.float32], npt.NDArray[np.float32]]: ...
