"""Settings: URI_ environment, nested URI_SIM__..., uri.toml, presets under explicit values, bad input."""

from __future__ import annotations

import pytest
from pydantic import ValidationError

from uri_core.settings import Settings, load_settings


def test_defaults_are_the_papers_table_5(clean_env):
    s = Settings()
    assert (s.understand.n_agg, s.understand.tau, s.rehearse.n_ret, s.rehearse.horizon) == (4, 0.95, 15, 10)
    assert (s.introspect.lr, s.introspect.alpha, s.introspect.n_ens) == (1e-4, 60.0, 20)
    # the paper's eta_T = eta_R = 0.5 are on the data's scale of its games; ours follow the penalty rule
    assert (s.introspect.eta_t, s.introspect.eta_r, s.introspect.penalty_share) == ("auto", "auto", 0.25)
    assert s.workspace == (clean_env / "runs" / "default").resolve()


def test_env_prefix_and_nested_delimiter(clean_env, monkeypatch):
    monkeypatch.setenv("URI_CONCURRENCY", "3")
    monkeypatch.setenv("URI_SIM__DYNAMICS_ERROR_RATE", "0.3")
    monkeypatch.setenv("URI_MODELS__POLICY__MODEL", "openai/gpt-4o-mini")
    monkeypatch.setenv("CONCURRENCY", "99")  # no prefix: ignored
    s = Settings()
    assert s.concurrency == 3 and s.sim.dynamics_error_rate == 0.3
    assert s.role("policy", "tictactoe").model == "openai/gpt-4o-mini"
    assert s.role("reward", "tictactoe").model == "sim/tictactoe"


def test_uri_toml_is_read_and_env_wins_over_it(clean_env, monkeypatch):
    (clean_env / "uri.toml").write_text('name = "fromtoml"\nseed = 5\n[sim]\nreward_error_rate = 0.25\n')
    monkeypatch.setenv("URI_SEED", "9")
    s = Settings()
    assert s.name == "fromtoml" and s.sim.reward_error_rate == 0.25 and s.seed == 9
    assert load_settings(seed=11, name=None).seed == 11  # code beats env; None is ignored


def test_presets_sit_under_env_values(clean_env, monkeypatch):
    monkeypatch.setenv("URI_PRESET", "demo")
    monkeypatch.setenv("URI_INTROSPECT__N_ENS", "7")
    s = Settings()
    assert s.introspect.n_ens == 7            # the env value wins over the preset's 5
    assert s.introspect.steps == 4000         # the rest of the preset applies
    assert s.evaluate.games == 100
    assert Settings(preset="paper").introspect.steps == 20000


def test_unknown_role_preset_field_and_fault_total_are_rejected(clean_env):
    with pytest.raises(ValidationError, match="unknown role.*critic"):
        Settings(models={"critic": {"model": "openai/gpt-4o"}})
    with pytest.raises(ValueError, match="unknown role 'critic'"):
        Settings().role("critic", "tictactoe")
    with pytest.raises(ValidationError, match="unknown preset 'huge'"):
        Settings(preset="huge")
    with pytest.raises(ValidationError, match="concurrencyy"):
        Settings(concurrencyy=3)
    with pytest.raises(ValidationError, match="add up to 1.20"):
        Settings(sim={"exception_rate": 0.6, "drop_rate": 0.6})
