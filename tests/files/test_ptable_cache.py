"""The p-table cache beside a basis manifest: a fresh file is read, a stale or damaged one is
recomputed, and what is read is what was computed, array for array."""

from __future__ import annotations

import numpy as np
import pytest

from bmc.compose import compose
from bmc.files import ptable_cache
from bmc.files.ptable_cache import cache_path, cached_p_table, cached_robust_p_table, table_key
from bmc.motion.paper import table_ii
from bmc.robust import RobustSettings, robust_p_table


@pytest.fixture(scope="module")
def computed(paper_basis):
    return robust_p_table(paper_basis)


def _refuse_to_compute(monkeypatch):
    def refuse(*args, **kwargs):
        raise AssertionError("computed although the cache is fresh")

    monkeypatch.setattr(ptable_cache, "robust_p_table", refuse)
    monkeypatch.setattr(ptable_cache, "p_table", refuse)


def _assert_same(a, b):
    for name in ("t", "series", "condition"):
        np.testing.assert_array_equal(getattr(a.table, name), getattr(b.table, name))
    for name in ("sensitivity", "row_error", "model_error", "form_misfit"):
        np.testing.assert_array_equal(getattr(a.table.errors, name), getattr(b.table.errors, name))
    assert a.weight == b.weight
    np.testing.assert_array_equal(a.cv_error, b.cv_error)


def test_fresh_cache_is_read_and_identical(tmp_path, paper_basis, computed, monkeypatch):
    manifest = tmp_path / "basis.toml"
    first = cached_robust_p_table(paper_basis, manifest)
    assert cache_path(manifest, "robust").is_file()
    _assert_same(first, computed)
    _refuse_to_compute(monkeypatch)
    again = cached_robust_p_table(paper_basis, manifest)
    _assert_same(again, computed)
    target = table_ii()[0]
    np.testing.assert_array_equal(
        compose(again.table, target).tau, compose(computed.table, target).tau
    )


def test_stale_cache_is_recomputed(tmp_path, paper_basis, computed):
    manifest = tmp_path / "basis.toml"
    other = RobustSettings(weights=(1.0, 10.0))
    stale = cached_robust_p_table(paper_basis, manifest, other)
    assert tuple(stale.weights) == (1.0, 10.0)
    # Other settings, other key: the file is replaced by the default settings' table.
    _assert_same(cached_robust_p_table(paper_basis, manifest), computed)
    assert table_key(paper_basis, "robust", other) != table_key(
        paper_basis, "robust", RobustSettings()
    )


def test_changed_data_changes_the_key(paper_basis):
    from bmc.basis import BasisMotion, BasisSet

    first = paper_basis.motions[0]
    tau = first.tau.copy()
    tau[10, 0] += 1e-9
    edited = BasisSet(
        (BasisMotion(first.motion, first.t, tau, first.q), *paper_basis.motions[1:]),
        paper_basis.structure,
    )
    assert table_key(edited, "plain") != table_key(paper_basis, "plain")


@pytest.mark.parametrize("content", [b"", b"not a zip file", b"PK\x03\x04broken"])
def test_corrupt_cache_is_recomputed(tmp_path, paper_basis, computed, content):
    manifest = tmp_path / "basis.toml"
    cache_path(manifest, "robust").write_bytes(content)
    _assert_same(cached_robust_p_table(paper_basis, manifest), computed)
    # The damaged file was replaced by a readable one.
    with np.load(cache_path(manifest, "robust"), allow_pickle=False) as data:
        assert str(data["key"]) == table_key(paper_basis, "robust", RobustSettings())


def test_plain_cache_is_the_plain_table(tmp_path, paper_basis, paper_table, monkeypatch):
    manifest = tmp_path / "basis.toml"
    cached_p_table(paper_basis, manifest)
    _refuse_to_compute(monkeypatch)
    read = cached_p_table(paper_basis, manifest)
    np.testing.assert_array_equal(read.series, paper_table.series)
    np.testing.assert_array_equal(read.errors.sensitivity, paper_table.errors.sensitivity)


def test_wrong_shapes_under_the_right_key_are_recomputed(tmp_path, paper_basis, computed):
    manifest = tmp_path / "basis.toml"
    key = table_key(paper_basis, "robust", RobustSettings())
    np.savez(cache_path(manifest, "robust"), key=np.array(key), t=np.arange(3.0))
    _assert_same(cached_robust_p_table(paper_basis, manifest), computed)


def test_friction_constants_are_cached(tmp_path, monkeypatch):
    """A table with friction columns reads back with its constants, and composes the same."""
    from bmc.experiments.exact import exact_basis
    from bmc.motion.paper import table_i
    from bmc.plants.analytic import AnalyticPlant, PlantConditions
    from bmc.structure import FrictionDictionary, PaperTwoLink
    from helpers import EXTRA_MOTIONS

    plant = AnalyticPlant(conditions=PlantConditions(stribeck=True))
    structure = PaperTwoLink(FrictionDictionary())
    basis = exact_basis(plant, [*table_i(), *EXTRA_MOTIONS], structure=structure)
    manifest = tmp_path / "basis.toml"
    first = cached_p_table(basis, manifest)
    _refuse_to_compute(monkeypatch)
    again = cached_p_table(basis, manifest)
    np.testing.assert_array_equal(again.friction_coefficients, first.friction_coefficients)
    target = table_ii()[2]
    np.testing.assert_array_equal(compose(again, target).tau, compose(first, target).tau)


def test_file_digests_on_two_threads_are_the_files_digests_in_order(tmp_path):
    """The basis' files hash on two threads: each file's own SHA-256, in the files' order, and a
    missing file is named as the first one in order (as one thread would)."""
    import hashlib

    from bmc.errors import BmcError

    paths = []
    for i in range(7):
        paths.append(tmp_path / f"f{i}.csv")
        paths[-1].write_bytes(bytes([i]) * (1000 + 37 * i))
    expected = [hashlib.sha256(p.read_bytes()).hexdigest() for p in paths]
    assert ptable_cache._file_digests(paths) == expected
    # The first missing file at an even and at an odd position (either thread's share).
    for before in (2, 3):
        gone = [*paths[:before], tmp_path / "missingA.csv", tmp_path / "missingB.csv"]
        with pytest.raises(BmcError, match=r"missingA\.csv: cannot read it"):
            ptable_cache._file_digests([*gone, *paths[before:]])


def test_error_model_only_when_asked(tmp_path, paper_basis, computed, monkeypatch):
    manifest = tmp_path / "basis.toml"
    path = cache_path(manifest, "robust")
    lean = cached_robust_p_table(paper_basis, manifest, errors=False)
    # The same table to the bit, no error model computed or written.
    assert lean.table.errors is None
    np.testing.assert_array_equal(lean.table.series, computed.table.series)
    assert lean.weight == computed.weight
    with np.load(path) as data:
        assert "sensitivity" not in data.files
    # Asked for a band, the lean file is a miss: the full table replaces it.
    full = cached_robust_p_table(paper_basis, manifest)
    _assert_same(full, computed)
    with np.load(path) as data:
        assert "sensitivity" in data.files
    # The full file serves both, the error model left unread when not asked for.
    _refuse_to_compute(monkeypatch)
    assert cached_robust_p_table(paper_basis, manifest, errors=False).table.errors is None
    _assert_same(cached_robust_p_table(paper_basis, manifest), computed)
