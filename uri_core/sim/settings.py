"""The simulated provider's settings (`sim` of uri_core.settings.Settings): its error rates, its faults and its
realistic-answers mode."""

from __future__ import annotations

from pydantic import BaseModel, Field, model_validator

REALISTIC_DEVIATIONS = ("think", "prose", "fence", "extra_key", "case", "cut", "reward_scale", "refusal",
                        "state_slip")


class RealisticSettings(BaseModel):
    """The simulated provider's realistic-answers mode (docs/realistic-answers.md): each deviation a real model
    makes, drawn on its own per answer at its rate. A rate left unset (None) is `rate`; all 0 by default."""

    rate: float = Field(default=0.0, ge=0, le=1, description="the rate of every deviation whose own is unset")
    think: float | None = Field(default=None, ge=0, le=1, description="a <think> block, holding a code fence, "
                                "before the answer")
    prose: float | None = Field(default=None, ge=0, le=1, description="a sentence before and after the JSON")
    fence: float | None = Field(default=None, ge=0, le=1, description="the JSON inside a ```json fence")
    extra_key: float | None = Field(default=None, ge=0, le=1, description="a key the answer model does not have")
    case: float | None = Field(default=None, ge=0, le=1, description="keys and one-word values capitalised")
    cut: float | None = Field(default=None, ge=0, le=1, description="reasoning that runs past the role's default "
                              "max_tokens: the answer is cut there (finish_reason 'length')")
    reward_scale: float | None = Field(default=None, ge=0, le=1, description="the reward on another scale")
    reward_factor: float = Field(default=10.0, description="the other scale: the reward times this")
    refusal: float | None = Field(default=None, ge=0, le=1, description="a refusal that holds no JSON")
    state_slip: float | None = Field(default=None, ge=0, le=1, description="the next state in the model's own "
                                     "format, not the game's (the game's responder says how: slip_state)")

    def rates(self) -> dict[str, float]:
        """Each deviation's rate, `rate` where its own is unset."""
        return {d: self.rate if getattr(self, d) is None else getattr(self, d) for d in REALISTIC_DEVIATIONS}

    @property
    def on(self) -> bool:
        return any(self.rates().values())


class SimSettings(BaseModel):
    """The offline simulated provider: how wrong its answers are and which faults it injects."""

    policy_random_rate: float = 0.2
    dynamics_error_rate: float = 0.1
    reward_error_rate: float = 0.1
    illegal_action_rate: float = 0.02
    covered_error_scale: float = Field(default=0.1, ge=0, le=1, description="where a rule of the prompt's knowledge "
                                       "decides the answer, the dynamics and reward error rates are this share of "
                                       "the rates where nothing decides it and the model must guess")
    latency_s: float = 0.0
    # Faults, each at its own rate per call (they are exclusive: the total fault rate is their sum).
    malformed_rate: float = Field(default=0.0, ge=0, le=1, description="answer cut in half (truncated JSON)")
    exception_rate: float = Field(default=0.0, ge=0, le=1, description="HTTP 500")
    rate_limit_rate: float = Field(default=0.0, ge=0, le=1, description="HTTP 429 with Retry-After")
    retry_after_s: float = Field(default=1.0, ge=0)
    stall_rate: float = Field(default=0.0, ge=0, le=1, description="no answer for stall_s (past the client timeout)")
    stall_s: float = Field(default=120.0, ge=0)
    drop_rate: float = Field(default=0.0, ge=0, le=1, description="connection dropped mid-answer")
    realistic: RealisticSettings = Field(default_factory=RealisticSettings)

    @model_validator(mode="after")
    def _check_total(self) -> SimSettings:
        if self.fault_rate > 1:
            raise ValueError(f"sim fault rates add up to {self.fault_rate:.2f}; their sum must be at most 1")
        return self

    def answer_rates(self) -> dict[str, float]:
        """The settings that change the simulator's answers (faults do not): part of its cache key. The
        realistic deviations are in it only where one is on, so the keys of a run without them stay as they were."""
        rates = {"policy_random_rate": self.policy_random_rate, "dynamics_error_rate": self.dynamics_error_rate,
                 "reward_error_rate": self.reward_error_rate, "illegal_action_rate": self.illegal_action_rate,
                 "covered_error_scale": self.covered_error_scale}
        if self.realistic.on:
            rates |= {f"realistic_{d}": r for d, r in self.realistic.rates().items()}
            rates["realistic_reward_factor"] = self.realistic.reward_factor
        return rates

    @property
    def fault_rate(self) -> float:
        return (self.malformed_rate + self.exception_rate + self.rate_limit_rate + self.stall_rate
                + self.drop_rate)
