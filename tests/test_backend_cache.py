"""Taichi's offline cache: a lock file left by a killed process is cleared, a live one is kept."""

import os
import time

import pytest

from tmps import backend


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("TI_OFFLINE_CACHE_FILE_PATH", str(tmp_path))
    d = tmp_path / "ticache"
    d.mkdir()
    return d


def test_a_lock_older_than_two_minutes_is_removed_with_one_warning(cache):
    lock = cache / "ticache.lock"
    lock.touch()
    old = time.time() - 3600
    os.utime(lock, (old, old))
    with pytest.warns(RuntimeWarning, match="removed Taichi's cache lock"):
        assert backend.clear_stale_cache_lock()
    assert not lock.exists()


def test_a_fresh_lock_and_no_lock_are_left_alone(cache):
    assert not backend.clear_stale_cache_lock()
    lock = cache / "ticache.lock"
    lock.touch()
    assert not backend.clear_stale_cache_lock()
    assert lock.exists()
