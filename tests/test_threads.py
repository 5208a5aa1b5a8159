"""BLAS thread policy: one thread inside a solve by default, overridable, restored after."""

import pytest

from leidensweep import solve, threads
from leidensweep.errors import ParameterError


def test_pinned_limits_and_restores(monkeypatch):
    monkeypatch.delenv(threads.ENV, raising=False)
    before = threads.current()
    with threads.pinned():
        assert set(threads.current()) == {1}
    assert threads.current() == before


def test_override_and_opt_out(monkeypatch):
    monkeypatch.setenv(threads.ENV, "2")
    with threads.pinned():
        assert max(threads.current()) <= 2
    monkeypatch.setenv(threads.ENV, "0")
    before = threads.current()
    with threads.pinned():
        assert threads.current() == before  # 0: the libraries keep their own setting


@pytest.mark.parametrize("bad", ["-1", "two", "1.5"])
def test_bad_setting_is_one_error(monkeypatch, bad):
    monkeypatch.setenv(threads.ENV, bad)
    with pytest.raises(ParameterError, match=threads.ENV):
        solve(lam=1.0, model="rigid")


def test_solve_runs_pinned(monkeypatch):
    monkeypatch.delenv(threads.ENV, raising=False)
    seen = []

    from leidensweep.models import registry

    real = registry.Rigid.solve

    def spy(self, *a):
        seen.append(threads.current())
        return real(self, *a)

    monkeypatch.setattr(registry.Rigid, "solve", spy)
    solve(lam=1.0, model="rigid")
    assert seen and set(seen[0]) == {1}
