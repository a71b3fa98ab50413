"""Results files carry checksums (issue 27): HDF5's Fletcher-32 on every numeric variable
and a SHA-256 of the whole content (Fletcher-32 misses a flip of a whole chunk with its
checksum; the SHA-256 does not). A corrupted ``results.nc`` is refused in
one line by every command that reads it; a file written without checksums still loads."""

from __future__ import annotations

import shutil
from pathlib import Path

import h5py
import numpy as np
import pytest
import xarray as xr

from infoacq.cli import main
from infoacq.errors import ConfigError
from infoacq.sim.store import ATTRS_DIGEST, RESULTS_FILE, load_results, write_dataset
from tests.helpers import TINY

BLOCK = 4096


@pytest.fixture(scope="module")
def study(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A tiny study (2 runs × 4 steps) through ``infoacq run``."""
    root = tmp_path_factory.mktemp("checksums")
    (root / "tiny.toml").write_text(TINY)
    out = root / "study"
    args = ["run", str(root / "tiny.toml"), "--runs", "2", "--steps", "4", "--out", str(out)]
    assert main([*args, "--workers", "1", "--quiet"]) == 0
    return out


def _flipped(source: Path, target: Path, offset: int, length: int = BLOCK) -> None:
    """``source`` copied to ``target`` with the ``length`` bytes from ``offset`` inverted."""
    data = bytearray(source.read_bytes())
    end = offset + length
    data[offset:end] = bytes(b ^ 0xFF for b in data[offset:end])
    target.write_bytes(bytes(data))


def _without_checksums(ds: xr.Dataset, path: Path) -> None:
    """``ds`` written as this library wrote results before checksums."""
    plain = ds.copy()
    plain.attrs.pop(ATTRS_DIGEST, None)
    for var in plain.variables.values():
        var.encoding = {}
    path.write_bytes(bytes(plain.to_netcdf(engine="h5netcdf")))


def test_every_numeric_variable_has_a_fletcher32_checksum(study: Path) -> None:
    with h5py.File(study / RESULTS_FILE, "r") as f:
        numeric = [k for k in f if f[k].dtype.kind in "biuf" and f[k].size > 0 and f[k].ndim]
        assert numeric and all(f[k].fletcher32 for k in numeric)
        assert len(str(f.attrs[ATTRS_DIGEST])) == 64  # SHA-256, hexadecimal
    assert ATTRS_DIGEST not in load_results(study).attrs  # verified and set aside


@pytest.mark.parametrize("command", ["plot", "animate"])
def test_four_kib_flipped_in_the_middle_is_refused_in_one_line(
    command: str, study: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    folder = tmp_path / "study"
    shutil.copytree(study, folder)
    results = folder / RESULTS_FILE
    _flipped(study / RESULTS_FILE, results, results.stat().st_size // 2 // BLOCK * BLOCK)
    args = {
        "plot": ["plot", str(folder)],
        "animate": ["animate", str(folder), "--run", "0", "--out", str(tmp_path / "a.gif")],
    }[command]
    status = main(args)
    err = capsys.readouterr().err.strip().splitlines()
    assert status == 2 and len(err) == 1, err
    assert err[0].startswith(f"infoacq: error: {results} cannot be read as study results (")
    assert "re-run the study's command" in err[0]
    assert not (tmp_path / "a.gif").exists()


def test_any_flipped_block_is_refused_or_changes_nothing(study: Path, tmp_path: Path) -> None:
    """4 KiB flipped at every 1 KiB offset: refused in one line, or the content is unchanged
    (unused bytes of the file)."""
    reference = load_results(study)
    reference.attrs.pop(ATTRS_DIGEST, None)
    path, bad = study / RESULTS_FILE, tmp_path / "bad.nc"
    changed = []
    for offset in range(0, path.stat().st_size - BLOCK, 1024):
        _flipped(path, bad, offset)
        try:
            loaded = load_results(bad)
        except ConfigError as exc:
            assert "\n" not in str(exc)
            continue
        loaded.attrs.pop(ATTRS_DIGEST, None)
        if not loaded.identical(reference):
            changed.append(offset)
    assert changed == []


def test_flipped_values_load_silently_without_checksums_and_are_refused_with(
    study: Path, tmp_path: Path
) -> None:
    """The bytes of ``Sigma``'s values flipped: the file written as before checksums loads
    with wrong values (the bug); the file with checksums is refused."""
    original = load_results(study)
    old, bad = tmp_path / "old.nc", tmp_path / "bad.nc"
    _without_checksums(original, old)
    with h5py.File(old, "r") as f:
        offset, size = f["Sigma"].id.get_offset(), f["Sigma"].id.get_storage_size()
    _flipped(old, bad, offset, min(size, BLOCK))
    wrong = load_results(bad)
    assert not np.array_equal(wrong["Sigma"].values, original["Sigma"].values, equal_nan=True)
    with h5py.File(study / RESULTS_FILE, "r") as f:
        chunk = f["Sigma"].id.get_chunk_info(0)
    _flipped(study / RESULTS_FILE, bad, chunk.byte_offset, min(chunk.size, BLOCK))
    with pytest.raises(ConfigError, match="cannot be read as study results"):
        load_results(bad)


def test_a_file_without_checksums_still_loads(study: Path, tmp_path: Path) -> None:
    original = load_results(study)
    old = tmp_path / "old.nc"
    _without_checksums(original, old)
    with h5py.File(old, "r") as f:
        assert ATTRS_DIGEST not in f.attrs and not f["Sigma"].fletcher32
    loaded = load_results(old)
    for name in original.data_vars:
        np.testing.assert_array_equal(loaded[name].values, original[name].values)


def test_a_changed_attribute_is_refused(study: Path, tmp_path: Path) -> None:
    """Attributes are not covered by Fletcher-32: the SHA-256 catches a changed one."""
    ds = load_results(study)
    path = tmp_path / "results.nc"
    write_dataset(ds, path)
    with h5py.File(path, "r+") as f:
        f.attrs["seed"] = np.asarray(f.attrs["seed"]) + 1
    with pytest.raises(ConfigError, match="its content does not match its SHA-256 checksum"):
        load_results(path)
