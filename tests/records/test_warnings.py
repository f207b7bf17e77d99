"""Warning codes: each declared once, by the module that raises it, beside the code raising it."""

from __future__ import annotations

import importlib
import inspect
import re

from brdfdb.records.warnings import LEGACY, PRODUCERS, kind, kinds


def _raised(source: str) -> set[str]:
    return set(re.findall(r'FitWarning\("([a-z0-9-]+)"', source))


def _declared(source: str) -> set[str]:
    return set(re.findall(r'_K\("([a-z0-9-]+)"', source))


def test_each_code_is_declared_where_it_is_raised() -> None:
    """Every code a producer builds is declared in that module, and no module declares a code
    another one raises: the explanation is read where the warning is made."""
    raised: dict[str, str] = {}
    for name in PRODUCERS:
        source = inspect.getsource(importlib.import_module(name))
        here = _raised(source)
        assert here, f"{name} is listed as a producer but raises no warning"
        assert here == _declared(source), (name, here ^ _declared(source))
        for code in here:
            assert code not in raised, f"{code} raised in {raised.get(code)} and {name}"
            raised[code] = name
    assert set(kinds()) == {*raised, LEGACY}


def test_the_two_regex_misreadings_are_declared_by_their_producers() -> None:
    """mcmc-frozen is the sampler's (not the chain-length warning), empty-channel the data checks'
    (not the no-effect one): each explanation sits beside the code that raises it."""
    import brdfdb.fit.diagnostics as diagnostics
    import brdfdb.fit.uncertainty as uncertainty

    assert "mcmc-frozen" in _declared(inspect.getsource(uncertainty))
    assert "empty-channel" in _declared(inspect.getsource(diagnostics))
    assert "did not move" in kind("mcmc-frozen").explain and "shorter" not in kind("mcmc-frozen").explain
    assert "no valid samples" in kind("empty-channel").explain


def test_an_unknown_code_reads_as_legacy() -> None:
    assert kind("a-code-from-a-newer-brdfdb").code == LEGACY
