"""constraints.txt: the versions of the libraries that shape the pipeline's output bytes are the ones installed.

dvc.lock records md5s of Parquet and PNG files. Their bytes depend on the writer's version as well as on the data:
pyarrow 27.0.0 puts another ``created_by`` in every Parquet footer than 26.0.1 and gave every Parquet output of the
default pipeline a new md5, with the same tables. `make venv` installs with ``-c constraints.txt``; this test says
so by name when the environment running the suite differs from it, before `dvc repro` would silently rewrite
every hash.
"""

from __future__ import annotations

import io
import re
from importlib import metadata
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

#: the distributions whose version can change a recorded output's bytes (Parquet, PNG, figures, the simulation)
BYTE_SHAPING = (
    "pyarrow",
    "pandas",
    "numpy",
    "opencv-python-headless",
    "pybullet",
    "scikit-image",
    "scipy",
    "shapely",
    "matplotlib",
)


def pins(text: str) -> dict[str, str]:
    """``name==version`` lines of a constraints file, names lower-cased; comments and blank lines skipped."""
    out = {}
    for line in text.splitlines():
        line = line.split("#", 1)[0].strip()
        m = re.fullmatch(r"([A-Za-z0-9_.\-]+)==([^\s;]+)", line)
        if m:
            out[m.group(1).lower()] = m.group(2)
    return out


def test_pins_reads_name_equals_version_lines_only():
    assert pins("# c\npyarrow==26.0.1  # why\n\nFoo_Bar==1.0\nrange>=2\n") == {"pyarrow": "26.0.1", "foo_bar": "1.0"}


def test_every_byte_shaping_library_is_pinned_and_installed_at_its_pin():
    got = pins((ROOT / "constraints.txt").read_text())
    missing = [n for n in BYTE_SHAPING if n not in got]
    assert not missing, f"constraints.txt pins none of {missing}"
    wrong = []
    for name in BYTE_SHAPING:
        try:
            have = metadata.version(name)
        except metadata.PackageNotFoundError:
            wrong.append(f"{name}: not installed (constraints.txt: {got[name]})")
            continue
        if have != got[name]:
            wrong.append(f"{name} {have} installed, constraints.txt pins {got[name]}")
    assert not wrong, (
        "this environment is not the one dvc.lock's outputs were made with: "
        + "; ".join(wrong)
        + ". `make venv` installs the pins (a new pin: change constraints.txt, dvc repro, commit both)"
    )


def test_a_parquet_file_carries_its_writers_version():
    """Why the pins exist: the writer's version is part of the bytes."""
    pa = pytest.importorskip("pyarrow")
    import pyarrow.parquet as pq

    buf = io.BytesIO()
    pq.write_table(pa.table({"x": [1, 2, 3]}), buf)
    assert pq.ParquetFile(io.BytesIO(buf.getvalue())).metadata.created_by.endswith(pa.__version__)
