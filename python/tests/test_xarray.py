"""Sweep.to_xarray against pandas: each table of a plain grid (sweeps/quick.toml, shrunk), a
refined sweep with two planes and a `[[cases]]` sweep equals the pandas pivot of the same
Parquet file, cell for cell, with the documented missing values."""

import json
import math
import sys

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

import flocksweep
from conftest import ROOT

pd = pytest.importorskip("pandas")

# The engine's parameter table, in its order: the candidates for dimensions.
PARAMS = [row[0] for row in flocksweep._ext.param_table()]

# Two planes, one per case, that differ in l and noise: the mesh lies over the union of
# their coordinates (l × noise has four combinations, two of them planes).
REFINED_SPEC = """
version = 1
name = "refined_planes"
seed = 5
realizations = 2
[model]
n = 20
t_end = 3.0
[grid]
r = { linspace = [0.5, 5.0, 9] }
k = { linspace = [0.0, 2.0, 9] }
[[cases]]
noise = 0.0
[[cases]]
noise = 0.05
l = 8.0
[refine]
axes = ["r", "k"]
levels = 2
halo = 0
[[refine.on]]
obs = "theta_err"
threshold = 1e-5
"""

# Cases that vary different parameters, strings among them (model, noise_scheme), and an
# aggregation case whose heading observables are null; independent seeding gives u64 seeds
# above 2^53.
CASES_SPEC = """
version = 1
name = "cases"
seed = 3
realizations = 2
seeding = "independent"
[model]
n = 20
t_end = 2.0
[grid]
r = [1.0, 2.0]
[[cases]]
k = 0.5
noise = [0.0, 0.05]
[[cases]]
k = [1.0, 2.0]
noise_scheme = "drift-d"
[[cases]]
model = "aggregation"
a = [1.0, 2.0]
"""


@pytest.fixture(scope="module")
def xr():
    return pytest.importorskip("xarray")


@pytest.fixture(scope="module")
def quick(cli, tmp_path_factory):
    """sweeps/quick.toml's 12 × 10 grid and 4 realizations, each job shrunk to N = 20, t = 2,
    run by the command line."""
    text = (ROOT / "sweeps" / "quick.toml").read_text()
    shrunk = text.replace("n = 100\n", "n = 20\n").replace("t_end = 200.0\n", "t_end = 2.0\n")
    assert shrunk.count("\n") == text.count("\n") and shrunk != text
    d = tmp_path_factory.mktemp("quick")
    (d / "quick.toml").write_text(shrunk)
    cli("sweep", d / "quick.toml", "--out", d / "out", "--progress", "none", "--no-plot")
    return flocksweep.load(d / "out")


@pytest.fixture(scope="module")
def refined(tmp_path_factory):
    d = tmp_path_factory.mktemp("refined")
    return flocksweep.sweep(REFINED_SPEC, out=d / "out", progress=False)


@pytest.fixture(scope="module")
def cases(tmp_path_factory):
    d = tmp_path_factory.mktemp("cases")
    return flocksweep.sweep(CASES_SPEC, out=d / "out", progress=False)


def cell(v):
    """One cell as a plain Python value, None where missing (None or NaN)."""
    if v is None or (isinstance(v, (float, np.floating)) and math.isnan(v)):
        return None
    return v.item() if isinstance(v, np.generic) else v


def expected_kind(arrow_type, column, whole):
    """The dtype kind the docstring promises for a column: its own while nothing is missing,
    else float (NaN) for floats, bools and ints float64 holds, object (NaN) otherwise."""
    if pa.types.is_floating(arrow_type):
        return "f"
    if pa.types.is_boolean(arrow_type) or pa.types.is_integer(arrow_type):
        if whole and column.notna().all():
            return np.dtype(column.dtype).kind
        exact = column.dropna().abs().astype(object).le(2**53).all()
        return "f" if pa.types.is_boolean(arrow_type) or exact else "O"
    return "O"


def check_table(ds, sweep, which, dims):
    """`ds` equals the pandas pivot of `which`.parquet onto the product of `dims`' values."""
    path = sweep.dir / f"{which}.parquet"
    df = pd.read_parquet(path)
    schema = pq.read_schema(path)
    assert ds.attrs["table"] == which
    assert tuple(ds.dims) == tuple(dims)
    levels = [np.sort(df[d].unique()) for d in dims]
    for d, values in zip(dims, levels):
        np.testing.assert_array_equal(ds[d].values, values)
    index = pd.MultiIndex.from_product(levels, names=dims)
    framed = df.set_index(list(dims))
    assert framed.index.is_unique
    # Object first, so that reindexing promotes nothing (u64 seeds stay exact).
    pivot = framed.astype(object).reindex(index)
    shape = tuple(len(v) for v in levels)
    whole = len(df) == int(np.prod(shape))
    constant = [p for p in PARAMS if p in df.columns and p not in dims]
    for p in constant:
        assert df[p].nunique() == 1, p
        assert p in ds.coords and p not in ds.data_vars and ds[p].ndim == 0
        assert cell(ds[p].values[()]) == cell(df[p].iloc[0]), p
    variables = [c for c in df.columns if c not in dims and c not in constant]
    assert sorted(ds.data_vars) == sorted(variables)
    for c in variables:
        got = ds[c]
        assert got.dims == tuple(dims), c
        want = pivot[c].to_numpy().reshape(shape)
        assert [cell(v) for v in got.values.ravel()] == [cell(v) for v in want.ravel()], c
        assert got.dtype.kind == expected_kind(schema.field(c).type, df[c], whole), c
    return df


def test_quick_grid_tables_equal_the_pandas_pivot(xr, quick):
    summary = quick.to_xarray()
    df = check_table(summary, quick, "summary", ["r", "k"])
    # A full grid: no cell missing, so counts keep their integer dtype.
    assert summary.sizes == {"r": 12, "k": 10} and len(df) == 120
    assert summary.realizations.dtype == np.uint32 and (summary.realizations == 4).all()
    runs = quick.to_xarray("runs")
    check_table(runs, quick, "runs", ["r", "k", "realization"])
    assert list(runs.realization.values) == [0, 1, 2, 3]
    assert runs.seed.dtype == np.uint64 and runs.synchronized.dtype == bool
    # Selection by coordinate: one K, every r.
    k = float(summary.k[3])
    row = summary.theta_err_mean.sel(k=k)
    assert row.dims == ("r",)
    np.testing.assert_array_equal(
        row.values, df[df.k == k].sort_values("r").theta_err_mean.to_numpy()
    )
    assert runs.theta_err.mean("realization").sel(k=k).values == pytest.approx(row.values)
    with pytest.raises(FileNotFoundError, match="no mesh"):
        quick.to_xarray("mesh")


def test_attrs_carry_the_name_spec_and_provenance(xr, quick):
    ds = quick.to_xarray()
    assert ds.attrs["name"] == "quick"
    assert ds.attrs["description"].startswith("K–r phase diagram")
    assert ds.attrs["spec"] == quick.spec
    meta = pq.read_metadata(quick.dir / "summary.parquet").metadata
    assert ds.attrs["spec_hash"] == meta[b"flocksweep.spec_hash"].decode()
    assert json.loads(ds.attrs["provenance"]) == json.loads(meta[b"flocksweep.provenance"])


def test_refined_planes_mesh_is_full_and_summary_and_runs_are_sparse(xr, refined):
    mesh = refined.to_xarray("mesh")
    check_table(mesh, refined, "mesh", ["l", "r", "k", "noise"])
    # Each plane is its full 9 × 9 mesh; the two other (l, noise) combinations are missing.
    planes = [(10.0, 0.0), (8.0, 0.05)]
    for l, noise in planes:
        plane = mesh.sel(l=l, noise=noise)
        assert plane.computed.notnull().all() and plane.computed.sum() < 81
        assert len(np.unique(plane.plane.values)) == 1
    for l, noise in [(10.0, 0.05), (8.0, 0.0)]:
        assert mesh.computed.sel(l=l, noise=noise).isnull().all()
    assert mesh.attrs["mesh_complete"] == "true" and mesh.attrs["mesh_level"] == "2"

    summary = refined.to_xarray()
    df = check_table(summary, refined, "summary", ["l", "r", "k", "noise"])
    assert int(summary.realizations.notnull().sum()) == len(df) < 2 * 81
    # `level` is null nowhere in the file, but cells not computed hold NaN.
    assert summary.level.dtype.kind == "f" and summary.level.isnull().any()
    # On the mesh's coordinates, the computed points are the mesh's computed nodes.
    on_mesh = summary.reindex_like(mesh)
    np.testing.assert_array_equal(
        on_mesh.realizations.notnull().values, (mesh.computed == 1).values
    )
    runs = refined.to_xarray("runs")
    check_table(runs, refined, "runs", ["l", "r", "k", "noise", "realization"])
    assert int(runs.job_key.notnull().sum()) == 2 * len(df)


def test_cases_become_dimensions_missing_where_no_case_covers(xr, cases):
    dims = ["model", "r", "k", "noise", "a", "noise_scheme"]
    summary = cases.to_xarray()
    check_table(summary, cases, "summary", dims)
    assert list(summary.model.values) == ["aggregation", "flocking"]
    one = summary.sel(model="flocking", k=1.0, noise=0.0, a=1.0, noise_scheme="drift-d")
    assert one.realizations.notnull().all()
    assert summary.sel(model="flocking", k=1.0, noise_scheme="euler-maruyama").realizations \
        .isnull().all()
    runs = cases.to_xarray("runs")
    df = check_table(runs, cases, "runs", dims + ["realization"])
    # Seeds above 2^53 with missing cells: object, exact, NaN where missing.
    assert runs.seed.dtype == object
    seeds = [int(v) for v in runs.seed.values[runs.seed.notnull().values]]
    assert sorted(seeds) == sorted(int(s) for s in df.seed) and max(seeds) > 2**53
    # A bool with nulls (aggregation has no heading) and missing cells: float, NaN, 1.0 = True.
    assert runs.synchronized.dtype.kind == "f"
    assert runs.synchronized.sel(model="aggregation").isnull().all()
    assert runs.status.dtype == object and runs.status.isnull().any()
    assert set(runs.status.values[runs.status.notnull().values]) == {"ok"}


def test_a_repeated_point_is_refused_by_the_spec_before_any_row(xr, tmp_path):
    # A point in two cases would give two rows of one coordinate; the spec refuses it, so no
    # folder holds one (to_xarray still checks, for tables written by hand).
    spec = CASES_SPEC.replace('name = "cases"', 'name = "repeated"') + "[[cases]]\nk = 0.5\n"
    with pytest.raises(flocksweep.SpecError, match=r"cases\[3\] = the point .*: cases\[0\] holds "
                       "this point too"):
        flocksweep.sweep(spec, out=tmp_path / "out", progress=False)
    assert not (tmp_path / "out").exists()


def test_unknown_table_is_a_value_error(xr, quick):
    with pytest.raises(ValueError, match="'summary', 'mesh', 'runs'"):
        quick.to_xarray("states")


def test_without_xarray_an_import_error_says_how_to_install_it(quick, monkeypatch):
    monkeypatch.setitem(sys.modules, "xarray", None)
    with pytest.raises(ImportError, match="pip install xarray"):
        quick.to_xarray()
