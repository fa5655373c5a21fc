# Type stubs of the flocksweep package. Defaults are written `...`: their values come from the
# engine's parameter table at import time (see `inspect.signature(flocksweep.run)`).
import os
from pathlib import Path
from typing import Any, Callable, Dict, Literal, NamedTuple, Optional, Tuple, Union

import numpy as np
import numpy.typing as npt
import pyarrow as pa
import xarray as xr  # optional: only Sweep.to_xarray needs it (pip install xarray)

__version__: str

class SpecError(ValueError): ...

class Progress(NamedTuple):
    done: int
    total: int
    failed: int
    rate: Optional[float]
    eta_s: Optional[float]
    level: Optional[int]
    levels: Optional[int]
    line: Optional[str] = ...
    warning: bool = ...

SpecLike = Union[str, os.PathLike[str], Dict[str, Any]]
PathLike = Union[str, os.PathLike[str]]

class Run:
    observables: Dict[str, Any]
    states: pa.Table
    def __init__(self, observables: Dict[str, Any], states: pa.Table) -> None: ...
    @property
    def steps(self) -> list[int]: ...
    def positions(
        self, step: Optional[int] = ...
    ) -> Tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.float64]]: ...

class Sweep:
    dir: Path
    outcome: Optional[Dict[str, Any]]
    def __init__(self, dir: PathLike, outcome: Optional[Dict[str, Any]] = ...) -> None: ...
    @property
    def spec(self) -> str: ...
    @property
    def name(self) -> str: ...
    @property
    def runs(self) -> pa.Table: ...
    @property
    def summary(self) -> pa.Table: ...
    @property
    def mesh(self) -> Optional[pa.Table]: ...
    def to_xarray(self, table: Literal["summary", "mesh", "runs"] = ...) -> xr.Dataset: ...
    def status(self) -> Dict[str, Any]: ...
    def replay(
        self,
        point: Optional[int] = ...,
        realization: int = ...,
        *,
        record_every: Optional[int] = ...,
        key: Optional[str] = ...,
        kernel: Optional[str] = ...,
    ) -> Run: ...

def run(
    *,
    model: Literal["flocking", "aggregation"] = ...,
    n: int = ...,
    l: float = ...,
    v: float = ...,
    r: float = ...,
    k: float = ...,
    noise: float = ...,
    dt: float = ...,
    t_end: float = ...,
    sample_every: int = ...,
    a: float = ...,
    b: float = ...,
    noise_scheme: Literal["euler-maruyama", "drift-d", "drift-sqrt2d"] = ...,
    window: float = ...,
    seed: int = ...,
    realization: int = ...,
    record_every: Optional[int] = ...,
    init: Any = ...,
    kernel: Optional[str] = ...,
) -> Run: ...
def sweep(
    spec: SpecLike,
    *,
    out: Optional[PathLike] = ...,
    threads: Optional[int] = ...,
    force: bool = ...,
    kernel: Optional[str] = ...,
    progress: Union[bool, Callable[[Progress], Any]] = ...,
) -> Sweep: ...
def plan(spec: SpecLike) -> Dict[str, Any]: ...
def kernels() -> Dict[str, bool]: ...
def load(dir: PathLike) -> Sweep: ...
def status(dir: PathLike) -> Dict[str, Any]: ...
