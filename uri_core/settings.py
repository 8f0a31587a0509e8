"""All settings in one place: environment (prefix URI_, nested with __), an optional uri.toml, presets.

Precedence, highest first: arguments given in code or on the command line, URI_* environment
variables, uri.toml in the working directory, the chosen preset, the defaults below. The defaults
are the paper's hyper-parameters (Table 5); presets scale the amount of work.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, Field, field_validator, model_validator
from pydantic_settings import (
    BaseSettings,
    PydanticBaseSettingsSource,
    SettingsConfigDict,
    TomlConfigSettingsSource,
)

from uri_core.llm.cache import POSTGRES_SCHEMES
from uri_core.llm.roles import ROLE_DEFAULTS
from uri_core.sim.settings import SimSettings

LOCAL_PREFIX = "local/"
SIM_PREFIX = "sim/"  # the offline simulated provider: sim/<game>
ROLES = tuple(ROLE_DEFAULTS)


class RoleModel(BaseModel):
    """The model and call parameters of one LLM role (`models.<role>`); a field left unset falls back.

    Precedence, highest first (Settings.role resolves it):
    - model, api_base, timeout_s: this role's value, then the top-level one;
    - temperature: this role's value, then the top-level `temperature` where one is set, then the role's
      default (uri_core.llm.roles.ROLE_DEFAULTS: low for extract, scope, dynamics and reward);
    - max_tokens: this role's value, then the role's default; 0 sends none (the provider's own limit);
    - extra: the top-level `extra` with this role's keys over it.
    """

    model: str | None = None
    api_base: str | None = None
    temperature: float | None = None
    max_tokens: int | None = None
    timeout_s: float | None = None
    extra: dict[str, Any] = Field(default_factory=dict, description="passed to litellm as keyword arguments")


class UnderstandSettings(BaseModel):
    n_agg: int = 4
    tau: float = 0.95
    stop_rule: Literal["no_shrink", "shrink_below_10pct"] = "no_shrink"
    max_rounds: int = 10
    extract_batch: int = 40
    max_more_text: int = 3
    max_segment_chars: int = 1200
    max_segments: int | None = None


class RehearseSettings(BaseModel):
    check_dynamics: bool = Field(default=True, description="the game checks every imagined next state and re-asks "
                                 "a wrong one; off, the model's state is kept (flagged state_valid) and used")
    use_knowledge: bool = Field(default=True, description="off: rollouts retrieve no knowledge (the no-book "
                                "ablation); the roles then act on their prompts alone")
    n_scope: int = 5
    n_ret: int = 15
    retrieval: Literal["scope", "vector"] = "scope"
    instantiate_reuse: int = Field(default=10, ge=1, description="steps one instantiation of the knowledge serves "
                                   "(the paper reuses it over the horizon)")
    horizon: int = 10
    sampled_starts: float = Field(default=0.0, ge=0, le=1, description="share of trajectories that start from a "
                                  "state the game samples from its state space (Domain.sampled_states) instead of "
                                  "its initial states; 0 starts every trajectory as the paper does")
    dynamics_reward: bool = Field(default=False, description="the dynamics answer carries the reward: one call per "
                                  "step instead of the paper's two (a dynamics and a reward model)")
    trajectories: int = 1500
    batch_size: int = 100


class IntrospectSettings(BaseModel):
    n_ens: int = 20
    n_elites: int | None = Field(default=None, ge=1, description="members whose uncertainty counts, chosen on the "
                                 "holdout (default: 5 of every 7, MBPO's share)")
    ens_hidden: int = 200
    ens_epochs: int = Field(default=50, ge=1, description="the most epochs of the ensemble's fit")
    ens_patience: int = Field(default=5, ge=1, description="epochs without a member improving its holdout NLL by "
                              "1% before the fit stops")
    ens_holdout: float = Field(default=0.2, ge=0, lt=1, description="share of rows held out (at most 1,000)")
    ens_lr: float = 1e-3
    lr: float = 1e-4
    uncertainty: Literal["std", "residual"] = Field(
        default="std", description="std: the paper's R_T, R_R (max over elites of the predicted std); residual: "
                                   "how far each row's own target lies from the elites' prediction, in stds")
    eta_t: float | Literal["auto"] = Field(default="auto", description="weight of R_T; auto: the penalty rule")
    eta_r: float | Literal["auto"] = Field(default="auto", description="weight of R_R; auto: the penalty rule")
    penalty_share: float = Field(default=0.25, ge=0, description="the rule: eta_T, eta_R set so that each term's "
                                 "mean is penalty_share / 2 of the rewards' std")
    alpha: float = 60.0
    augment_symmetries: bool = Field(default=False, description="CQL also trains on every imagined trajectory's "
                                     "image under each of the game's symmetries (Domain.symmetries); the "
                                     "uncertainty ensemble sees the imagined rows only")
    gamma: float = 0.99
    batch_size: int = 256
    steps: int = 20000
    checkpoint_interval: int = 2000
    target_update_interval: int = Field(default=1000, gt=0, description="CQL steps between target-network syncs")
    hidden: int = 256
    torch_threads: int = 1


class EvaluateSettings(BaseModel):
    games: int = Field(default=200, gt=0, description="matches per opponent that is not evaluated exactly")
    best_k: int = 3
    behaviour_games: int | None = Field(default=None, ge=0, description="matches of the LLM behaviour policy per "
                                        "opponent (default: games; 0: not evaluated); each move costs LLM calls")
    opponents: list[str] | None = Field(default=None, description="the built-in opponents to play (default: all)")
    env: dict[str, Any] = Field(default_factory=dict,
                                description="keywords for the domain's make_env in evaluation matches "
                                            "(football: max_steps, override)")


PRESETS: dict[str, dict[str, Any]] = {
    "paper": {},
    # The demo trains shorter, faster (lr) and less conservatively (alpha 5: at the paper's 60 the policy
    # stays closer to the behaviour it learns from; docs/introspection.md has both).
    "demo": {
        "introspect": {"n_ens": 5, "ens_epochs": 30, "steps": 4000, "checkpoint_interval": 500, "lr": 3e-4,
                       "alpha": 5.0},
        "evaluate": {"games": 100},
    },
    "tiny": {
        # 18 paragraphs spread over the book: the fewest of the shipped book's that teach every kind
        "understand": {"max_segments": 18, "max_rounds": 2},
        "rehearse": {"trajectories": 8, "batch_size": 4, "n_ret": 5},
        "introspect": {"n_ens": 2, "ens_epochs": 3, "steps": 200, "checkpoint_interval": 100, "hidden": 32,
                       "ens_hidden": 32},
        "evaluate": {"games": 10},
    },
}
# A game's own presets live in its package (Domain.presets()); `<game>-<preset>` names one (preset_for).


def _game_presets(domain: str) -> dict[str, dict[str, Any]]:
    from uri_core.domain import domain_names, load_domain  # games are found only when a preset names one

    return load_domain(domain).presets() if domain in domain_names() else {}


def preset_for(domain: str, preset: str) -> str:
    """`<domain>-<preset>` where the game has its own preset of that name (Domain.presets()), else `preset`."""
    if preset.startswith(f"{domain}-"):
        return preset
    return f"{domain}-{preset}" if preset in _game_presets(domain) else preset


def known_presets() -> list[str]:
    """The core's presets, then every installed game's own, as `<game>-<preset>`."""
    from uri_core.domain import domain_names

    return [*PRESETS, *(f"{game}-{p}" for game in domain_names() for p in _game_presets(game))]


def preset_settings(name: str) -> dict[str, Any]:
    """The settings of a preset: the core's (PRESETS), or a game's own named `<game>-<preset>`."""
    if name in PRESETS:
        return PRESETS[name]
    game, _, preset = name.partition("-")
    own = _game_presets(game) if preset else {}
    if preset not in own:
        raise ValueError(f"unknown preset {name!r}; choose one of {', '.join(known_presets())}")
    return own[preset]


def _deep_merge(base: dict[str, Any], over: dict[str, Any]) -> dict[str, Any]:
    out = dict(base)
    for key, value in over.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _deep_merge(out[key], value)
        else:
            out[key] = value
    return out


class Settings(BaseSettings):
    """Every setting of a run. How one LLM role's model and call parameters are found: see RoleModel."""

    model_config = SettingsConfigDict(env_prefix="URI_", env_nested_delimiter="__", toml_file="uri.toml",
                                      extra="forbid")

    preset: str = "paper"
    name: str = "default"
    home: Path | None = Field(default=None, description="workspace folder; default ./runs/<name>")
    llm_cache: str | None = Field(default=None, description="the LLM response cache: an SQLite file's path, or a "
                                  "postgresql:// URL shared by many machines; default <workspace>/llm_cache.sqlite")
    model: str = Field(default=f"{SIM_PREFIX}{{domain}}", description="litellm model string for every role not overridden")
    models: dict[str, RoleModel] = Field(default_factory=dict, description="per-role overrides, keys in ROLES")
    embedding_model: str = "local/all-minilm-l6-v2"
    api_base: str | None = None
    temperature: float | None = Field(
        default=None, description="sampling temperature of every role whose own is not set; unset (None), each "
                                  "role samples at its default (uri_core.llm.roles)")
    extra: dict[str, Any] = Field(default_factory=dict, description="litellm keyword arguments for every role "
                                  "(Ollama: num_ctx); a role's own extra wins key by key")
    seed: int = 0
    concurrency: int = 16
    requests_per_second: float | None = None
    timeout_s: float = 60.0
    max_retries: int = 5
    backoff_base_s: float = 0.5
    backoff_max_s: float = 30.0
    max_reasks: int = 2
    prompt_version: str = "1"
    prefect_concurrency_limit: str | None = Field(
        default=None, description="name of a Prefect global concurrency limit taken around each LLM call")
    task_runner: Literal["threads", "dask"] = "threads"

    sim: SimSettings = Field(default_factory=SimSettings)
    understand: UnderstandSettings = Field(default_factory=UnderstandSettings)
    rehearse: RehearseSettings = Field(default_factory=RehearseSettings)
    introspect: IntrospectSettings = Field(default_factory=IntrospectSettings)
    evaluate: EvaluateSettings = Field(default_factory=EvaluateSettings)

    @classmethod
    def settings_customise_sources(cls, settings_cls: type[BaseSettings], init_settings: PydanticBaseSettingsSource,
                                   env_settings: PydanticBaseSettingsSource, dotenv_settings: PydanticBaseSettingsSource,
                                   file_secret_settings: PydanticBaseSettingsSource):
        return init_settings, env_settings, TomlConfigSettingsSource(settings_cls)

    @model_validator(mode="before")
    @classmethod
    def _apply_preset(cls, data: Any) -> Any:
        if not isinstance(data, dict):
            return data
        return _deep_merge(preset_settings(data.get("preset", "paper")), data)

    @model_validator(mode="after")
    def _check_roles(self) -> Settings:
        unknown = set(self.models) - set(ROLES)
        if unknown:
            raise ValueError(f"unknown role(s) in models: {', '.join(sorted(unknown))}; roles are {', '.join(ROLES)}")
        return self

    @property
    def workspace(self) -> Path:
        return (self.home or Path("runs") / self.name).resolve()

    @field_validator("llm_cache")
    @classmethod
    def _check_llm_cache(cls, value: str | None) -> str | None:
        if value is not None and "://" in value and not value.startswith(POSTGRES_SCHEMES):
            raise ValueError(f"llm_cache {value.split('://')[0]}:// is not supported: give an SQLite file's path "
                             "or a postgresql:// URL")
        return value

    @property
    def llm_cache_location(self) -> str:
        """The LLM cache's postgresql:// URL, or its SQLite file's absolute path."""
        if self.llm_cache and self.llm_cache.startswith(POSTGRES_SCHEMES):
            return self.llm_cache
        return str(Path(self.llm_cache or self.workspace / "llm_cache.sqlite").resolve())

    def role(self, role: str, domain: str) -> RoleModel:
        """The fully resolved model settings of one role for one domain."""
        if role not in ROLES:
            raise ValueError(f"unknown role {role!r}; roles are {', '.join(ROLES)}")
        override = self.models.get(role, RoleModel())
        default = ROLE_DEFAULTS[role]
        model = (override.model or self.model).format(domain=domain)
        # the built-in local model keeps its provider's own short default: a small model that rambles fills
        # whatever room the role's default would give it, at seconds per hundred tokens
        room = None if model.startswith(LOCAL_PREFIX) else default.max_tokens
        return RoleModel(
            model=model,
            api_base=override.api_base or self.api_base,
            temperature=_first_set(override.temperature, self.temperature, default.temperature),
            max_tokens=override.max_tokens if override.max_tokens is not None else room,
            timeout_s=override.timeout_s or self.timeout_s,
            extra={**self.extra, **override.extra},
        )


def _first_set(*values: Any) -> Any:
    """The first value that is not None (0 and 0.0 are values)."""
    return next(v for v in values if v is not None)


def load_settings(**overrides: Any) -> Settings:
    """Settings from the environment and uri.toml, with `overrides` (None values ignored) on top."""
    return Settings(**{k: v for k, v in overrides.items() if v is not None})
