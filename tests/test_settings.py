"""Settings: URI_ environment, nested URI_SIM__..., uri.toml, presets under explicit values, bad input, and
each LLM role's call parameters (its defaults under what the user sets)."""

from __future__ import annotations

import pytest
from pydantic import ValidationError

from uri_core.llm.roles import ROLE_DEFAULTS
from uri_core.settings import ROLES, RoleModel, Settings, load_settings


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
    with pytest.raises(ValidationError, match="unknown preset 'huge'") as err:
        Settings(preset="huge")
    assert "tictactoe-demo" in str(err.value)  # a game's own presets are offered too
    with pytest.raises(ValidationError, match="evaluate.games"):
        Settings(evaluate={"games": 0})  # refused before any stage runs, not after training
    with pytest.raises(ValidationError, match="concurrencyy"):
        Settings(concurrencyy=3)
    with pytest.raises(ValidationError, match="add up to 1.20"):
        Settings(sim={"exception_rate": 0.6, "drop_rate": 0.6})


# ---------------------------------------------------------------- per-role call parameters

LOW = ("extract", "scope", "dynamics", "reward")


def test_every_role_has_a_default_temperature_and_max_tokens(clean_env):
    s = Settings()
    assert set(ROLE_DEFAULTS) == set(ROLES)
    roles = {role: s.role(role, "football") for role in ROLES}
    assert all(roles[r].temperature <= 0.2 for r in LOW)
    assert all(roles[r].temperature > 0.2 for r in ROLES if r not in LOW)
    assert {r: roles[r].max_tokens for r in ROLES} == {r: d.max_tokens for r, d in ROLE_DEFAULTS.items()}
    # each ceiling holds a capable model's answer twice over: tests/test_capable_answers.py
    assert roles["extract"].max_tokens >= roles["policy"].max_tokens >= roles["reward"].max_tokens


def test_a_temperature_the_user_sets_wins_over_the_role_defaults(clean_env, monkeypatch):
    everywhere = Settings(temperature=0.7)  # the value every role had before it had defaults of its own
    assert {everywhere.role(r, "tictactoe").temperature for r in ROLES} == {0.7}
    monkeypatch.setenv("URI_TEMPERATURE", "0.4")
    assert {Settings().role(r, "tictactoe").temperature for r in ROLES} == {0.4}
    mixed = Settings(models={"reward": RoleModel(temperature=0.9, max_tokens=64), "policy": RoleModel(max_tokens=0)})
    reward, policy, dynamics = (mixed.role(r, "tictactoe") for r in ("reward", "policy", "dynamics"))
    assert (reward.temperature, reward.max_tokens) == (0.9, 64)        # the role's own values first
    assert (policy.temperature, policy.max_tokens) == (0.4, 0)         # 0: no max_tokens is sent
    assert (dynamics.temperature, dynamics.max_tokens) == (0.4, ROLE_DEFAULTS["dynamics"].max_tokens)


def test_role_defaults_survive_the_settings_json_round_trip(clean_env):
    """Flows hand settings on as JSON (flows.common.runtime): an unset temperature must stay unset there."""
    for settings in (Settings(), Settings(temperature=0.9)):
        again = Settings.model_validate_json(settings.model_dump_json())
        assert [again.role(r, "tictactoe") for r in ROLES] == [settings.role(r, "tictactoe") for r in ROLES]
    assert Settings.model_validate_json(Settings().model_dump_json()).role("scope", "tictactoe").temperature == 0.0


def test_top_level_extra_goes_to_every_role_under_the_roles_own(clean_env):
    s = Settings(extra={"num_ctx": 8192, "top_p": 0.9}, models={"dynamics": RoleModel(extra={"num_ctx": 16384})})
    assert s.role("dynamics", "football").extra == {"num_ctx": 16384, "top_p": 0.9}
    assert s.role("policy", "football").extra == {"num_ctx": 8192, "top_p": 0.9}


def test_the_local_model_keeps_its_own_short_answer_default_unless_set(clean_env):
    s = Settings(model="local/smollm2")
    assert s.role("extract", "tictactoe").max_tokens is None          # the provider's own default applies
    assert s.role("extract", "tictactoe").temperature is not None
    assert Settings(model="openai/gpt-4o-mini").role("extract", "tictactoe").max_tokens is not None
    mine = Settings(model="local/smollm2", models={"extract": {"max_tokens": 300}})
    assert mine.role("extract", "tictactoe").max_tokens == 300
