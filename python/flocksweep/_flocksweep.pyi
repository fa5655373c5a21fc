# The extension module (crates/flocksweep-py); use the `flocksweep` package instead.
from pathlib import Path
from typing import Any, Callable, Dict, List, Optional, Tuple

import numpy as np
import numpy.typing as npt
import pyarrow as pa

__version__: str

class SpecError(ValueError): ...

def param_table() -> List[Tuple[str, str, Any, str]]: ...
def model_names() -> List[str]: ...
def heading_models() -> List[str]: ...
def kernel_table() -> List[Tuple[str, str, bool]]: ...
def run_one(
    params: Dict[str, Any],
    seed: int,
    realization: int,
    record_every: Optional[int],
    init: Optional[
        Tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], Optional[npt.NDArray[np.float64]]]
    ],
    kernel_name: Optional[str],
) -> Tuple[str, pa.Table]: ...
def replay_job(
    dir: str,
    point: Optional[int],
    realization: int,
    key: Optional[str],
    record_every: Optional[int],
    kernel_name: Optional[str],
) -> Tuple[str, pa.Table, Optional[str]]: ...
def toml_from_json(json: str) -> str: ...
def sweep_dir(path: Optional[str], text: Optional[str], file: str, out: Optional[str]) -> Path: ...
def run_sweep(
    path: Optional[str],
    text: Optional[str],
    file: str,
    out: Optional[str],
    threads: Optional[int],
    force: bool,
    kernel_name: Optional[str],
    progress: Optional[Callable[[str, Any, Any], None]],
) -> Tuple[Path, Dict[str, Any]]: ...
def read_table(path: str) -> pa.Table: ...
def format_secs(seconds: float) -> str: ...
def format_rate(rate: float) -> str: ...
def folder_status(dir: str) -> Dict[str, Any]: ...
def plan_spec(path: Optional[str], text: Optional[str], file: str) -> Dict[str, Any]: ...
