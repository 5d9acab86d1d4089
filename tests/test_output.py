"""Output files: whole or absent, .npz arrays and .csv with a header naming the joints."""

from __future__ import annotations

import numpy as np
import pytest

from nonholo.errors import InputError
from nonholo.output import atomic_write_bytes, write_samples

ARRAYS = {"t": np.array([0.0, 0.001]), "q": np.array([[0.0, 1.0], [0.1, 1.1]])}


def test_npz_and_csv_round_trip(tmp_path):
    write_samples(tmp_path / "a.npz", ["j1", "j2"], ARRAYS)
    with np.load(tmp_path / "a.npz") as z:
        np.testing.assert_array_equal(z["q"], ARRAYS["q"])
        assert z["joints"].tolist() == ["j1", "j2"]
    write_samples(tmp_path / "a.csv", ["j1", "j2"], ARRAYS)
    lines = (tmp_path / "a.csv").read_text().splitlines()
    assert lines[0] == "t,q_j1,q_j2"
    np.testing.assert_allclose(np.loadtxt(tmp_path / "a.csv", delimiter=",", skiprows=1),
                               [[0, 0, 1], [0.001, 0.1, 1.1]])


def test_failed_write_leaves_the_old_file_and_no_temporary(tmp_path, monkeypatch):
    target = tmp_path / "plan.npz"
    target.write_bytes(b"old")

    def boom(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr("nonholo.output.os.replace", boom)
    with pytest.raises(OSError):
        atomic_write_bytes(target, b"new contents")
    assert target.read_bytes() == b"old"
    assert [p.name for p in tmp_path.iterdir()] == ["plan.npz"]


@pytest.mark.parametrize("name", ["missing/x.npz", "x.txt"])
def test_bad_output_paths_are_refused(tmp_path, name):
    with pytest.raises(InputError, match="npz|does not exist"):
        write_samples(tmp_path / name, ["j1", "j2"], ARRAYS)
