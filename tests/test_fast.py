from minimm.book import budget, fast_mode


def test_budget_follows_the_environment_variable(monkeypatch):
    monkeypatch.setenv("MINIMM_FAST", "1")
    assert fast_mode() and budget(full=300, fast=5) == 5
    monkeypatch.setenv("MINIMM_FAST", "0")
    assert not fast_mode() and budget(full=300, fast=5) == 300
    monkeypatch.delenv("MINIMM_FAST")
    assert budget(full=(1, 2), fast=(0, 0)) == (1, 2)
