"""A results file written before the effort_scale and f_min axes still resumes."""

import math

import pyarrow as pa
import pyarrow.parquet as pq

from dynstack.sweep import Variation
from dynstack.sweep.driver import read_results, result_schema
from dynstack.sweep.run_one import empty_figures


def _old_key(variation) -> str:
    """The key as it was made before the two axes (the other fields, in order)."""
    row = variation.as_row()
    return "|".join(f"{name}={row[name]!r}" for name in row
                    if name not in ("effort_scale", "f_min"))


def test_old_rows_get_the_defaults_and_the_new_keys(tmp_path):
    variations = [Variation(push_force=f, push_direction=90.0) for f in (100.0, 200.0)]
    rows = [{**v.as_row(), "key": _old_key(v), **empty_figures(), "error": None,
             "run_seconds": 1.0} for v in variations]
    for row in rows:
        del row["effort_scale"], row["f_min"]
    schema = pa.schema([field for field in result_schema()
                        if field.name not in ("effort_scale", "f_min")])
    path = tmp_path / "old.parquet"
    pq.write_table(pa.Table.from_pylist(rows, schema=schema), path)
    table = read_results(path)
    assert table.schema == result_schema()  # what the resumed writer writes
    assert table.column("key").to_pylist() == [v.key() for v in variations]
    assert table.column("effort_scale").to_pylist() == [1.0, 1.0]
    assert table.column("f_min").to_pylist() == [0.0, 0.0]
    assert table.column("push_force").to_pylist() == [100.0, 200.0]
    assert all(math.isnan(x) for x in table.column("max_slip").to_pylist())
