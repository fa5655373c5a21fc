"""A sweep's Parquet tables as xarray Datasets: what :meth:`flocksweep.Sweep.to_xarray` does.

Pure numpy and pyarrow (xarray only builds the Dataset), so that the tests' pandas pivot is an
independent check of it.
"""

from __future__ import annotations

from typing import Any, Dict, List, Sequence, Tuple

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

TABLES = ("summary", "mesh", "runs")

# Integers up to 2^53 in magnitude are exact in float64; a column with larger ones (the u64
# seeds of `seeding = "independent"`) becomes object instead when it needs a missing value.
_EXACT = 2**53


def import_xarray() -> Any:
    """The xarray module, or an ImportError that says how to get it."""
    try:
        import xarray
    except ImportError as e:
        raise ImportError(
            "Sweep.to_xarray needs xarray, which is not installed: pip install xarray "
            "(or pip install './python[xarray]')"
        ) from e
    return xarray


def dims_of(table: pa.Table, params: Sequence[str], with_realization: bool) -> List[str]:
    """The parameter columns that take more than one value, in the parameter table's order,
    then ``realization`` when asked (the runs)."""
    dims = [
        p for p in params
        if p in table.column_names and pc.count_distinct(table[p]).as_py() > 1
    ]
    if with_realization:
        dims.append("realization")
    return dims


def _objects(col: pa.ChunkedArray) -> np.ndarray:
    """A column as an object array of Python values, NaN for null (pandas' missing value,
    which xarray makes of None in strings under pandas 3 anyway)."""
    out = np.empty(len(col), dtype=object)
    out[:] = [np.nan if v is None else v for v in col.to_pylist()]
    return out


def _plain(col: pa.ChunkedArray) -> np.ndarray:
    """A column without nulls as numpy: numbers as they are, anything else as object."""
    t = col.type
    if pa.types.is_integer(t) or pa.types.is_floating(t) or pa.types.is_boolean(t):
        return col.to_numpy()
    return _objects(col)


def _exact_in_float(col: pa.ChunkedArray) -> bool:
    """Whether float64 holds every value of an integer column exactly."""
    lo, hi = (v.as_py() for v in pc.min_max(col).values())
    return lo is None or (-_EXACT <= lo and hi <= _EXACT)


def _cells(col: pa.ChunkedArray, size: int, flat: np.ndarray, missing_cells: bool) -> np.ndarray:
    """The column's values scattered into `size` cells at `flat`, with the missing value of
    its type in the cells no row fills and where the file holds a null: NaN for floats; for
    ints and bools, their own dtype while nothing is missing, else float64 with NaN (True is
    1.0), or object with NaN for ints that float64 cannot hold exactly; object with NaN for
    strings."""
    t = col.type
    whole = col.null_count == 0 and not missing_cells
    counts = pa.types.is_integer(t) or pa.types.is_boolean(t)
    if counts and whole:
        values = col.to_numpy()
        out = np.empty(size, dtype=values.dtype)
    elif pa.types.is_floating(t) or pa.types.is_boolean(t) or (
        pa.types.is_integer(t) and _exact_in_float(col)
    ):
        values = col.cast(pa.float64()).fill_null(np.nan).to_numpy()
        out = np.full(size, np.nan)
    else:
        values = _objects(col)
        out = np.full(size, np.nan, dtype=object)
    out[flat] = values
    return out


def _check_unique(flat: np.ndarray, table: pa.Table, dims: Sequence[str], file: str) -> None:
    """Raises ValueError naming two rows that would fall into one cell."""
    order = np.argsort(flat, kind="stable")
    same = np.nonzero(flat[order][1:] == flat[order][:-1])[0]
    if same.size == 0:
        return
    i, j = int(order[same[0]]), int(order[same[0] + 1])
    where = ", ".join(f"{d} = {table[d][i].as_py()!r}" for d in dims) or "no parameter varies"
    points = ""
    if "point" in table.column_names:
        points = f" (points {table['point'][i].as_py()} and {table['point'][j].as_py()})"
    raise ValueError(
        f"{file}: rows {i} and {j}{points} have the same coordinates ({where}); to_xarray "
        "needs one row per combination of the parameters that vary, and the spec repeats a "
        "point (two [[cases]] blocks giving the same parameters?); read the pyarrow table "
        "(Sweep.summary, .runs, .mesh) instead"
    )


def dataset(
    xr: Any,
    table: pa.Table,
    params: Sequence[str],
    which: str,
    file: str,
    attrs: Dict[str, str],
) -> Any:
    """The Dataset of one table (see :meth:`flocksweep.Sweep.to_xarray` for the layout)."""
    dims = dims_of(table, params, with_realization=which == "runs")
    coords: Dict[str, Any] = {}
    codes: List[np.ndarray] = []
    for d in dims:
        values, inverse = np.unique(_plain(table[d]), return_inverse=True)
        coords[d] = (d, values)
        codes.append(inverse.reshape(-1))
    shape: Tuple[int, ...] = tuple(len(coords[d][1]) for d in dims)
    size = int(np.prod(shape, dtype=np.int64))
    flat = (
        np.ravel_multi_index(tuple(codes), shape)
        if dims else np.zeros(table.num_rows, dtype=np.intp)
    )
    _check_unique(flat, table, dims, file)
    missing_cells = table.num_rows < size
    # Parameters that hold one value throughout are scalar coordinates.
    for p in params:
        if p in table.column_names and p not in dims:
            coords[p] = _plain(table[p].slice(0, 1))[0]
    data_vars = {
        name: (dims, _cells(table[name], size, flat, missing_cells).reshape(shape))
        for name in table.column_names
        if name not in coords
    }
    return xr.Dataset(data_vars=data_vars, coords=coords, attrs=attrs)


def from_sweep(sweep: Any, which: str, params: Sequence[str], info: Dict[str, Any]) -> Any:
    """`Sweep.to_xarray(which)`; `info` is the spec's `plan()` (its name and description)."""
    if which not in TABLES:
        raise ValueError(
            f"to_xarray(table={which!r}): give one of {', '.join(map(repr, TABLES))}"
        )
    xr = import_xarray()
    path = sweep.dir / f"{which}.parquet"
    if which == "mesh" and sweep.mesh is None:
        raise FileNotFoundError(f"{path}: no mesh; only a refining sweep ([refine]) writes one")
    table = getattr(sweep, which)
    attrs = {"table": which, "name": str(info["name"]), "description": str(info["description"])}
    meta = pq.read_metadata(path).metadata or {}
    for key, value in meta.items():
        if key.startswith(b"flocksweep."):
            attrs[key.decode()[len("flocksweep."):]] = value.decode()
    return dataset(xr, table, params, which, str(path), attrs)
