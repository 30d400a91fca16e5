"""numba's cache of the compiled kernel follows every source it is compiled from."""

import numba
from numba.core import caching

from thermal_env import _numba_cache, fuzzy, kernel, lanes


def test_the_compiled_functions_are_stamped_with_the_digest_of_all_their_sources():
    for module, function in ((kernel, kernel.advance), (lanes, lanes._run_lanes_16), (fuzzy, fuzzy.lookup)):
        locator = _numba_cache.SourcesStampedLocator.from_function(function.py_func, module.__file__)
        assert locator is not None, module.__name__
        inner_stamp, digest = locator.get_source_stamp()
        assert digest == _numba_cache.sources_digest()
        assert locator.get_cache_path()  # numba's own locator decides where


def test_the_digest_changes_with_any_source_and_other_functions_keep_numbas_locators(tmp_path, monkeypatch):
    before = _numba_cache.sources_digest()
    copies = []
    for path in _numba_cache.COMPILED_SOURCES:
        copy = tmp_path / path.name
        copy.write_bytes(path.read_bytes())
        copies.append(copy)
    monkeypatch.setattr(_numba_cache, "COMPILED_SOURCES", tuple(copies))
    assert _numba_cache.sources_digest() == before
    copies[3].write_text(copies[3].read_text() + "\n# an edit of gains.py\n")
    assert _numba_cache.sources_digest() != before

    def elsewhere(x):
        return x

    assert _numba_cache.SourcesStampedLocator.from_function(elsewhere, __file__) is None
    classes = caching.CacheImpl._locator_classes
    # ahead of numba's own locators (another module's stamped locator, scenario_lanes', may sit before it)
    ours = classes.index(_numba_cache.SourcesStampedLocator)
    assert all(classes.index(c) > ours for c in classes if c.__module__.startswith("numba."))
    assert caching.CacheImpl._locator_classes.count(_numba_cache.SourcesStampedLocator) == 1
    assert numba.njit(cache=True)(elsewhere)(3) == 3  # numba's locators still serve everything else
