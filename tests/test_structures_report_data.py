"""Cross-check of this package's transcriptions (stariss_jax/structures/report_data.py) against the independent
transcription in data/structures/artificial-g-*/ (another engineer's, branch structdata). Those files are part
of the repository: a missing one (a rename, a deletion) is a failure, not a skip."""

import csv

import numpy as np
import pytest

from stariss_jax.paths import data_dir
from stariss_jax.structures import report_data as rd

FILES = [
    ("artificial-g-station/table_a_11_coriolis.csv", rd.A11_BAND),
    ("artificial-g-station/table_a_12_centrifugal.csv", rd.A12_DIAG),
    ("artificial-g-array/table_a_16_coriolis.csv", rd.A16_BAND),
    ("artificial-g-array/table_a_17_centrifugal.csv", rd.A17_DIAG),
]


def _read(path):
    with open(path) as fh:
        rows = [r for r in csv.reader(line for line in fh if not line.startswith("#"))]
    head, body = rows[0], rows[1:]
    cols = [k for k, h in enumerate(head) if h.startswith(("translational", "rotational", "value"))]
    return np.array([float(next(r[k] for k in cols if r[k] != "")) for r in body])


@pytest.mark.parametrize("name,ours", FILES)
def test_transcriptions_agree(name, ours):
    path = data_dir() / "structures" / name
    assert path.is_file(), f"{path} is missing: the cross-check needs the independent transcription"
    theirs = _read(path)
    assert theirs.shape == ours.shape
    np.testing.assert_array_equal(theirs, ours)
